// The fundamental matrix between two uncalibrated views: x2^T F x1 = 0 for pixels x1, x2 (rank 2).
// Minimal solver: Hartley-normalised seven-point algorithm (up to three solutions); least squares:
// the normalised eight-point algorithm with the rank-2 constraint enforced; local optimisation:
// Levenberg-Marquardt on the rank-2 manifold minimising a robust cost of the Sampson distances.
// Residuals are squared Sampson distances in pixels (SquaredSampsonError, essential_matrix.h).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/estimators/ransac.h"

namespace mvr {

struct FundamentalMatrixSevenPointEstimator {
  using X = Eigen::Vector2d;  // pixel in image 1
  using Y = Eigen::Vector2d;  // pixel in image 2
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 7;
  // Up to three rank-2 fundamental matrices of unit Frobenius norm (none for a degenerate sample).
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models);
  // Squared Sampson distances (pixels^2).
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& F,
                        std::vector<double>* squared_residuals);
};

// Least-squares F from >= 8 correspondences, rank 2 enforced by zeroing the smallest singular
// value.
struct FundamentalMatrixEightPointEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector2d;
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 8;
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models);
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& F,
                        std::vector<double>* squared_residuals) {
    FundamentalMatrixSevenPointEstimator::Residuals(x1, x2, F, squared_residuals);
  }
};

// Local estimator for RANSAC: robust Levenberg-Marquardt from the current model (see Refine).
struct FundamentalMatrixRefineEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector2d;
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 8;
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models) {
    FundamentalMatrixEightPointEstimator::Estimate(x1, x2, models);
  }
  // Cauchy loss with scale max_error / 2 on the Sampson distances, 7 degrees of freedom
  // (F = U diag(1, s, 0) V^T, with U and V rotated and s moved).
  static bool Refine(const std::vector<X>& x1, const std::vector<Y>& x2, const M& initial,
                     double max_error, M* refined);
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& F,
                        std::vector<double>* squared_residuals) {
    FundamentalMatrixSevenPointEstimator::Residuals(x1, x2, F, squared_residuals);
  }
};

// Polishes F (any scale, rank 2 enforced first) on the given correspondences by LM on the Sampson
// distances with a Cauchy loss of the given scale (pixels; 0 = plain least squares). Returns false
// for a degenerate start or fewer than 8 correspondences; F is then unchanged.
bool RefineFundamentalMatrix(const std::vector<Eigen::Vector2d>& x1,
                             const std::vector<Eigen::Vector2d>& x2, Eigen::Matrix3d* F,
                             int max_iterations = 20, double cauchy_scale = 0.0);

// F from calibrated poses: F = K2^-T [t]x R K1^-1 (unit Frobenius norm), for evaluation against
// ground truth and for turning an essential matrix into pixels.
Eigen::Matrix3d FundamentalFromEssentialMatrix(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K1,
                                               const Eigen::Matrix3d& K2);

// RANSAC over the seven-point solver with non-linear local optimisation; max_error in pixels.
RansacReport<Eigen::Matrix3d> EstimateFundamentalMatrix(const std::vector<Eigen::Vector2d>& x1,
                                                        const std::vector<Eigen::Vector2d>& x2,
                                                        const RansacOptions& options);

}  // namespace mvr
