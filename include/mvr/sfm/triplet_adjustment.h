// Three-view refinement of relative rotations before rotation averaging.
//
// With a narrow field of view, two views of a scene leave the bas-relief ambiguity: a rotation
// about an image-plane axis and a sideways translation move the points alike, and the epipolar
// geometry of a wrong rotation can fit the matches as well as the true one. A third view fixes
// it: points seen by all three views of a triangle of the view graph pin the relief, so a small
// bundle adjustment of the three cameras and those points gives relative rotations that two
// views cannot. Each triangle is adjusted from several starts (one pair's pose and the third
// camera's rotation from either of its two pairs), the cheapest robust fit kept.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/core/rigid3.h"
#include "mvr/core/types.h"

namespace mvr {

struct TripletAdjustmentOptions {
  bool enabled = true;
  // The global mapper adjusts triangles only when at least this share of the pairs barely
  // triangulate (median angle below GlobalMapperOptions::reliable_tri_angle_deg).
  double min_unreliable_share = 0.05;
  size_t min_tracks = 8;          // a triangle needs this many points seen (matched) in all three
  size_t max_tracks = 150;        // the triangle's adjustment uses at most this many (spread)
  size_t triangles_per_pair = 3;  // a triangle is adjusted while one of its pairs has fewer
  double loss_scale_px = 2.0;     // Cauchy loss on the reprojection errors
  double inlier_px = 4.0;         // a point is an inlier of a fit when its three errors are within
  // A triangle whose fit is this many times worse than the median triangle's (sigma_px) is
  // left out: a start on the wrong side of the relief fits visibly worse with three views.
  double max_sigma_ratio = 2.5;
  int max_num_iterations = 50;
  void Check() const;
};

// One triangle: the pairs' verified poses (j_from_i for the pairs (0,1), (0,2), (1,2),
// unit translations) and, per point, its camera-plane coordinates in the three views. `focal`
// puts the errors in pixels.
struct TripletProblem {
  std::array<Rigid3d, 3> pair_poses;  // cam1_from_cam0, cam2_from_cam0, cam2_from_cam1
  // A triangle may miss one pair (two pairs chained through their common view): the starts
  // then use the known two, and the adjustment still gives all three rotations.
  std::array<bool, 3> has_pair = {true, true, true};
  std::vector<std::array<Eigen::Vector2d, 3>> points;
  std::array<double, 3> focal = {1.0, 1.0, 1.0};
};

struct TripletSolution {
  bool success = false;
  // The adjusted relative rotations, same order as pair_poses (the missing pair's too).
  std::array<Eigen::Quaterniond, 3> rotations;
  size_t num_inliers = 0;  // points with all three errors within inlier_px after the fit
  double cost = 0;         // robust cost of the kept start
  // The fit's error scale: sqrt(2 cost / (residuals - parameters)), pixels (robust).
  double sigma_px = 0;
  int start = -1;  // index of the kept start (for reports and tests)
};

TripletSolution AdjustTriplet(const TripletProblem& problem,
                              const TripletAdjustmentOptions& options);

}  // namespace mvr
