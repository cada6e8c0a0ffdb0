// What the features stage writes besides its feature files: COLMAP's text feature format and a
// picture of an image's keypoints. (Extraction over a workspace's images is the features stage's
// controller, pipeline/features_controller.h.)
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"
#include "mvr/features/extraction.h"

namespace mvr {

// COLMAP's text feature file: "N 128", then "X Y SCALE ORIENTATION D1 ... D128" per keypoint
// (x, y in COLMAP's pixel convention, orientation in radians as COLMAP stores it; descriptors in
// the UBC layout COLMAP keeps in its database). `colmap feature_importer --import_path DIR`
// reads DIR/NAME.txt for the image NAME.
void WriteColmapFeatureText(const std::string& path, const FeatureSet& features);
FeatureSet ReadColmapFeatureText(const std::string& path);  // throws InputError

// The image (grey or RGB) as RGB with every keypoint drawn: a circle of radius 3 * scale and a
// line from the centre along the orientation.
BitmapU8 DrawKeypoints(const BitmapU8& image, const std::vector<Keypoint>& keypoints);

}  // namespace mvr
