// Float images and the separable Gaussian blur of the scale spaces (internal to features).
#pragma once

#include <vector>

#include "features/kernels.h"
#include "mvr/core/bitmap.h"

namespace mvr::features_internal {

// A one-channel float image, row stride = width.
struct FloatImage {
  int width = 0;
  int height = 0;
  std::vector<float> data;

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
void SeparableBlur(const FloatImage& in, const std::vector<float>& kernel, int radius,
                   const Kernels& kernels, FloatImage* out, int num_threads = 1);

// Upsampling by 2 that keeps pixel-index coordinates proportional: out(2i) = in(i),
// out(2i+1) = (in(i) + in(i+1)) / 2 (so out x = 2 * in x exactly).
FloatImage Upsample2(const FloatImage& in);
// out(i) = in(2i).
FloatImage Downsample2(const FloatImage& in);

// Gradient magnitude and angle maps of an image (borders zero).
struct GradientMaps {
  int width = 0, height = 0;
  std::vector<float> mag, ang;
  GradientView View() const { return {mag.data(), ang.data(), width, height}; }
};
void ComputeGradients(const FloatImage& image, const Kernels& kernels, GradientMaps* out);

}  // namespace mvr::features_internal
