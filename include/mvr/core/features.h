// Plain data shared by the features, matching and sfm stages (no algorithms here).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/rigid3.h"
#include "mvr/core/types.h"

namespace mvr {

// A keypoint in COLMAP's pixel convention (upper-left pixel centre at (0.5, 0.5)).
struct Keypoint {
  float x = 0.f;
  float y = 0.f;
  float scale = 1.f;        // in pixels of the input image (COLMAP's SCALE)
  float orientation = 0.f;  // radians, COLMAP's convention (counter-clockwise in image coords)
  float response = 0.f;     // detector response (for budgets); not exported to COLMAP
};

// One descriptor per row; SIFT-like descriptors are 128 bytes.
using FeatureDescriptors = Eigen::Matrix<uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct FeatureSet {
  std::string detector;  // e.g. "sift", "harris", "opencv-sift"
  int image_width = 0;
  int image_height = 0;
  std::vector<Keypoint> keypoints;
  FeatureDescriptors descriptors;  // keypoints.size() rows
};

struct FeatureMatch {
  point2D_t idx1 = kInvalidPoint2DIdx;
  point2D_t idx2 = kInvalidPoint2DIdx;
  bool operator==(const FeatureMatch& o) const { return idx1 == o.idx1 && idx2 == o.idx2; }
};
using FeatureMatches = std::vector<FeatureMatch>;

// How a verified pair of images relates (COLMAP's TwoViewGeometry configurations).
enum class TwoViewConfig : int {
  kUndefined = 0,
  kDegenerate = 1,    // too few inliers for any model
  kCalibrated = 2,    // essential matrix with known intrinsics, enough parallax
  kUncalibrated = 3,  // fundamental matrix only
  kPlanar = 4,        // homography explains the matches, with parallax (planar scene)
  kPanoramic = 5,     // homography, no translation (pure rotation)
  kPlanarOrPanoramic = 6,
};
const char* TwoViewConfigName(TwoViewConfig config);

// The verified geometry of a pair, as stored by the matching stage and read by sfm.
struct TwoViewGeometry {
  TwoViewConfig config = TwoViewConfig::kUndefined;
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();  // x2^T F x1 = 0 in pixels
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();  // x2^T E x1 = 0 in normalised coordinates
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();  // x2 ~ H x1 in pixels
  Rigid3d cam2_from_cam1;      // valid for kCalibrated / kPlanar (unit translation)
  double tri_angle_deg = 0.0;  // median triangulation angle of the inliers (calibrated case)
  int num_raw_matches = 0;
  FeatureMatches inlier_matches;
};

}  // namespace mvr
