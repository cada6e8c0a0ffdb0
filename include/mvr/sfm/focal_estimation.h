// Focal lengths from the fundamental matrices of the view graph (self-calibration), for images
// whose intrinsics are unknown and have no EXIF focal length.
//
// With the principal point at the image centre and square pixels, E = K2^T F K1 is an essential
// matrix only at the true focal lengths: its two non-zero singular values are then equal. The
// cost of a pair is (s1 - s2) / (s1 + s2) of K2^T F K1 (the criterion of Mendonca and Cipolla,
// CVPR 1999, in a bounded form), summed over the pairs under a Cauchy loss so that wrong or
// degenerate pairs cannot pull the estimate. One focal length per camera, found by a search over
// a logarithmic grid (the cost has local minima; a grid cannot miss the basin) and refined by
// golden-section search; several cameras are estimated by sweeps of that one-dimensional search.
//
// The estimate is trusted only when the pairs agree: each pair has its own best focal length
// (for a pair of one camera), and a camera's estimate is reliable when enough pairs put theirs
// near it and the cost rises clearly away from it. Motions that do not fix the focal length
// (optical axes that meet, e.g. a ring of cameras looking at its centre, or pure translation)
// give flat costs and are reported as unreliable, so that callers keep their guess.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace mvr {

struct FocalEstimationOptions {
  // Search range, times max(width, height) of the camera's images.
  double min_focal_factor = 0.25;
  double max_focal_factor = 5.0;
  int num_grid_samples = 160;  // logarithmic grid over the range
  double loss_scale = 0.05;    // Cauchy loss on the pair cost (s1 - s2) / (s1 + s2)
  int num_sweeps = 4;          // several cameras: rounds of one search per camera
  // Reliability: a pair "agrees" when its own best focal length is within this factor of the
  // estimate; a camera is reliable with at least min_agreeing_pairs such pairs making up at
  // least min_agreeing_share of its informative pairs, and a cost at min_cost_rise_factor times
  // (and divided by it) the estimate that exceeds the minimum by min_cost_rise (relative).
  double agreement_factor = 1.15;
  int min_agreeing_pairs = 3;
  double min_agreeing_share = 0.35;
  // A pair is informative when its own cost varies over the search range by at least this
  // (a flat cost says nothing about the focal length).
  double min_pair_cost_range = 0.02;
  double cost_rise_factor = 1.3;
  double min_cost_rise = 0.05;
  void Check() const;
};

// One verified pair: x2^T F x1 = 0 in pixels, cameras by index into the camera list.
struct FocalPair {
  int camera1 = 0, camera2 = 0;
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  double weight = 1.0;  // e.g. from the number of inliers
};

// What is known of a camera: its image size and principal point (pixels, COLMAP's convention).
struct FocalCamera {
  int width = 0, height = 0;
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  double initial_focal = 0;  // used for cameras without pairs; 0: 1.2 * max(width, height)
};

struct FocalCameraEstimate {
  double focal = 0;  // pixels
  bool reliable = false;
  int num_pairs = 0;              // pairs that involve the camera
  int num_informative_pairs = 0;  // of those, pairs whose cost is not flat
  int num_agreeing_pairs = 0;     // of those, pairs whose own best focal length agrees
  double cost_rise = 0;           // relative rise of the cost at the factor (see options)
  std::string reason;             // why it is not reliable
};

struct FocalEstimate {
  std::vector<FocalCameraEstimate> cameras;
  double cost = 0;  // robust cost of all pairs at the estimate
  bool AllReliable() const;
};

// The cost of one pair at focal lengths f1, f2: (s1 - s2) / (s1 + s2) of K2^T F K1, in [0, 1].
double FocalPairCost(const Eigen::Matrix3d& F, double f1, const Eigen::Vector2d& pp1, double f2,
                     const Eigen::Vector2d& pp2);

FocalEstimate EstimateFocalLengths(const std::vector<FocalCamera>& cameras,
                                   const std::vector<FocalPair>& pairs,
                                   const FocalEstimationOptions& options);

}  // namespace mvr
