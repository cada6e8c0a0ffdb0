// Feature detector/descriptor quality on an image pair with ground truth (plain data in, metrics
// out): keypoints of view 1 are moved into view 2 through the true depth of view 1 and the true
// cameras and poses, and vice versa.
//
//   covisible   a keypoint whose surface point (true depth) projects into the other image and is
//               visible there (the other view's true depth agrees within depth_tolerance).
//   repeated    a covisible keypoint with a keypoint of the other view within max_error_px of
//               its transfer and of a consistent scale (scale ratio within max_scale_ratio of the
//               expected ratio f2 z1 / (f1 z2)).
//   repeatability = (repeated1 + repeated2) / (covisible1 + covisible2)   (symmetric, in [0,1])
//   matches     nearest neighbours by L2 descriptor distance that pass Lowe's ratio test (and a
//               mutual check when cross_check), over all keypoints;
//   correct     a match whose keypoint 1 is covisible and transfers within max_error_px of its
//               keypoint 2;
//   matching score = correct / matches.
#pragma once

#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/camera.h"
#include "mvr/core/features.h"
#include "mvr/core/rigid3.h"

namespace mvr {

// One view's ground truth. depth: z-depth per pixel (camera z of the surface), +inf or <= 0 where
// there is no surface; its size must be the camera's.
struct FeatureEvalView {
  Camera camera;
  Rigid3d cam_from_world;
  const BitmapF* depth = nullptr;
};

struct FeatureMetricsOptions {
  double max_error_px = 2.5;      // transfer error of a repeated keypoint / correct match
  double max_scale_ratio = 2.0;   // <= 0: scale not checked
  double depth_tolerance = 0.02;  // relative, for the visibility test
  double ratio = 0.8;             // Lowe's ratio of the nearest to the second-nearest distance
  bool cross_check = true;        // keep mutual nearest neighbours only
  void Check() const;
};

struct FeaturePairMetrics {
  int num_keypoints1 = 0, num_keypoints2 = 0;
  int num_covisible1 = 0, num_covisible2 = 0;
  int num_repeated1 = 0, num_repeated2 = 0;
  double repeatability = 0.0;
  int num_matches = 0;
  int num_correct_matches = 0;
  double matching_score = 0.0;
};

// Where the pixel xy (COLMAP convention) of view `from` lands in view `to`, through from's true
// depth; false when there is no surface, it leaves the image or is hidden in `to`. scale_change
// (optional) is the expected ratio of feature scales, f_to z_from / (f_from z_to).
bool TransferPixel(const FeatureEvalView& from, const FeatureEvalView& to,
                   const Eigen::Vector2d& xy, double depth_tolerance, Eigen::Vector2d* xy_to,
                   double* scale_change = nullptr);

// Brute-force L2 matching with the ratio test (and mutual check).
FeatureMatches MatchDescriptorsRatioTest(const FeatureDescriptors& d1, const FeatureDescriptors& d2,
                                         double ratio, bool cross_check);

FeaturePairMetrics EvaluateFeaturePair(const std::vector<Keypoint>& keypoints1,
                                       const FeatureDescriptors& descriptors1,
                                       const FeatureEvalView& view1,
                                       const std::vector<Keypoint>& keypoints2,
                                       const FeatureDescriptors& descriptors2,
                                       const FeatureEvalView& view2,
                                       const FeatureMetricsOptions& options = {});

}  // namespace mvr
