// What the features stage draws besides its feature files: a picture of an image's keypoints.
// (Extraction over a workspace's images is the features stage's controller,
// pipeline/features_controller.h; COLMAP's text feature format is io/colmap_features.h.)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"
#include "mvr/features/extraction.h"

namespace mvr {

// The image (grey or RGB) as RGB with a seeded sample of at most max_drawn keypoints drawn (all
// of them when there are fewer; SortedSample): a small circle growing with the scale and a line
// from the centre along the orientation, a few thousand of them would cover the image.
constexpr int kDefaultMaxDrawnKeypoints = 300;
BitmapU8 DrawKeypoints(const BitmapU8& image, const std::vector<Keypoint>& keypoints,
                       int max_drawn = kDefaultMaxDrawnKeypoints, uint64_t seed = 0);

}  // namespace mvr
