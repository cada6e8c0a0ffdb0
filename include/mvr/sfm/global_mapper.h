// The global mapper: all views placed at once from the view graph, instead of one after another.
//
//   view graph (verified pairs with a relative pose) -> pair rotations from bundle adjustments of
//   the triangles of pairs on their common points (triplet_adjustment.h) -> largest connected
//   component -> pairs that disagree with their triangles of pairs dropped -> rotation averaging
//   (maximum spanning tree, then a robust least-squares fit of every relative rotation, outlier
//   pairs dropped and the fit repeated) -> global positioning (camera centres and track points
//   together from the rotations and the observation rays, robust, from a random start: the idea of
//   GLOMAP, Pan et al., ECCV 2024) -> bundle adjustment, filtering, re-triangulation, adjustment
//   again.
//
// Where the incremental mapper stops when its chain of registrations breaks (rings, turntables,
// wide baselines), the global mapper registers every view of the connected view graph, and it
// has no drift to accumulate.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvr/core/rigid3.h"
#include "mvr/sfm/incremental_mapper.h"
#include "mvr/sfm/triplet_adjustment.h"

namespace mvr {

struct RotationAveragingOptions {
  double max_triplet_error_deg = 5.0;  // a pair all of whose triangles disagree more is dropped
  double loss_scale_deg = 2.0;         // Cauchy loss on the rotation residuals
  double max_residual_deg = 5.0;       // pairs left farther from the fit are outliers
  int max_num_iterations = 100;
  void Check() const;
};

struct GlobalPositioningOptions {
  double loss_scale = 0.1;  // Huber loss on the ray residuals (unit directions)
  int max_num_iterations = 100;
  size_t max_num_tracks = 60000;  // longest tracks first
  size_t tracks_per_image = 300;  // a track is sampled while one of its images has fewer
  // Ceres' threads only from this many residuals per extra thread, as in bundle adjustment: on
  // smaller problems they do not pay off, and their thread-dependent sums, amplified by the
  // refinements after positioning, made 1 and 2 threads give models that differ in the sixth
  // digit instead of the eighth.
  int64_t min_residuals_per_thread = 400000;
  void Check() const;
};

struct GlobalMapperOptions {
  CorrespondenceGraphOptions graph;
  TripletAdjustmentOptions triplets;  // pair rotations from triangles first (triplet_adjustment.h)
  RotationAveragingOptions rotation;
  GlobalPositioningOptions positioning;
  TriangulationOptions triangulation;
  ObservationFilterOptions filter;
  BundleAdjustmentOptions ba = IncrementalMapperOptions::DefaultGlobalBA();
  BundleAdjustmentOptions final_ba = IncrementalMapperOptions::DefaultFinalBA();
  int num_refinements = 3;            // (adjust, filter, re-triangulate) rounds before the final BA
  int final_ba_min_track_length = 3;  // as IncrementalMapperOptions
  int min_image_points = 15;          // images left with fewer points are deregistered
  double reliable_tri_angle_deg = 2.0;  // see RotationPairReliability (0: weight = inliers)
  int num_threads = -1;
  uint64_t random_seed = 0;
  void Check() const;
};

// Rotation averaging on its own (also used by tests and the stress sweep). Each pair gives
// cam2_from_cam1's rotation. Returns cam_from_world rotations of the images of the largest
// connected component (others absent), with the first of them (by id) as the identity.
struct RotationAveragingPair {
  image_t image_id1 = kInvalidImageId;
  image_t image_id2 = kInvalidImageId;
  Eigen::Quaterniond cam2_from_cam1 = Eigen::Quaterniond::Identity();
  double weight = 1.0;  // higher: trusted more (RotationPairReliability)
};
struct RotationAveragingResult {
  std::map<image_t, Eigen::Quaterniond> cam_from_world;
  std::vector<size_t> outlier_pairs;  // indices into the input, dropped by triplets or the fit
  size_t num_triplet_rejected = 0;
  double residual_deg_median = 0;
};
// A pair's weight in rotation averaging: its inlier count, scaled by its inliers' median
// triangulation angle over reliable_tri_angle_deg, capped at 1 (0: the inlier count only). With
// a narrow field of view, a rotation about an image-plane axis and a sideways translation move
// the points alike (the bas-relief ambiguity): the epipolar geometry of a pair whose points
// barely triangulate fits a wrong rotation nearly as well as the true one, however many inliers
// it has. The weight orders the spanning tree and decides which pair of an inconsistent
// triangle is blamed.
double RotationPairReliability(size_t num_inliers, double tri_angle_deg,
                               double reliable_tri_angle_deg);

RotationAveragingResult AverageRotations(const std::vector<RotationAveragingPair>& pairs,
                                         const RotationAveragingOptions& options,
                                         int num_threads = 1);

// Global positioning on its own: camera centres and points from known rotations and the rays of
// the observations. rays[k] = (image id, point index, unit ray direction in world coordinates).
struct PositioningRay {
  image_t image_id = kInvalidImageId;
  uint32_t point = 0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};
struct PositioningResult {
  bool success = false;
  std::map<image_t, Eigen::Vector3d> centers;
  std::vector<Eigen::Vector3d> points;
  int num_iterations = 0;
};
PositioningResult PositionCamerasAndPoints(const std::vector<PositioningRay>& rays,
                                           size_t num_points,
                                           const GlobalPositioningOptions& options, uint64_t seed,
                                           int num_threads = 1);

struct GlobalMapperReport {
  size_t num_view_graph_pairs = 0;   // with a relative pose
  size_t num_component_images = 0;   // in the largest connected component
  size_t num_rotation_outliers = 0;  // pairs dropped by triplets or the rotation fit
  size_t num_triplet_rejected = 0;
  size_t num_triangles_adjusted = 0;    // triangles of pairs adjusted on their common points
  size_t num_pairs_from_triangles = 0;  // pairs whose rotation a triangle's adjustment gave
  size_t num_pairs_changed = 0;         // of those, rotations moved by more than 2 degrees
  double rotation_residual_deg_median = 0;
  size_t num_positioning_tracks = 0;
  double seconds_rotation = 0, seconds_positioning = 0, seconds_refinement = 0;
};

// Same input as RunIncrementalMapper; one model (the largest connected component's).
MapperResult RunGlobalMapper(const Reconstruction& images,
                             const std::vector<ImagePairMatches>& pairs,
                             const GlobalMapperOptions& options,
                             GlobalMapperReport* global_report = nullptr);

}  // namespace mvr
