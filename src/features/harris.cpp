// Multi-scale Harris / Shi-Tomasi corners from the structure tensor, with the SIFT descriptor at
// the corner's scale.
#include <emmintrin.h>  // SSE2 (baseline x86-64)

#include <algorithm>
#include <cmath>

#include "features/backends.h"
#include "features/image_ops.h"
#include "features/kernels.h"
#include "features/sift_descriptor.h"

namespace mvr::features_internal {
namespace {

constexpr int kBorder = 3;

struct Corner {
  int level;
  float x, y;  // pixel-index coordinates of the level
  float response;
};

// Structure-tensor response of one pyramid level (smoothed image `img`).
void CornerResponse(const FloatImage& img, const FeatureOptions& o, const Kernels& kern,
                    FloatImage* response) {
  const int w = img.width, h = img.height;
  thread_local FloatImage ixx, iyy, ixy, sxx, syy, sxy;
  ixx.Resize(w, h);
  iyy.Resize(w, h);
  ixy.Resize(w, h);
  std::fill(ixx.data.begin(), ixx.data.end(), 0.f);
  std::fill(iyy.data.begin(), iyy.data.end(), 0.f);
  std::fill(ixy.data.begin(), ixy.data.end(), 0.f);  // borders stay zero
  for (int y = 1; y < h - 1; ++y) {
    const float* __restrict up = img.Row(y - 1);
    const float* __restrict mid = img.Row(y);
    const float* __restrict down = img.Row(y + 1);
    float* __restrict a = ixx.Row(y);
    float* __restrict b = iyy.Row(y);
    float* __restrict c = ixy.Row(y);
    for (int x = 1; x < w - 1; ++x) {
      const float gx = 0.5f * (mid[x + 1] - mid[x - 1]);
      const float gy = 0.5f * (down[x] - up[x]);
      a[x] = gx * gx;
      b[x] = gy * gy;
      c[x] = gx * gy;
    }
  }
  int r = 0;
  const std::vector<float> kernel = GaussianKernel(o.harris_integration_sigma, &r);
  SeparableBlur(ixx, kernel, r, kern, &sxx);
  SeparableBlur(iyy, kernel, r, kern, &syy);
  SeparableBlur(ixy, kernel, r, kern, &sxy);
  response->Resize(w, h);
  const float k = static_cast<float>(o.harris_k);
  const bool harris = o.harris_response == "harris";
  const size_t n = static_cast<size_t>(w) * h;
  const float* __restrict A = sxx.data.data();
  const float* __restrict B = syy.data.data();
  const float* __restrict C = sxy.data.data();
  float* __restrict R = response->data.data();
  if (harris) {
    for (size_t i = 0; i < n; ++i) {
      const float tr = A[i] + B[i];
      R[i] = A[i] * B[i] - C[i] * C[i] - k * tr * tr;
    }
  } else {
    for (size_t i = 0; i < n; ++i) {
      const float d = A[i] - B[i];
      R[i] = 0.5f * (A[i] + B[i] - std::sqrt(d * d + 4.f * C[i] * C[i]));
    }
  }
}

void FindCorners(const FloatImage& R, int level, float threshold_rel, std::vector<Corner>* out) {
  const int w = R.width, h = R.height;
  float rmax = 0.f;
  for (int y = kBorder; y < h - kBorder; ++y) {
    const float* row = R.Row(y);
    __m128 m = _mm_setzero_ps();
    int x = kBorder;
    for (; x + 4 <= w - kBorder; x += 4) m = _mm_max_ps(m, _mm_loadu_ps(row + x));
    alignas(16) float lanes[4];
    _mm_store_ps(lanes, m);
    for (float v : lanes) rmax = std::max(rmax, v);
    for (; x < w - kBorder; ++x) rmax = std::max(rmax, row[x]);
  }
  if (!(rmax > 1e-12f)) return;
  const float thr = std::max(threshold_rel * rmax, 1e-12f);
  for (int y = kBorder; y < h - kBorder; ++y) {
    const float* up = R.Row(y - 1);
    const float* mid = R.Row(y);
    const float* down = R.Row(y + 1);
    const __m128 vthr = _mm_set1_ps(thr);
    for (int x = kBorder; x < w - kBorder; ++x) {
      if (x + 4 <= w - kBorder && _mm_movemask_ps(_mm_cmpge_ps(_mm_loadu_ps(mid + x), vthr)) == 0) {
        x += 3;
        continue;
      }
      const float v = mid[x];
      if (v < thr) continue;
      if (!(v > mid[x - 1] && v >= mid[x + 1] && v > up[x - 1] && v > up[x] && v > up[x + 1] &&
            v >= down[x - 1] && v >= down[x] && v >= down[x + 1])) {
        continue;
      }
      // Sub-pixel peak of the quadratic through the 3x3 neighbourhood.
      const float dx = 0.5f * (mid[x + 1] - mid[x - 1]);
      const float dy = 0.5f * (down[x] - up[x]);
      const float dxx = mid[x + 1] + mid[x - 1] - 2 * v;
      const float dyy = down[x] + up[x] - 2 * v;
      const float dxy = 0.25f * (down[x + 1] - down[x - 1] - up[x + 1] + up[x - 1]);
      const float det = dxx * dyy - dxy * dxy;
      float ox = 0.f, oy = 0.f;
      if (det > 1e-20f) {
        ox = -(dyy * dx - dxy * dy) / det;
        oy = -(dxx * dy - dxy * dx) / det;
        if (!(std::abs(ox) <= 0.6f && std::abs(oy) <= 0.6f)) ox = oy = 0.f;
      }
      out->push_back({level, x + ox, y + oy, v});
    }
  }
}

}  // namespace

FeatureSet ExtractHarris(const BitmapU8& gray, const FeatureOptions& opt) {
  const Kernels& kern = GetKernels(opt.use_simd);
  FeatureSet result;
  result.detector = "harris";
  result.image_width = gray.width;
  result.image_height = gray.height;
  result.descriptors.resize(0, 128);
  if (gray.width < 2 * kBorder + 1 || gray.height < 2 * kBorder + 1) return result;

  // Pyramid of smoothed levels, each with blur harris_derivative_sigma in its own pixels.
  std::vector<FloatImage> levels;
  {
    FloatImage img = ToFloat(gray);
    FloatImage smooth;
    GaussianBlur(img, opt.harris_derivative_sigma, kern, &smooth);
    levels.push_back(std::move(smooth));
    const double sd = opt.harris_derivative_sigma;
    for (int l = 1; l < opt.harris_num_levels; ++l) {
      // Blur to 2 sd in the current level, then take every other pixel: sd in the next level.
      FloatImage blurred;
      GaussianBlur(levels.back(), std::sqrt(std::max(4 * sd * sd - sd * sd, 0.25)), kern, &blurred);
      FloatImage down;
      Downsample2(blurred, &down);
      if (down.width < 2 * kBorder + 1 || down.height < 2 * kBorder + 1) break;
      levels.push_back(std::move(down));
    }
  }

  std::vector<Corner> corners;
  for (size_t l = 0; l < levels.size(); ++l) {
    FloatImage R;
    CornerResponse(levels[l], opt, kern, &R);
    FindCorners(R, static_cast<int>(l), static_cast<float>(opt.harris_threshold), &corners);
  }
  {
    std::vector<float> x(corners.size()), y(corners.size()), r(corners.size());
    for (size_t i = 0; i < corners.size(); ++i) {
      const float f = std::ldexp(1.f, corners[i].level);
      x[i] = corners[i].x * f;
      y[i] = corners[i].y * f;
      // Responses of coarser levels are smaller (fewer pixels per unit of image gradient).
      r[i] = corners[i].response * f * f * f * f;
    }
    const std::vector<int> keep = SelectSpread(x, y, r, gray.width, gray.height, opt.max_features);
    std::vector<Corner> selected;
    selected.reserve(keep.size());
    for (int i : keep) selected.push_back(corners[i]);
    corners = std::move(selected);
  }

  // Orientation and descriptor of a corner of level l are computed on level l + 1 (where it
  // exists) with half the sigma: the same window in image terms, a quarter of the samples, on
  // gradients that are smoothed a little more.
  const float sigma = static_cast<float>(opt.harris_descriptor_scale);
  const int max_ori = opt.upright ? 1 : opt.max_orientations;
  const int num_levels = static_cast<int>(levels.size());
  float hist[128];
  std::vector<Keypoint> keypoints;
  std::vector<uint8_t> desc;
  thread_local GradientMaps grad;
  for (int l = 0; l < num_levels; ++l) {
    bool any = false;
    for (const Corner& c : corners) any = any || c.level == l;
    if (!any) continue;
    const int dl = std::min(l + 1, num_levels - 1);
    const float down = std::ldexp(1.f, l - dl);  // level l -> level dl coordinates
    ComputeGradients(levels[dl], kern, &grad);
    const GradientView view = grad.View();
    const float f = std::ldexp(1.f, l);
    for (const Corner& c : corners) {
      if (c.level != l) continue;
      const float dx = c.x * down, dy = c.y * down, ds = sigma * down;
      float angles[4] = {0.f, 0.f, 0.f, 0.f};
      int n = 1;
      if (!opt.upright) n = ComputeOrientations(view, dx, dy, ds, max_ori, angles);
      for (int a = 0; a < n; ++a) {
        kern.descriptor_hist(view, dx, dy, ds, angles[a], hist);
        Keypoint kp;
        kp.x = c.x * f + 0.5f;
        kp.y = c.y * f + 0.5f;
        kp.scale = sigma * f;
        kp.orientation = angles[a];
        kp.response = c.response * f * f * f * f;
        keypoints.push_back(kp);
        desc.resize(desc.size() + 128);
        FinalizeDescriptor(hist, opt.root_sift, desc.data() + desc.size() - 128);
      }
    }
  }
  const int n = static_cast<int>(keypoints.size());
  result.keypoints = std::move(keypoints);
  result.descriptors.resize(n, 128);
  std::copy(desc.begin(), desc.end(), result.descriptors.data());
  ApplyBudget(opt.max_features, &result);
  return result;
}

}  // namespace mvr::features_internal
