// Synthetic view graphs with known answers, for the tests and the stress sweep of the global
// mapper's steps: random camera rotations and centres, pairs between ring neighbours plus random
// long-range pairs, relative rotations with noise and a share replaced by random rotations, and
// observation rays of random points with a share replaced by random directions.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "mvr/sfm/global_mapper.h"

namespace mvr {

struct SyntheticViewGraphOptions {
  int num_images = 30;
  int ring_degree = 3;        // pairs with the next ring_degree images on the ring
  int num_random_pairs = 20;  // plus this many pairs between random images
  double rotation_noise_deg = 0.0;
  double outlier_ratio = 0.0;  // pairs whose relative rotation is random
  int num_points = 400;
  double ray_outlier_ratio = 0.0;  // rays with a random direction
  uint64_t seed = 0;
};

struct SyntheticViewGraph {
  std::map<image_t, Eigen::Quaterniond> cam_from_world;  // the truth
  std::map<image_t, Eigen::Vector3d> centers;
  std::vector<Eigen::Vector3d> points;
  std::vector<RotationAveragingPair> pairs;
  std::set<size_t> outlier_pairs;  // indices into pairs
  // Rays in world coordinates through the true rotations, each point seen by every camera
  // within 60 degrees of its optical axis (cameras on a ring look at the centre).
  std::vector<PositioningRay> rays;
};

SyntheticViewGraph MakeSyntheticViewGraph(const SyntheticViewGraphOptions& options);

// Rotation errors (deg) of estimated cam_from_world rotations against the truth, after the
// best gauge rotation (chordal mean); images missing from `estimated` are skipped.
std::vector<double> RotationErrorsDeg(const std::map<image_t, Eigen::Quaterniond>& truth,
                                      const std::map<image_t, Eigen::Quaterniond>& estimated);

// Angles (deg) between true and estimated directions from every camera to every other one:
// gauge-free errors of camera centres.
std::vector<double> CenterDirectionErrorsDeg(const std::map<image_t, Eigen::Vector3d>& truth,
                                             const std::map<image_t, Eigen::Vector3d>& estimated);

}  // namespace mvr
