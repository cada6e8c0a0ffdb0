// A fixed-size, 64-byte aligned, uninitialised array (for the SIMD buffers of the stereo module).
#pragma once

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>

namespace mvr::sgm {

template <typename T>
class AlignedBuffer {
 public:
  AlignedBuffer() = default;
  explicit AlignedBuffer(size_t n) { Reset(n); }
  ~AlignedBuffer() { std::free(data_); }
  AlignedBuffer(const AlignedBuffer&) = delete;
  AlignedBuffer& operator=(const AlignedBuffer&) = delete;
  AlignedBuffer(AlignedBuffer&& o) noexcept
      : data_(o.data_), size_(o.size_), capacity_(o.capacity_) {
    o.data_ = nullptr;
    o.size_ = o.capacity_ = 0;
  }

  void Reset(size_t n) {
    std::free(data_);
    data_ = nullptr;
    size_ = n;
    capacity_ = n;
    if (n == 0) return;
    const size_t bytes = (n * sizeof(T) + 63) / 64 * 64;
    data_ = static_cast<T*>(std::aligned_alloc(64, bytes));
    if (!data_) throw std::bad_alloc();
  }
  // Keeps the allocation if it is large enough (the contents are then unspecified).
  void EnsureSize(size_t n) {
    if (n <= capacity_) {
      size_ = n;
      return;
    }
    Reset(n);
  }
  void Fill(T value) {
    for (size_t i = 0; i < size_; ++i) data_[i] = value;
  }
  T* data() { return data_; }
  const T* data() const { return data_; }
  size_t size() const { return size_; }
  size_t bytes() const { return capacity_ * sizeof(T); }
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }

 private:
  T* data_ = nullptr;
  size_t size_ = 0;
  size_t capacity_ = 0;
};

}  // namespace mvr::sgm
