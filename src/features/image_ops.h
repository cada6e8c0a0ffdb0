// Float images and the separable Gaussian blur of the scale spaces (internal to features).
#pragma once

#include <algorithm>
#include <memory>
#include <vector>

#include "features/kernels.h"
#include "mvr/core/bitmap.h"

namespace mvr::features_internal {

// A float buffer that never initialises its elements and keeps its capacity when shrunk, so
// that scale-space levels reused image after image cost neither memset nor page faults.
class FloatBuffer {
 public:
  FloatBuffer() = default;
  explicit FloatBuffer(size_t n) { resize(n); }
  FloatBuffer(const FloatBuffer& o) { *this = o; }
  FloatBuffer& operator=(const FloatBuffer& o) {
    if (this != &o) {
      resize(o.size_);
      std::copy(o.begin(), o.end(), begin());
    }
    return *this;
  }
  FloatBuffer(FloatBuffer&&) noexcept = default;
  FloatBuffer& operator=(FloatBuffer&&) noexcept = default;
  void resize(size_t n) {
    if (n > capacity_) {
      ptr_.reset(new float[n]);
      capacity_ = n;
    }
    size_ = n;
  }
  size_t size() const { return size_; }
  float* data() { return ptr_.get(); }
  const float* data() const { return ptr_.get(); }
  float* begin() { return ptr_.get(); }
  float* end() { return ptr_.get() + size_; }
  const float* begin() const { return ptr_.get(); }
  const float* end() const { return ptr_.get() + size_; }
  float& operator[](size_t i) { return ptr_[i]; }
  float operator[](size_t i) const { return ptr_[i]; }

 private:
  std::unique_ptr<float[]> ptr_;
  size_t size_ = 0, capacity_ = 0;
};

// A one-channel float image, row stride = width. Elements are uninitialised after Resize.
struct FloatImage {
  int width = 0;
  int height = 0;
  FloatBuffer data;

  FloatImage() = default;
  FloatImage(int w, int h) : width(w), height(h), data(static_cast<size_t>(w) * h) {}
  void Resize(int w, int h) {
    width = w;
    height = h;
    data.resize(static_cast<size_t>(w) * h);
  }
  float* Row(int y) { return data.data() + static_cast<size_t>(y) * width; }
  const float* Row(int y) const { return data.data() + static_cast<size_t>(y) * width; }
  float operator()(int x, int y) const { return data[static_cast<size_t>(y) * width + x]; }
};

// Grey 8-bit -> [0, 1].
FloatImage ToFloat(const BitmapU8& gray);

// A normalised, symmetric Gaussian kernel (2 * radius + 1 taps). The kernel is truncated at
// 3 sigma, and its sigma is widened slightly so that the truncated, normalised kernel has the
// variance sigma^2 (the truncation alone would blur about 1.3 % too little).
std::vector<float> GaussianKernel(double sigma, int* radius);

// out = in blurred by a Gaussian of the given sigma (replicated borders). in and out may not
// alias. num_threads > 1 splits the rows.
void GaussianBlur(const FloatImage& in, double sigma, const Kernels& kernels, FloatImage* out,
                  int num_threads = 1);
// Separable blur with a given kernel (see GaussianKernel).
// With `minus` and `diff` given, also writes diff = out - minus (the DoG level, computed while the
// rows are in cache).
void SeparableBlur(const FloatImage& in, const std::vector<float>& kernel, int radius,
                   const Kernels& kernels, FloatImage* out, int num_threads = 1,
                   const FloatImage* minus = nullptr, FloatImage* diff = nullptr);

// Upsampling by 2 that keeps pixel-index coordinates proportional: out(2i) = in(i),
// out(2i+1) = (in(i) + in(i+1)) / 2 (so out x = 2 * in x exactly).
void Upsample2(const FloatImage& in, FloatImage* out);
// out(i) = in(2i).
void Downsample2(const FloatImage& in, FloatImage* out);
// Grey 8-bit -> [0, 1] into an existing image (reuses its buffer).
void ToFloat(const BitmapU8& gray, FloatImage* out);

// Gradient magnitude and angle maps of an image (borders zero). Buffers are reused.
struct GradientMaps {
  int width = 0, height = 0;
  FloatBuffer mag, ang;
  GradientView View() const { return {mag.data(), ang.data(), width, height}; }
};
void ComputeGradients(const FloatImage& image, const Kernels& kernels, GradientMaps* out);

}  // namespace mvr::features_internal
