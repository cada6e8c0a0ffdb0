#include "features/image_ops.h"

#include <algorithm>
#include <cmath>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"

namespace mvr::features_internal {

void ToFloat(const BitmapU8& gray, FloatImage* out) {
  MVR_CHECK(gray.channels == 1);
  out->Resize(gray.width, gray.height);
  const float s = 1.f / 255.f;
  for (size_t i = 0; i < out->data.size(); ++i) out->data[i] = s * gray.data[i];
}

FloatImage ToFloat(const BitmapU8& gray) {
  FloatImage out;
  ToFloat(gray, &out);
  return out;
}

std::vector<float> GaussianKernel(double sigma, int* radius) {
  if (!(sigma > 0.3)) {
    *radius = 0;
    return {1.f};
  }
  const int r = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<double> w(2 * r + 1);
  double s = sigma;
  for (int iter = 0; iter < 3; ++iter) {
    double sum = 0, var = 0;
    for (int k = -r; k <= r; ++k) {
      w[k + r] = std::exp(-0.5 * k * k / (s * s));
      sum += w[k + r];
    }
    for (int k = -r; k <= r; ++k) var += w[k + r] / sum * k * k;
    if (iter < 2) s *= sigma / std::sqrt(var);
    for (double& v : w) v /= sum;
  }
  *radius = r;
  return std::vector<float>(w.begin(), w.end());
}

void SeparableBlur(const FloatImage& in, const std::vector<float>& kernel, int r,
                   const Kernels& kernels, FloatImage* out, int num_threads,
                   const FloatImage* minus, FloatImage* diff) {
  MVR_CHECK(&in != out);
  const int w = in.width, h = in.height;
  out->Resize(w, h);
  if (diff != nullptr) {
    MVR_CHECK(minus != nullptr && minus->width == w && minus->height == h);
    diff->Resize(w, h);
  }
  if (w == 0 || h == 0) return;
  // Rows are produced in order; the horizontally filtered rows live in a ring of 2r+1 rows (in
  // cache), so the intermediate image never goes to memory.
  const int taps = 2 * r + 1;
  auto run = [&](int64_t y0, int64_t y1) {
    thread_local std::vector<float> ring, pad;
    ring.resize(static_cast<size_t>(taps) * w);
    pad.resize(w + 2 * r);
    std::vector<const float*> rows(taps);
    auto slot = [&](int64_t s) {
      return ring.data() + static_cast<size_t>((s - (y0 - r)) % taps) * w;
    };
    auto filter_row = [&](int64_t s) {
      const float* src = in.Row(std::clamp(static_cast<int>(s), 0, h - 1));
      std::fill(pad.begin(), pad.begin() + r, src[0]);
      std::copy(src, src + w, pad.begin() + r);
      std::fill(pad.begin() + r + w, pad.end(), src[w - 1]);
      kernels.convolve_row(pad.data(), w, kernel.data(), r, slot(s));
    };
    for (int64_t s = y0 - r; s < y0 + r; ++s) filter_row(s);
    for (int64_t y = y0; y < y1; ++y) {
      filter_row(y + r);
      for (int k = 0; k < taps; ++k) rows[k] = slot(y - r + k);
      float* dst = out->Row(static_cast<int>(y));
      kernels.convolve_cols(rows.data(), w, kernel.data(), r, dst);
      if (diff != nullptr) {
        kernels.subtract(dst, minus->Row(static_cast<int>(y)), w, diff->Row(static_cast<int>(y)));
      }
    }
  };
  if (num_threads > 1) {
    const int64_t grain = std::max<int64_t>(16, h / (2 * num_threads));
    ParallelForRange(0, h, grain, run, num_threads);
  } else {
    run(0, h);
  }
}

void GaussianBlur(const FloatImage& in, double sigma, const Kernels& kernels, FloatImage* out,
                  int num_threads) {
  int r = 0;
  const std::vector<float> kernel = GaussianKernel(sigma, &r);
  if (r == 0) {
    *out = in;
    return;
  }
  SeparableBlur(in, kernel, r, kernels, out, num_threads);
}

void Upsample2(const FloatImage& in, FloatImage* out_image) {
  const int w = in.width, h = in.height;
  out_image->Resize(2 * w, 2 * h);
  FloatImage& out = *out_image;
  if (w == 0 || h == 0) return;
  for (int y = 0; y < h; ++y) {
    const float* src = in.Row(y);
    float* dst = out.Row(2 * y);
    for (int x = 0; x < w; ++x) {
      const float next = src[std::min(x + 1, w - 1)];
      dst[2 * x] = src[x];
      dst[2 * x + 1] = 0.5f * (src[x] + next);
    }
  }
  for (int y = 0; y < h; ++y) {
    const float* a = out.Row(2 * y);
    const float* b = out.Row(2 * std::min(y + 1, h - 1));
    float* dst = out.Row(2 * y + 1);
    for (int x = 0; x < 2 * w; ++x) dst[x] = 0.5f * (a[x] + b[x]);
  }
}

void Downsample2(const FloatImage& in, FloatImage* out) {
  const int w = (in.width + 1) / 2, h = (in.height + 1) / 2;
  out->Resize(w, h);
  for (int y = 0; y < h; ++y) {
    const float* src = in.Row(2 * y);
    float* dst = out->Row(y);
    for (int x = 0; x < w; ++x) dst[x] = src[2 * x];
  }
}

void ComputeGradients(const FloatImage& image, const Kernels& kernels, GradientMaps* out) {
  const int w = image.width, h = image.height;
  out->width = w;
  out->height = h;
  out->mag.resize(static_cast<size_t>(w) * h);
  out->ang.resize(static_cast<size_t>(w) * h);
  if (w == 0 || h == 0) return;
  std::fill(out->mag.begin(), out->mag.begin() + w, 0.f);
  std::fill(out->mag.end() - w, out->mag.end(), 0.f);
  for (int y = 0; y < h; ++y) {
    out->mag[static_cast<size_t>(y) * w] = 0.f;
    out->mag[static_cast<size_t>(y) * w + w - 1] = 0.f;
  }
  for (int y = 1; y < h - 1; ++y) {
    kernels.gradient_polar(image.Row(y - 1), image.Row(y), image.Row(y + 1), w,
                           out->mag.data() + static_cast<size_t>(y) * w,
                           out->ang.data() + static_cast<size_t>(y) * w);
  }
}

}  // namespace mvr::features_internal
