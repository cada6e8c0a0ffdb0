#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"

namespace mvr {
namespace {

constexpr uint64_t kMul1 = 0x9fb21c651e98df25ull;
constexpr uint64_t kMul2 = 0xc6a4a7935bd1e995ull;

inline uint64_t Rotl(uint64_t x, int r) {
  return (x << r) | (x >> (64 - r));
}

inline uint64_t LoadWord(const unsigned char* p) {
  uint64_t w = 0;
  for (int i = 7; i >= 0; --i) w = (w << 8) | p[i];  // little-endian on every machine
  return w;
}

inline uint64_t Mix(uint64_t lane, uint64_t word) {
  return Rotl(lane + word * kMul1, 29) * kMul2;
}

inline uint64_t Finish(uint64_t x) {
  x ^= x >> 31;
  x *= kMul1;
  x ^= x >> 29;
  x *= kMul2;
  x ^= x >> 32;
  return x;
}

}  // namespace

void ContentHasher::Block(const unsigned char* p) {
  lanes_[0] = Mix(lanes_[0], LoadWord(p));
  lanes_[1] = Mix(lanes_[1], LoadWord(p + 8));
  lanes_[2] = Mix(lanes_[2], LoadWord(p + 16));
  lanes_[3] = Mix(lanes_[3], LoadWord(p + 24));
}

ContentHasher& ContentHasher::Add(const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  total_ += size;
  if (num_pending_ > 0) {
    const size_t take = std::min(size, sizeof(pending_) - num_pending_);
    std::memcpy(pending_ + num_pending_, p, take);
    num_pending_ += take;
    p += take;
    size -= take;
    if (num_pending_ < sizeof(pending_)) return *this;
    Block(pending_);
    num_pending_ = 0;
  }
  for (; size >= 32; p += 32, size -= 32) Block(p);
  std::memcpy(pending_, p, size);
  num_pending_ = size;
  return *this;
}

uint64_t ContentHasher::Digest() const {
  uint64_t h = Rotl(lanes_[0], 1) + Rotl(lanes_[1], 7) + Rotl(lanes_[2], 12) + Rotl(lanes_[3], 18);
  for (const uint64_t lane : lanes_) h = (h ^ Mix(0, lane)) * kMul2 + kMul1;
  h += total_;
  // The tail that did not fill a block, byte by byte.
  for (size_t i = 0; i < num_pending_; ++i) h = Rotl(h ^ (pending_[i] * kMul1), 11) * kMul2;
  return Finish(h);
}

FileDigest DigestFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, std::string("cannot open file: ") + std::strerror(errno));
  ContentHasher hasher;
  std::vector<unsigned char> buf(1 << 20);
  FileDigest d;
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw InputError(path, std::string("read error: ") + std::strerror(err));
    }
    if (n == 0) break;
    hasher.Add(buf.data(), static_cast<size_t>(n));
    d.size += static_cast<uint64_t>(n);
  }
  ::close(fd);
  d.hash = hasher.Digest();
  return d;
}

}  // namespace mvr
