// The reprojection cost of an absolute pose, for ceres::TinySolver (not a public header; the test
// checks its analytic Jacobian against finite differences).
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "estimators/fundamental_matrix_cost.h"
#include "estimators/geometry_util.h"

namespace mvr::internal {

// Reprojection errors on the normalised image plane, two per correspondence, with iteratively
// reweighted Cauchy weights (see CauchyWeights). The 6 parameters are a chart of the pose at
// (R0, t0) by a left perturbation: (R, t) = (exp(w) R0, exp(w) t0 + dt). A point on or behind the
// camera makes its residuals infinite (a rejected step).
struct ReprojectionCost {
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 6 };
  using Scalar = double;

  const std::vector<Eigen::Vector2d>& points2D;
  const std::vector<Eigen::Vector3d>& points3D;
  Eigen::Matrix3d R0;
  Eigen::Vector3d t0;
  CauchyWeights weights;

  int NumResiduals() const { return 2 * static_cast<int>(points2D.size()); }

  bool operator()(const double* d, double* residuals, double* jacobian) const {
    const Eigen::Matrix3d dR = RotationFromAxisAngle(Eigen::Vector3d(d[0], d[1], d[2]));
    const Eigen::Vector3d dt(d[3], d[4], d[5]);
    const Eigen::Matrix3d R = dR * R0;
    const Eigen::Vector3d t = dR * t0;
    Eigen::Matrix3d Jl;
    if (jacobian) Jl = LeftJacobianSO3(Eigen::Vector3d(d[0], d[1], d[2]));
    const int m = NumResiduals();
    const int n = m / 2;
    if (jacobian) weights.BeginUpdate(n);
    for (int i = 0; i < n; ++i) {
      // q is the rotated point before the translation step: dp/dw = -[q]x J_l(w), dp/ddt = I.
      const Eigen::Vector3d q = R * points3D[i] + t;
      const Eigen::Vector3d p = q + dt;
      double* r = residuals + 2 * i;
      if (!(p.z() > 0)) {
        r[0] = r[1] = std::numeric_limits<double>::infinity();
        if (jacobian) {
          weights.Set(i, 0.0);
          for (int k = 0; k < 6; ++k) jacobian[k * m + 2 * i] = jacobian[k * m + 2 * i + 1] = 0.0;
        }
        continue;
      }
      const double iz = 1.0 / p.z();
      const double ex = p.x() * iz - points2D[i].x();
      const double ey = p.y() * iz - points2D[i].y();
      if (jacobian) weights.Set(i, ex * ex + ey * ey);
      const double sw = weights.SqrtWeight(i);
      r[0] = sw * ex;
      r[1] = sw * ey;
      if (!jacobian) continue;
      Eigen::Matrix<double, 2, 3> Jp;
      Jp << iz, 0, -p.x() * iz * iz, 0, iz, -p.y() * iz * iz;
      Jp *= sw;
      const Eigen::Matrix<double, 2, 3> Jw = -Jp * SkewMatrix(q) * Jl;
      for (int k = 0; k < 3; ++k) {
        jacobian[k * m + 2 * i] = Jw(0, k);
        jacobian[k * m + 2 * i + 1] = Jw(1, k);
        jacobian[(k + 3) * m + 2 * i] = Jp(0, k);
        jacobian[(k + 3) * m + 2 * i + 1] = Jp(1, k);
      }
    }
    return true;
  }
};

}  // namespace mvr::internal
