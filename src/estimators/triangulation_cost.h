// The reprojection cost of one point seen by several views, for ceres::TinySolver (not a public
// header; the test checks its analytic Jacobian against finite differences).
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Core>

#include "mvr/estimators/triangulation.h"

namespace mvr::internal {

// Residuals w_i (pi(P_i X) - x_i), two per view, pi the perspective division; the parameters are
// the point X itself. A point on or behind a camera gets infinite residuals, which TinySolver
// rejects as a step.
struct PointReprojectionCost {
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 3 };
  using Scalar = double;

  const std::vector<Matrix3x4d>& cams_from_world;
  const std::vector<Eigen::Vector2d>& points;
  const std::vector<double>* weights;  // per view, or null for 1

  int NumResiduals() const { return 2 * static_cast<int>(points.size()); }

  // jacobian: NumResiduals() x 3, column-major, or null.
  bool operator()(const double* xyz, double* residuals, double* jacobian) const {
    const Eigen::Vector3d X(xyz[0], xyz[1], xyz[2]);
    const int m = NumResiduals();
    for (size_t i = 0; i < points.size(); ++i) {
      const Matrix3x4d& P = cams_from_world[i];
      const Eigen::Vector3d q = P.leftCols<3>() * X + P.col(3);
      const double w = weights ? (*weights)[i] : 1.0;
      const int r = 2 * static_cast<int>(i);
      if (!(q.z() > 0)) {
        residuals[r] = residuals[r + 1] = std::numeric_limits<double>::infinity();
        if (jacobian) {
          for (int k = 0; k < 3; ++k) jacobian[k * m + r] = jacobian[k * m + r + 1] = 0.0;
        }
        continue;
      }
      const double iz = 1.0 / q.z();
      const double u = q.x() * iz, v = q.y() * iz;
      residuals[r] = w * (u - points[i].x());
      residuals[r + 1] = w * (v - points[i].y());
      if (jacobian) {
        // d(q_x / q_z)/dX = (P_0 - u P_2) / q_z, and alike for y.
        for (int k = 0; k < 3; ++k) {
          jacobian[k * m + r] = w * (P(0, k) - u * P(2, k)) * iz;
          jacobian[k * m + r + 1] = w * (P(1, k) - v * P(2, k)) * iz;
        }
      }
    }
    return true;
  }
};

}  // namespace mvr::internal
