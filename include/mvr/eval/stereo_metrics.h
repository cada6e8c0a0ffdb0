// Accuracy of a disparity map against the true disparity of the left view (plain data in, no
// stereo code): bad-1 / bad-2 (share of pixels off by more than 1 or 2 px, where a missing value
// counts as wrong), end-point error and coverage, over the non-occluded pixels.
//
// Disparities follow the convention of the whole project: left pixel (x, y) matches right pixel
// (x - d, y); a missing (invalid) value is any non-finite float. Ground-truth pixels that are not
// finite carry no truth and are left out of every count.
#pragma once

#include <cstddef>
#include <string>

#include "mvr/core/bitmap.h"

namespace mvr {

struct OcclusionOptions {
  // A left pixel is occluded if another left pixel of the same row whose disparity is larger by
  // more than this lands on the same right pixel (the pixel holding x + 0.5 - d). The margin keeps
  // strongly slanted surfaces from occluding themselves.
  double disparity_margin = 1.0;
  // Left pixels whose match falls outside the right image count as occluded too.
  bool outside_is_occluded = true;
  void Check() const;
};

// 1 where the left pixel is occluded (or has no finite truth), 0 where it is visible in the right
// view. Same size as the ground truth, one channel.
BitmapU8 ComputeOcclusionMask(const BitmapF& gt_left_disparity,
                              const OcclusionOptions& options = {});

struct DisparityMetrics {
  size_t num_pixels = 0;  // evaluated pixels (finite truth, not occluded)
  size_t num_valid = 0;   // of those, with a finite estimate
  double coverage = 0;    // num_valid / num_pixels
  double bad1 = 0;        // share of evaluated pixels with |error| > 1 or no estimate
  double bad2 = 0;        // share with |error| > 2 or no estimate
  double epe = 0;         // mean |error| over the pixels with an estimate
  double epe_median = 0;  // median |error| over the pixels with an estimate
  // The same over all pixels with finite truth, occluded ones included.
  double bad2_all = 0;
  double coverage_all = 0;
};

struct DisparityEvaluationOptions {
  OcclusionOptions occlusion;
  // Pixels this close to the left or right image border are not scored (0 = all).
  int border = 0;
  void Check() const;
};

// Reads a true disparity map (PFM, io/pfm.h) to score against. Throws InputError naming the file
// if no pixel of it is finite: such a truth has nothing to score, and every estimate would score
// bad-2 0 % against it.
BitmapF ReadTrueDisparity(const std::string& path);

// Throws InputError if the sizes differ or an image has more than one channel.
DisparityMetrics EvaluateDisparity(const BitmapF& estimate, const BitmapF& gt_left_disparity,
                                   const DisparityEvaluationOptions& options = {});
// The same with a precomputed occlusion mask (1 = occluded), e.g. to score several estimates.
DisparityMetrics EvaluateDisparity(const BitmapF& estimate, const BitmapF& gt_left_disparity,
                                   const BitmapU8& occlusion_mask, int border = 0);

}  // namespace mvr
