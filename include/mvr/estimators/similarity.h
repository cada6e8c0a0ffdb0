// Similarity transforms between point sets: Umeyama's closed form, and its robust form inside
// RANSAC (for aligning camera centres of a reconstruction to ground truth or to another model).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/core/rigid3.h"
#include "mvr/estimators/ransac.h"

namespace mvr {

// Least-squares dst_from_src with dst_i ~ s R src_i + t (Umeyama 1991). Returns false for fewer
// than 3 points, or points that are (nearly) collinear, where the rotation is not determined.
bool EstimateSim3(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                  Sim3d* dst_from_src);

// The RANSAC estimator (sample of 3; the local estimator is the same closed form on all inliers).
struct Sim3Estimator {
  using X = Eigen::Vector3d;
  using Y = Eigen::Vector3d;
  using M = Sim3d;
  static constexpr int kMinNumSamples = 3;
  static void Estimate(const std::vector<X>& src, const std::vector<Y>& dst,
                       std::vector<M>* models);
  static void Residuals(const std::vector<X>& src, const std::vector<Y>& dst, const M& model,
                        std::vector<double>* squared_residuals);
};

// Robust dst_from_src: RANSAC with inlier threshold options.max_error (in dst units).
RansacReport<Sim3d> EstimateSim3Robust(const std::vector<Eigen::Vector3d>& src,
                                       const std::vector<Eigen::Vector3d>& dst,
                                       const RansacOptions& options);

}  // namespace mvr
