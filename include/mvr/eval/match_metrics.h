// Quality of verified matches and recovered relative poses against ground truth (plain data in,
// metrics out), with the true cameras, poses and depth of a rendered dataset
// (eval/feature_metrics.h: FeatureEvalView, TransferPixel).
//
//   precision (epipolar)  share of verified matches whose symmetric epipolar distance under the
//                         true geometry, sqrt(d(x2, F x1)^2 + d(x1, F^T x2)^2) (Hartley-Zisserman,
//                         pixels, after removing the lens distortion), is below max_epipolar_px
//                         (2 px: the definition);
//   precision (depth)     share of verified matches, of those whose keypoint 1 sees a surface,
//                         whose keypoint 2 lies within max_transfer_px of keypoint 1 moved into
//                         view 2 through the true depth (hidden or outside: wrong);
//   true correspondences  keypoint pairs that are mutual nearest neighbours under the true
//                         transfer (both ways), within max_transfer_px;
//   recall                share of the true correspondences among the verified matches;
//   pose error            rotation and translation-direction angle of the recovered
//                         cam2_from_cam1 against the true one (translation not scored when the
//                         estimate has none, e.g. a panoramic pair).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/camera.h"
#include "mvr/core/features.h"
#include "mvr/core/rigid3.h"
#include "mvr/eval/feature_metrics.h"

namespace mvr {

struct MatchMetricsOptions {
  double max_epipolar_px = 2.0;
  double max_transfer_px = 3.0;
  double depth_tolerance = 0.02;  // relative, for the visibility test
  void Check() const;
};

// Symmetric epipolar distance of a correspondence to x2^T F x1 = 0 (pixels; +inf if degenerate).
double SymmetricEpipolarDistance(const Eigen::Matrix3d& F, const Eigen::Vector2d& x1,
                                 const Eigen::Vector2d& x2);

// The true F of two views, in undistorted pixels (K2^-T [t]x R K1^-1): x2^T F x1 = 0.
Eigen::Matrix3d FundamentalFromViews(const Camera& camera1, const Rigid3d& cam1_from_world,
                                     const Camera& camera2, const Rigid3d& cam2_from_world);

struct MatchPairMetrics {
  int num_verified = 0;
  int num_epipolar_correct = 0;
  int num_depth_evaluable = 0;  // verified matches whose keypoint 1 sees a surface
  int num_depth_correct = 0;
  int num_true_correspondences = 0;
  int num_true_recovered = 0;
  double precision_epipolar = 0.0;  // 0 when nothing was verified
  double precision_depth = 0.0;
  double recall = 0.0;
  bool has_pose = false;
  double rotation_error_deg = 0.0;
  double translation_error_deg = 0.0;  // -1 when the estimate has no translation
};

// views: the two images' ground truth (depth needed for the depth measures; nullptr depth: only
// the epipolar measure and the pose error are computed). estimated_pose: nullptr if the pair has
// none.
MatchPairMetrics EvaluateMatchPair(const std::vector<Keypoint>& keypoints1,
                                   const FeatureEvalView& view1,
                                   const std::vector<Keypoint>& keypoints2,
                                   const FeatureEvalView& view2, const FeatureMatches& verified,
                                   const Rigid3d* estimated_cam2_from_cam1,
                                   const MatchMetricsOptions& options = {});

// Rotation and translation-direction errors (degrees) of an estimated relative pose.
void RelativePoseError(const Rigid3d& estimated_cam2_from_cam1, const Rigid3d& true_cam2_from_cam1,
                       double* rotation_error_deg, double* translation_error_deg);

}  // namespace mvr
