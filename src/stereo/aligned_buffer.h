// A fixed-size, 64-byte aligned, uninitialised array (for the SIMD buffers of the stereo module).
// Arrays of 2 MB and more are aligned to 2 MB and asked to be backed by huge pages (Linux
// transparent huge pages, in its "madvise" mode too): the SGM volumes are touched once per
// matcher, and with 4 KB pages their first-touch page faults cost a fresh process (one
// `mvrecon stereo` per pair) more than the matching itself.
#pragma once

#if defined(__linux__)
#include <sys/mman.h>
#endif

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
    constexpr size_t kHuge = size_t{2} << 20;
    const size_t raw = n * sizeof(T);
    const size_t align = raw >= kHuge ? kHuge : 64;
    const size_t bytes = (raw + align - 1) / align * align;
    data_ = static_cast<T*>(std::aligned_alloc(align, bytes));
    if (!data_) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (align == kHuge) madvise(data_, bytes, MADV_HUGEPAGE);  // a hint: failure changes nothing
#endif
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
  T* data() {
    return data_;
  }
  const T* data() const {
    return data_;
  }
  size_t size() const {
    return size_;
  }
  size_t bytes() const {
    return capacity_ * sizeof(T);
  }
  T& operator[](size_t i) {
    return data_[i];
  }
  const T& operator[](size_t i) const {
    return data_[i];
  }

 private:
  T* data_ = nullptr;
  size_t size_ = 0;
  size_t capacity_ = 0;
};

}  // namespace mvr::sgm
