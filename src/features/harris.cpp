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

// Structure-tensor response of one pyramid level (smoothed image `img`), in one pass over the
// rows per vertical strip of the image: the gradient products of a row are filtered horizontally
// into a ring of 2r + 1 rows per product, the vertical filter of the ring gives the smoothed
// tensor of the row r rows up, and its response is written straight away. Strips keep the three
// rings in the L1 cache. The products are zero on the image border, so the replicated padding of
// the blur is zero padding.
void CornerResponse(const FloatImage& img, const FeatureOptions& o, const Kernels& kern,
                    FloatImage* response) {
  constexpr int kStrip = 160;
  const int w = img.width, h = img.height;
  response->Resize(w, h);
  int r = 0;
  const std::vector<float> kernel = GaussianKernel(o.harris_integration_sigma, &r);
  const int taps = 2 * r + 1;
  // One product row of a strip: columns [a - r - 1, b + r + 1) (one spare column on each side
  // for the zeros structure_products writes at its ends).
  const size_t padded = static_cast<size_t>(kStrip) + 2 * r + 2;
  thread_local std::vector<float> pad, ring, smoothed;
  pad.resize(3 * padded);
  ring.resize(3 * static_cast<size_t>(taps) * kStrip);
  smoothed.resize(3 * static_cast<size_t>(kStrip));
  std::vector<const float*> rows(taps);
  const float k = static_cast<float>(o.harris_k);
  const bool harris = o.harris_response == "harris";
  for (int a = 0; a < w; a += kStrip) {
    const int b = std::min(w, a + kStrip), sw = b - a;
    // Columns of the image interior the strip's horizontal filter reads: [lo, hi).
    const int lo = std::max(a - r, 1), hi = std::min(b + r, w - 1);
    float* px[3];
    for (int c = 0; c < 3; ++c) px[c] = pad.data() + c * padded + 1;  // column a - r
    auto slot = [&](int c, int s) {
      return ring.data() +
             (static_cast<size_t>(c) * taps + static_cast<size_t>((s + taps) % taps)) * kStrip;
    };
    std::fill(pad.begin(), pad.end(), 0.f);
    // Horizontal filter of the products of row s (zero outside [1, h - 2]) into its ring slots.
    auto filter_row = [&](int s) {
      if (s >= 1 && s < h - 1 && lo < hi) {
        const int off = lo - 1 - (a - r);  // pad index of column lo - 1
        kern.structure_products(img.Row(s - 1) + lo - 1, img.Row(s) + lo - 1,
                                img.Row(s + 1) + lo - 1, hi - lo + 2, px[0] + off, px[1] + off,
                                px[2] + off);
      } else {
        std::fill(pad.begin(), pad.end(), 0.f);
      }
      for (int c = 0; c < 3; ++c) kern.convolve_row(px[c], sw, kernel.data(), r, slot(c, s));
    };
    for (int s = -r; s < r; ++s) filter_row(s);
    for (int y = 0; y < h; ++y) {
      filter_row(y + r);
      for (int c = 0; c < 3; ++c) {
        for (int t = 0; t < taps; ++t) rows[t] = slot(c, y - r + t);
        kern.convolve_cols(rows.data(), sw, kernel.data(), r, smoothed.data() + c * kStrip);
      }
      kern.corner_response(smoothed.data(), smoothed.data() + kStrip, smoothed.data() + 2 * kStrip,
                           sw, k, harris, response->Row(y) + a);
    }
  }
}

