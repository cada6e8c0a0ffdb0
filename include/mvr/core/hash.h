// A 64-bit content hash (FNV-1a over bytes) for cache keys: stage outputs record the hash of their
// inputs and options so that the planner can tell what is up to date. Not cryptographic.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace mvr {

class Hasher {
 public:
  Hasher& Add(const void* data, size_t size);
  Hasher& Add(std::string_view s);  // length-prefixed, so ("ab","c") != ("a","bc")
  Hasher& Add(int64_t v) { return Add(&v, sizeof(v)); }
  Hasher& Add(double v) { return Add(&v, sizeof(v)); }
  // Adds the file's bytes; throws InputError if it cannot be read.
  Hasher& AddFile(const std::string& path);
  uint64_t Digest() const { return state_; }
  std::string HexDigest() const;

 private:
  uint64_t state_ = 0xcbf29ce484222325ull;
};

}  // namespace mvr
