// Synthetic inputs for the sfm tests and benchmarks, made the way the features and matching
// stages would make them: a ground-truth model (cameras, points with exact observations) turned
// into keypoints with pixel noise and clutter, and a MatchSet of verified pairs (inlier matches
// from shared points plus injected outlier matches, verified by a five-point RANSAC with the true
// intrinsics, cam2_from_cam1 and the triangulation angle from the essential matrix).
#pragma once

#include <string>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/reconstruction.h"
#include "mvr/io/match_file.h"
#include "mvr/sfm/mapping.h"

namespace mvr::test {

struct SceneNoiseOptions {
  double pixel_noise = 0.5;     // RMS of the 2-D keypoint error, pixels (per axis: / sqrt(2))
  double outlier_ratio = 0.2;   // outlier matches injected per pair, as a fraction of its inliers
  double detection_rate = 0.9;  // share of the true observations detected as keypoints
  int num_clutter_keypoints = 100;  // keypoints per image that see no point
  int min_pair_matches = 20;        // pairs sharing fewer points are not matched
  double verify_max_error = 2.0;    // pixels: the matching stage's RANSAC threshold
  double point_keep_ratio = 1.0;    // keep this share of the ground-truth points (thins dense gt)
  // Feature lifetime in ordered sequences: a point seen by a run of consecutive images longer than
  // this is detected only in a random window of this many of them (0 = seen as long as
  // visible). Real features are lost after some change of viewpoint; the ground truth is not.
  int max_track_run = 0;
  uint64_t random_seed = 0;
};

struct SyntheticSfmInput {
  Reconstruction gt;  // true cameras and poses (all registered), points with true tracks
  MatchSet matches;
  std::vector<FeatureSet> features;  // one per matches.image_names entry
  // Per image (index = image id - 1), per keypoint: the ground-truth point it observes, or
  // kInvalidPoint3DId for clutter.
  std::vector<std::vector<point3D_t>> keypoint_points;
};

// Mapping options with the ground truth's (first) camera as the known intrinsics, on 2 threads.
MappingOptions KnownIntrinsics(const Reconstruction& gt, MapperType type = MapperType::kAuto);

// The best any mapper can do with these keypoints: bundle adjustment started at the true poses
// and points, with the true tracks of the detected keypoints (first pose and the distance to
// the second held). Returns the adjusted model.
Reconstruction OracleAdjustment(const SyntheticSfmInput& input);

// Two inputs side by side (b's images renumbered after a's, names prefixed "b_"): no pair joins
// them, so a mapper must return two models.
SyntheticSfmInput ConcatenateInputs(const SyntheticSfmInput& a, const SyntheticSfmInput& b);

// Cameras on a horizontal ring (radius 5, heights +-0.5) looking at a bumpy ball of radius 1.5
// whose surface points are visible only from the side they face (within 75 degrees of the normal),
// so that each point is seen by about a third of the views, as on a real object.
Reconstruction MakeOrbitGroundTruth(int num_images, int num_points, double focal = 500,
                                    int width = 640, int height = 480, uint64_t seed = 0);

// A camera walking once around a closed loop (a circle of radius 10, looking ahead) between two
// textured walls (radius 7 and 13) over a textured floor; points seen within 12 m. Consecutive
// views overlap, and the last views overlap the first ones: the loop.
Reconstruction MakeWalkGroundTruth(int num_images, int num_points, double focal = 500,
                                   int width = 640, int height = 480, uint64_t seed = 0);

// Keypoints and verified matches from a ground-truth model (its points2D must be the exact
// projections). Pairs are all image pairs sharing at least min_pair_matches detected points.
SyntheticSfmInput MakeSfmInput(const Reconstruction& gt, const SceneNoiseOptions& options);

// Writes WS/features/NAME.feat and WS/matches/matches.bin (and WS/gt/ as a COLMAP text model).
void WriteSfmWorkspace(const SyntheticSfmInput& input, const std::string& workspace);

}  // namespace mvr::test
