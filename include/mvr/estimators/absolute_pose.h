// The pose of a calibrated camera from 2-D / 3-D correspondences (perspective-n-point).
// Observations are normalised image coordinates (on the plane z = 1, i.e. Camera::CamFromImg of
// the pixel), points are in world coordinates, the model is cam_from_world.
// Minimal solvers: P3P by Kneip or by Gao through OpenGV (up to four solutions); least squares:
// EPnP through OpenGV; polish: Levenberg-Marquardt on the reprojection errors with a Cauchy loss.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/core/rigid3.h"
#include "mvr/estimators/ransac.h"

namespace mvr {

// Squared reprojection errors on the normalised image plane; a point behind the camera (or on its
// plane) gets the largest double, so that RANSAC counts it as an outlier.
void AbsolutePoseResiduals(const std::vector<Eigen::Vector2d>& points2D,
                           const std::vector<Eigen::Vector3d>& points3D,
                           const Rigid3d& cam_from_world, std::vector<double>* squared_residuals);

// P3P after Kneip, Scaramuzza and Siegwart (CVPR 2011).
struct P3PKneipEstimator {
  using X = Eigen::Vector2d;  // normalised image coordinates
  using Y = Eigen::Vector3d;  // point in world coordinates
  using M = Rigid3d;          // cam_from_world
  static constexpr int kMinNumSamples = 3;
  static void Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                       std::vector<M>* models);
  static void Residuals(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                        const M& model, std::vector<double>* squared_residuals) {
    AbsolutePoseResiduals(points2D, points3D, model, squared_residuals);
  }
};

// P3P after Gao, Hou, Tang and Cheng (PAMI 2003).
struct P3PGaoEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector3d;
  using M = Rigid3d;
  static constexpr int kMinNumSamples = 3;
  static void Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                       std::vector<M>* models);
  static void Residuals(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                        const M& model, std::vector<double>* squared_residuals) {
    AbsolutePoseResiduals(points2D, points3D, model, squared_residuals);
  }
};

// EPnP (Lepetit, Moreno-Noguer and Fua, IJCV 2009) on any number >= 6 of correspondences.
struct EPnPEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector3d;
  using M = Rigid3d;
  static constexpr int kMinNumSamples = 6;
  static void Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                       std::vector<M>* models);
  static void Residuals(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                        const M& model, std::vector<double>* squared_residuals) {
    AbsolutePoseResiduals(points2D, points3D, model, squared_residuals);
  }
};

// Polishes cam_from_world by Levenberg-Marquardt on the normalised reprojection errors of the
// given correspondences, with a Cauchy loss of the given scale (normalised units; 0 = plain least
// squares). Returns false if the start is degenerate (points behind the camera) or a step fails.
bool RefineAbsolutePose(const std::vector<Eigen::Vector2d>& points2D,
                        const std::vector<Eigen::Vector3d>& points3D, Rigid3d* cam_from_world,
                        int max_iterations = 30, double cauchy_scale = 0.0);

// Local estimator for RANSAC: EPnP on the inliers as the least-squares fit, and the robust
// non-linear polish as Refine (Cauchy scale max_error / 2).
struct AbsolutePoseRefineEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector3d;
  using M = Rigid3d;
  static constexpr int kMinNumSamples = 6;
  static void Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                       std::vector<M>* models) {
    EPnPEstimator::Estimate(points2D, points3D, models);
  }
  static bool Refine(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                     const M& initial, double max_error, M* refined);
  static void Residuals(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                        const M& model, std::vector<double>* squared_residuals) {
    AbsolutePoseResiduals(points2D, points3D, model, squared_residuals);
  }
};

enum class P3PSolver { kKneip, kGao };

// RANSAC over a P3P solver with non-linear local optimisation. options.max_error is in normalised
// image units (a pixel threshold divided by the focal length).
RansacReport<Rigid3d> EstimateAbsolutePose(const std::vector<Eigen::Vector2d>& points2D,
                                           const std::vector<Eigen::Vector3d>& points3D,
                                           const RansacOptions& options,
                                           P3PSolver solver = P3PSolver::kKneip);

}  // namespace mvr
