// What the features stage draws besides its feature files: a picture of an image's keypoints.
// (Extraction over a workspace's images is the features stage's controller,
// pipeline/features_controller.h; COLMAP's text feature format is io/colmap_features.h.)
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"
#include "mvr/features/extraction.h"

namespace mvr {

// The image (grey or RGB) as RGB with every keypoint drawn: a circle of radius 3 * scale and a
// line from the centre along the orientation.
BitmapU8 DrawKeypoints(const BitmapU8& image, const std::vector<Keypoint>& keypoints);

}  // namespace mvr
