// A picture of a pair's matches for debugging: image 1 left of image 2 (as grey), putative matches
// as thin red lines, verified inliers as green lines with their keypoints marked.
#pragma once

#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"

namespace mvr {

BitmapU8 DrawMatches(const BitmapU8& image1, const BitmapU8& image2,
                     const std::vector<Keypoint>& keypoints1,
                     const std::vector<Keypoint>& keypoints2, const FeatureMatches& raw_matches,
                     const FeatureMatches& inlier_matches);

}  // namespace mvr
