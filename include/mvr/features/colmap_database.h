// Features of a COLMAP database (SQLite), for comparisons with COLMAP's own extractor.
#pragma once

#include <map>
#include <string>

#include "mvr/core/features.h"

namespace mvr {

// Keypoints and descriptors of every image in a COLMAP database, by image name (COLMAP's affine
// keypoint shape converted to scale and orientation). Throws InputError.
std::map<std::string, FeatureSet> ReadColmapDatabaseFeatures(const std::string& database_path);

}  // namespace mvr