void FindCorners(const FloatImage& R, int level, float threshold_rel, const Kernels& kern,
                 std::vector<Corner>* out) {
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
  thread_local std::vector<int> xs;
  xs.resize(std::max(w, 1));
  for (int y = kBorder; y < h - kBorder; ++y) {
    const float* up = R.Row(y - 1);
    const float* mid = R.Row(y);
    const float* down = R.Row(y + 1);
    const int count = kern.local_max_row(up, mid, down, kBorder, w - kBorder, thr, xs.data());
    for (int i = 0; i < count; ++i) {
      const int x = xs[i];
      const float v = mid[x];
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
  const Kernels& kern = GetKernels(opt.use_simd, opt.use_avx512);
  FeatureSet result;
  result.detector = "harris";
  result.image_width = gray.width;
  result.image_height = gray.height;
  result.descriptors.resize(0, 128);
  if (gray.width < 2 * kBorder + 1 || gray.height < 2 * kBorder + 1) return result;

  // Pyramid of smoothed levels, each with blur harris_derivative_sigma in its own pixels. The
  // buffers are kept per thread across calls (no allocation or page faults per image).
  struct Scratch {
    FloatImage input, blurred, response;
    std::vector<FloatImage> levels;
    std::vector<GradientMaps> grads;
  };
  thread_local Scratch scratch;
  std::vector<FloatImage>& levels = scratch.levels;
  int num_levels = 0;
  {
    levels.resize(std::max<size_t>(levels.size(), std::max(opt.harris_num_levels, 1)));
    ToFloat(gray, &scratch.input);
    GaussianBlur(scratch.input, opt.harris_derivative_sigma, kern, &levels[0]);
    num_levels = 1;
    const double sd = opt.harris_derivative_sigma;
    for (int l = 1; l < opt.harris_num_levels; ++l) {
      // Blur to 2 sd in the current level, then take every other pixel: sd in the next level.
      GaussianBlur(levels[l - 1], std::sqrt(std::max(4 * sd * sd - sd * sd, 0.25)), kern,
                   &scratch.blurred);
      const int w = (scratch.blurred.width + 1) / 2, h = (scratch.blurred.height + 1) / 2;
      if (w < 2 * kBorder + 1 || h < 2 * kBorder + 1) break;
      Downsample2(scratch.blurred, &levels[l]);
      num_levels = l + 1;
    }
  }

  std::vector<Corner> corners;
  for (int l = 0; l < num_levels; ++l) {
    CornerResponse(levels[l], opt, kern, &scratch.response);
    FindCorners(scratch.response, l, static_cast<float>(opt.harris_threshold), kern, &corners);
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
  // gradients that are smoothed a little more. Orientations first (a corner may get several), then
  // the budget, then descriptors of the keypoints it keeps only.
  const float sigma = static_cast<float>(opt.harris_descriptor_scale);
  const int max_ori = opt.upright ? 1 : opt.max_orientations;
  std::vector<GradientMaps>& grads = scratch.grads;
  grads.resize(std::max(grads.size(), static_cast<size_t>(num_levels)));
  std::vector<bool> have_grad(num_levels, false);
  struct Sample {
    int grad_level;
    float x, y, sigma, angle;  // in the gradient level's pixels
  };
  std::vector<Keypoint> keypoints;
  std::vector<Sample> samples;
  for (int l = 0; l < num_levels; ++l) {
    bool any = false;
    for (const Corner& c : corners) any = any || c.level == l;
    if (!any) continue;
    const int dl = std::min(l + 1, num_levels - 1);
    const float down = std::ldexp(1.f, l - dl);  // level l -> level dl coordinates
    if (!have_grad[dl]) ComputeGradients(levels[dl], kern, &grads[dl]);
    have_grad[dl] = true;
    const GradientView view = grads[dl].View();
    const float f = std::ldexp(1.f, l);
    for (const Corner& c : corners) {
      if (c.level != l) continue;
      const float dx = c.x * down, dy = c.y * down, ds = sigma * down;
      float angles[4] = {0.f, 0.f, 0.f, 0.f};
      int n = 1;
      if (!opt.upright) n = ComputeOrientations(kern, view, dx, dy, ds, max_ori, angles);
      for (int a = 0; a < n; ++a) {
        Keypoint kp;
        kp.x = c.x * f + 0.5f;
        kp.y = c.y * f + 0.5f;
        kp.scale = sigma * f;
        kp.orientation = angles[a];
        kp.response = c.response * f * f * f * f;
        keypoints.push_back(kp);
        samples.push_back({dl, dx, dy, ds, angles[a]});
      }
    }
  }
  result.keypoints = std::move(keypoints);
  const std::vector<int> kept = ApplyBudget(opt.max_features, &result);
  const int n = static_cast<int>(result.keypoints.size());
  result.descriptors.resize(n, 128);
  float hist[128];
  for (int i = 0; i < n; ++i) {
    const Sample& sm = samples[kept[i]];
    kern.descriptor_hist(grads[sm.grad_level].View(), sm.x, sm.y, sm.sigma, sm.angle, hist);
    kern.finalize_descriptor(hist, opt.root_sift,
                             result.descriptors.data() + static_cast<size_t>(i) * 128);
  }
  return result;
}

}  // namespace mvr::features_internal
