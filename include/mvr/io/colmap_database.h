// Writing and reading a COLMAP database (database.db, SQLite) with the schema of COLMAP 3.8:
// cameras, images, keypoints, descriptors, matches and two_view_geometries, so that COLMAP's own
// tools (mapper, the GUI) go on from our features and verified matches.
//
// Facts of the format this follows: a pair of images (a, b) is stored once under
// pair_id = 2147483647 * min(a, b) + max(a, b), with its matches as (index in a, index in b);
// keypoints are float32 rows of 6 (x, y and the affine shape a11, a12, a21, a22 =
// scale * (cos o, -sin o, sin o, cos o) of the orientation o); descriptors are uint8 rows;
// matrices F, E, H are row-major float64, qvec is (w, x, y, z) and tvec (x, y, z) of
// cam2_from_cam1; camera params are float64 in the model's parameter order.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "mvr/core/camera.h"
#include "mvr/core/features.h"
#include "mvr/io/match_file.h"

namespace mvr {

// COLMAP's largest image id, the factor of a pair id.
constexpr int64_t kColmapMaxNumImages = 2147483647;
// The pair id of two image ids, in either order.
int64_t ColmapPairId(image_t image_id1, image_t image_id2);

struct ColmapDatabaseImage {
  image_t image_id = kInvalidImageId;
  camera_t camera_id = kInvalidCameraId;
  std::string name;
  FeatureSet features;  // keypoints and descriptors (point2D index = keypoint index)
};

struct ColmapDatabaseContent {
  std::vector<Camera> cameras;  // has_prior_focal_length is written as prior_focal_length
  std::vector<ColmapDatabaseImage> images;
  // The pairs' raw matches go to `matches` (the inlier matches when no raw matches were kept);
  // the geometry and its inlier matches go to `two_view_geometries`. image_id1 < image_id2.
  std::vector<ImagePairMatches> pairs;
};

// Writes the database at `path` atomically (into a temporary file beside it, renamed when
// complete), replacing a file of that name. Throws InternalError for content that breaks the
// format's references (an image of an unknown camera, a pair of unknown images, a match index
// beyond its image's keypoints) and WriteError when the file cannot be made.
void WriteColmapDatabase(const std::string& path, const ColmapDatabaseContent& content);

// Keypoints and descriptors of every image in a COLMAP database, by image name (COLMAP's affine
// keypoint shape converted to scale and orientation). Throws InputError.
std::map<std::string, FeatureSet> ReadColmapDatabaseFeatures(const std::string& database_path);

// Matches and two-view geometries of a COLMAP database, as a MatchSet over `names` (images of the
// database not in names are skipped). Throws InputError.
MatchSet ReadColmapDatabaseMatches(const std::string& database_path,
                                   const std::vector<std::string>& names);

}  // namespace mvr
