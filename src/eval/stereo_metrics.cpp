#include "mvr/eval/stereo_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "mvr/core/error.h"
#include "mvr/io/pfm.h"

namespace mvr {

void OcclusionOptions::Check() const {
  MVR_CHECK_OPTION(disparity_margin >= 0, "disparity_margin", "must be >= 0");
}

void DisparityEvaluationOptions::Check() const {
  occlusion.Check();
  MVR_CHECK_OPTION(border >= 0, "border", "must be >= 0");
}

BitmapU8 ComputeOcclusionMask(const BitmapF& gt, const OcclusionOptions& options) {
  options.Check();
  if (gt.channels != 1) throw InputError("", 0, "ground truth", "disparity must have one channel");
  const int w = gt.width, h = gt.height;
  BitmapU8 mask(w, h, 1, 0);
  std::vector<float> max_disp(w);
  std::vector<int> target(w);
  constexpr int kNone = std::numeric_limits<int>::min();
  for (int y = 0; y < h; ++y) {
    const float* d = gt.Row(y);
    uint8_t* m = mask.Row(y);
    std::fill(max_disp.begin(), max_disp.end(), -std::numeric_limits<float>::infinity());
    for (int x = 0; x < w; ++x) {
      target[x] = kNone;
      if (!std::isfinite(d[x])) {
        m[x] = 1;
        continue;
      }
      // The right pixel holding the match of the left pixel centre x + 0.5.
      const double xr = std::floor(x + 0.5 - d[x]);
      if (xr < 0 || xr >= w) {
        if (options.outside_is_occluded) m[x] = 1;
        continue;
      }
      target[x] = static_cast<int>(xr);
      max_disp[target[x]] = std::max(max_disp[target[x]], d[x]);
    }
    for (int x = 0; x < w; ++x) {
      if (target[x] == kNone) continue;
      if (max_disp[target[x]] > d[x] + options.disparity_margin) m[x] = 1;
    }
  }
  return mask;
}

BitmapF ReadTrueDisparity(const std::string& path) {
  BitmapF gt = ReadPfm(path);
  if (std::none_of(gt.data.begin(), gt.data.end(), [](float v) { return std::isfinite(v); })) {
    throw InputError(path, 0, "data",
                     "no finite disparity in the ground truth (every pixel is nan or inf): "
                     "nothing to score against");
  }
  return gt;
}

DisparityMetrics EvaluateDisparity(const BitmapF& estimate, const BitmapF& gt,
                                   const BitmapU8& occlusion_mask, int border) {
  if (estimate.channels != 1 || gt.channels != 1) {
    throw InputError("", 0, "disparity", "disparity maps must have one channel");
  }
  if (estimate.width != gt.width || estimate.height != gt.height) {
    throw InputError("", 0, "disparity",
                     "estimate is " + std::to_string(estimate.width) + "x" +
                         std::to_string(estimate.height) + " but the ground truth is " +
                         std::to_string(gt.width) + "x" + std::to_string(gt.height));
  }
  MVR_CHECK(occlusion_mask.width == gt.width && occlusion_mask.height == gt.height);
  DisparityMetrics m;
  size_t bad1 = 0, bad2 = 0, all = 0, all_valid = 0, bad2_all = 0;
  double sum_error = 0;
  std::vector<float> errors;
  errors.reserve(static_cast<size_t>(gt.width) * gt.height);
  for (int y = 0; y < gt.height; ++y) {
    for (int x = border; x < gt.width - border; ++x) {
      const float t = gt(x, y);
      if (!std::isfinite(t)) continue;
      const float e = estimate(x, y);
      const bool valid = std::isfinite(e);
      const float err = valid ? std::abs(e - t) : std::numeric_limits<float>::infinity();
      ++all;
      if (valid) ++all_valid;
      if (err > 2.0f) ++bad2_all;
      if (occlusion_mask(x, y)) continue;
      ++m.num_pixels;
      if (err > 1.0f) ++bad1;
      if (err > 2.0f) ++bad2;
      if (valid) {
        ++m.num_valid;
        sum_error += err;
        errors.push_back(err);
      }
    }
  }
  if (m.num_pixels > 0) {
    m.coverage = static_cast<double>(m.num_valid) / m.num_pixels;
    m.bad1 = static_cast<double>(bad1) / m.num_pixels;
    m.bad2 = static_cast<double>(bad2) / m.num_pixels;
  }
  if (m.num_valid > 0) {
    m.epe = sum_error / m.num_valid;
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    m.epe_median = errors[errors.size() / 2];
  }
  if (all > 0) {
    m.bad2_all = static_cast<double>(bad2_all) / all;
    m.coverage_all = static_cast<double>(all_valid) / all;
  }
  return m;
}

DisparityMetrics EvaluateDisparity(const BitmapF& estimate, const BitmapF& gt,
                                   const DisparityEvaluationOptions& options) {
  options.Check();
  if (gt.channels != 1) throw InputError("", 0, "ground truth", "disparity must have one channel");
  return EvaluateDisparity(estimate, gt, ComputeOcclusionMask(gt, options.occlusion),
                           options.border);
}

}  // namespace mvr
