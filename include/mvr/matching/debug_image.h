// A picture of a pair's matches for debugging: image 1 left of image 2 (as grey), a seeded sample
// of the verified inliers as green lines with their keypoints marked and of the outliers (putative
// matches the verification rejected) as red lines, so that a pair with thousands of matches stays
// readable.
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"

namespace mvr {

// RGB colours of the two kinds of lines (a legend beside the picture can name them).
constexpr uint8_t kInlierLineColor[3] = {40, 200, 60};
constexpr uint8_t kOutlierLineColor[3] = {230, 40, 40};

struct MatchDrawingOptions {
  int max_lines = 200;  // inliers and outliers drawn together, shared in proportion to their counts
  uint64_t seed = 0;    // of the sample
};

struct MatchPicture {
  BitmapU8 image;
  int num_inliers = 0, num_outliers = 0;      // of the pair
  int drawn_inliers = 0, drawn_outliers = 0;  // of those, drawn
};

MatchPicture DrawMatches(const BitmapU8& image1, const BitmapU8& image2,
                         const std::vector<Keypoint>& keypoints1,
                         const std::vector<Keypoint>& keypoints2, const FeatureMatches& raw_matches,
                         const FeatureMatches& inlier_matches,
                         const MatchDrawingOptions& options = {});

}  // namespace mvr
