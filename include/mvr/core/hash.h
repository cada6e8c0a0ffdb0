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

// A digest of file contents for the stage stamps' output records (a finished stage's outputs are
// checked against it on the next run). FNV-1a above goes byte by byte; this one mixes 8-byte
// words into four independent multiply-rotate lanes, so hashing a stage's outputs costs little
// next to writing them. Not cryptographic; stable across runs and machines (little-endian words).
class ContentHasher {
 public:
  ContentHasher& Add(const void* data, size_t size);
  uint64_t Digest() const;  // of everything added so far (Add may go on)

 private:
  void Block(const unsigned char* p);  // 32 bytes
  uint64_t lanes_[4] = {0x9e3779b97f4a7c15ull, 0xc2b2ae3d27d4eb4full, 0x165667b19e3779f9ull,
                        0x27d4eb2f165667c5ull};
  unsigned char pending_[32];
  size_t num_pending_ = 0;
  uint64_t total_ = 0;
};

struct FileDigest {
  uint64_t size = 0;
  uint64_t hash = 0;  // ContentHasher over the bytes
};
// Reads the whole file; throws InputError naming it if it cannot be read.
FileDigest DigestFile(const std::string& path);

}  // namespace mvr
