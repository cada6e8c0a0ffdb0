// COLMAP's text feature file: "N 128", then "X Y SCALE ORIENTATION D1 ... D128" per keypoint
// (x, y in COLMAP's pixel convention, orientation in radians as COLMAP stores it; descriptors in
// the UBC layout COLMAP keeps in its database). `colmap feature_importer --import_path DIR`
// reads DIR/NAME.txt for the image NAME.
#pragma once

#include <string>

#include "mvr/core/features.h"

namespace mvr {

// Written atomically; the descriptors must be 128 bytes wide.
void WriteColmapFeatureText(const std::string& path, const FeatureSet& features);
FeatureSet ReadColmapFeatureText(const std::string& path);  // throws InputError naming the line

}  // namespace mvr
