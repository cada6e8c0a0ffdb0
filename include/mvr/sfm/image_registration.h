// Registration of a new image against the current model: 2-D / 3-D correspondences through the
// feature tracks, the absolute pose inside RANSAC (P3P minimal solver, EPnP + robust polish as
// local optimisation; estimators/absolute_pose.h), a final robust refinement, and the inlier
// observations added to their points.
#pragma once

#include <cstdint>
#include <string>

#include "mvr/core/reconstruction.h"
#include "mvr/estimators/absolute_pose.h"
#include "mvr/sfm/correspondence_graph.h"

namespace mvr {

struct RegistrationOptions {
  double max_error = 8.0;          // pixels: RANSAC inlier threshold on the reprojection error
  int min_num_inliers = 30;        // fewer inliers: the image is not registered
  double min_inlier_ratio = 0.25;  // inliers / correspondences, at least
  int max_num_trials = 5000;
  double confidence = 0.9999;
  P3PSolver solver = P3PSolver::kKneip;
  void Check() const;
};

struct RegistrationReport {
  bool success = false;
  std::string reason;  // why not, when !success
  size_t num_correspondences = 0;
  size_t num_inliers = 0;
  size_t num_observations_added = 0;
  int num_trials = 0;
  Rigid3d cam_from_world;
};

// Registers image_id (which must not be registered) if its pose can be estimated; on success the
// image is registered with its pose and its inlier keypoints observe their points.
RegistrationReport RegisterImage(const CorrespondenceGraph& graph, image_t image_id,
                                 const RegistrationOptions& options, uint64_t random_seed,
                                 Reconstruction* reconstruction);

}  // namespace mvr
