// The homography between two views of a plane (or of any scene under pure rotation): x2 ~ H x1.
// Minimal solver and least squares: the Hartley-normalised direct linear transform (DLT) on 4 or
// more correspondences; local optimisation: Levenberg-Marquardt on the transfer error with a robust
// loss. Residuals: the squared one-sided transfer error |x2 - H x1|^2 (COLMAP's choice), or the
// symmetric transfer error |x2 - H x1|^2 + |x1 - H^-1 x2|^2 (HomographySymmetricEstimator).
// Decomposition of a calibrated homography into the relative pose and the plane (Faugeras).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/core/rigid3.h"
#include "mvr/estimators/ransac.h"

namespace mvr {

struct HomographyFourPointEstimator {
  using X = Eigen::Vector2d;  // pixel in image 1
  using Y = Eigen::Vector2d;  // pixel in image 2
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 4;
  // One H (unit Frobenius norm) from >= 4 correspondences, none for a degenerate minimal sample
  // (three of the four points collinear in either image).
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models);
  // Squared one-sided transfer error |x2 - H x1|^2 (pixels^2).
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& H,
                        std::vector<double>* squared_residuals);
  // Robust LM on the one-sided transfer error, Cauchy loss of scale max_error.
  static bool Refine(const std::vector<X>& x1, const std::vector<Y>& x2, const M& initial,
                     double max_error, M* refined);
};

struct HomographySymmetricEstimator {
  using X = Eigen::Vector2d;
  using Y = Eigen::Vector2d;
  using M = Eigen::Matrix3d;
  static constexpr int kMinNumSamples = 4;
  static void Estimate(const std::vector<X>& x1, const std::vector<Y>& x2, std::vector<M>* models) {
    HomographyFourPointEstimator::Estimate(x1, x2, models);
  }
  // Squared symmetric transfer error |x2 - H x1|^2 + |x1 - H^-1 x2|^2 (pixels^2).
  static void Residuals(const std::vector<X>& x1, const std::vector<Y>& x2, const M& H,
                        std::vector<double>* squared_residuals);
  static bool Refine(const std::vector<X>& x1, const std::vector<Y>& x2, const M& initial,
                     double max_error, M* refined);
};

// Polishes H on the given correspondences by LM on the transfer errors (symmetric or one-sided)
// with a Cauchy loss of the given scale (pixels; 0 = plain least squares). Returns false for a
// degenerate start or fewer than 4 correspondences (H unchanged).
bool RefineHomography(const std::vector<Eigen::Vector2d>& x1,
                      const std::vector<Eigen::Vector2d>& x2, Eigen::Matrix3d* H, bool symmetric,
                      int max_iterations = 20, double cauchy_scale = 0.0);

// One reading of a calibrated homography Hn = K2^-1 H K1 (up to a positive scale): Hn ~ R + t n^T
// with cam2_from_cam1 = (R, t) and the plane n^T X = 1 in camera 1 coordinates, |n| = 1; so t is in
// units of the plane's distance from camera 1, and |t| measures the parallax.
struct HomographyDecomposition {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  Eigen::Vector3d n;  // unit normal
};

// The decompositions of Hn (Faugeras' SVD method): of the 8 sign combinations, the 4 that read Hn
// with a positive scale are returned (1 when Hn is a multiple of a rotation: t = 0). Which of them
// is physical is decided by the correspondences (PoseFromHomographyMatrix).
std::vector<HomographyDecomposition> DecomposeHomographyMatrix(const Eigen::Matrix3d& Hn);

// The pose cam2_from_cam1 among the decompositions of Hn that puts the most of the given normalised
// correspondences in front of both cameras (the translation keeps its plane-distance scale: its
// norm measures the parallax; zero for a pure rotation). Returns that number (0 if none).
int PoseFromHomographyMatrix(const Eigen::Matrix3d& Hn, const std::vector<Eigen::Vector2d>& x1,
                             const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                             Eigen::Vector3d* normal = nullptr);

// Hn = R + t n^T of a pose and a plane n^T X = 1 (camera 1 coordinates).
Eigen::Matrix3d HomographyFromPlane(const Rigid3d& cam2_from_cam1, const Eigen::Vector3d& n);

// RANSAC over the four-point DLT with robust local optimisation; max_error in pixels.
RansacReport<Eigen::Matrix3d> EstimateHomography(const std::vector<Eigen::Vector2d>& x1,
                                                 const std::vector<Eigen::Vector2d>& x2,
                                                 const RansacOptions& options,
                                                 bool symmetric_error = false);

}  // namespace mvr
