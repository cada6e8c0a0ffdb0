// The essential matrix between two calibrated views: x2^T E x1 = 0 for normalised image
// coordinates x1, x2 (Camera::CamFromImg), E = [t]x R with cam2_from_cam1 = (R, t).
// Minimal solver: Stewenius' five-point algorithm through OpenGV; least-squares refinement: the
// normalised eight-point algorithm projected onto the essential manifold.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/core/rigid3.h"
#include "mvr/estimators/ransac.h"

namespace mvr {

struct EssentialMatrixFivePointEstimator {
  using X = Eigen::Vector2d;  // normalised coordinates in image 1
  using Y = Eigen::Vector2d;  // normalised coordinates in image 2
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 5;
  // Up to 10 essential matrices (OpenGV's fivept_stewenius, real solutions), normalised to unit
  // Frobenius norm.
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models);
  // Squared Sampson distances (normalised image units).
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& E,
                        std::vector<double>* squared_residuals);
};

// Least-squares E from >= 8 correspondences (for local optimisation inside RANSAC).
struct EssentialMatrixEightPointEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector2d;
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 8;
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models);
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& E,
                        std::vector<double>* squared_residuals) {
    EssentialMatrixFivePointEstimator::Residuals(x1, x2, E, squared_residuals);
  }
};

// Local estimator for RANSAC: Levenberg-Marquardt on the essential manifold (rotation and unit
// translation, 5 degrees of freedom) minimising a robust cost of the Sampson distances, started
// from the current model. Much more accurate than re-running a linear solver on the inliers.
struct EssentialMatrixRefineEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector2d;
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 6;
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models) {
    EssentialMatrixEightPointEstimator::Estimate(x1, x2, models);
  }
  // Cauchy loss with scale max_error / 2 on the Sampson distances.
  static bool Refine(const std::vector<X>& x1, const std::vector<Y>& x2, const M& initial,
                     double max_error, M* refined);
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& E,
                        std::vector<double>* squared_residuals) {
    EssentialMatrixFivePointEstimator::Residuals(x1, x2, E, squared_residuals);
  }
};

// Polishes a relative pose (unit translation) by Levenberg-Marquardt on the Sampson distances of
// the given correspondences, with a Cauchy loss of the given scale (normalised image units; 0 =
// plain least squares). Returns false for a degenerate start.
bool RefineRelativePose(const std::vector<Eigen::Vector2d>& x1,
                        const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                        int max_iterations = 20, double cauchy_scale = 0.0);

// Squared Sampson distance of one correspondence to x2^T M x1 = 0 (for E in normalised or F in
// pixel coordinates).
double SquaredSampsonError(const Eigen::Matrix3d& M, const Eigen::Vector2d& x1,
                           const Eigen::Vector2d& x2);

// The pose cam2_from_cam1 (unit translation) among the four decompositions of E that puts the most
// of the given correspondences in front of both cameras. Returns that number; fills in_front (one
// flag per correspondence) if not null. Returns 0 for a degenerate E.
int PoseFromEssentialMatrix(const Eigen::Matrix3d& E, const std::vector<Eigen::Vector2d>& x1,
                            const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                            std::vector<char>* in_front = nullptr);

// The essential matrix of a relative pose: [t]x R.
Eigen::Matrix3d EssentialMatrixFromPose(const Rigid3d& cam2_from_cam1);

// RANSAC over the five-point solver with non-linear local optimisation (Sampson distance).
// max_error in the options is in normalised image units (a pixel threshold divided by the focal
// length).
RansacReport<Eigen::Matrix3d> EstimateEssentialMatrix(const std::vector<Eigen::Vector2d>& x1,
                                                      const std::vector<Eigen::Vector2d>& x2,
                                                      const RansacOptions& options);

}  // namespace mvr
