// The Sampson cost of a relative pose, for ceres::TinySolver (not a public header; the test checks
// its analytic Jacobian against finite differences).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "estimators/fundamental_matrix_cost.h"
#include "estimators/geometry_util.h"

namespace mvr::internal {

// Two unit vectors spanning the tangent plane of the unit sphere at t.
inline void TangentBasis(const Eigen::Vector3d& t, Eigen::Vector3d* b1, Eigen::Vector3d* b2) {
  const Eigen::Vector3d a =
      std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *b1 = t.cross(a).normalized();
  *b2 = t.cross(*b1).normalized();
}

// Signed Sampson distances of all correspondences to E = [t]x R, with iteratively reweighted
// Cauchy weights (see CauchyWeights). The 5 parameters are a chart of the pose manifold at
// (R0, t0): R = exp(w) R0 and t = (t0 + d1 b1 + d2 b2) / |.|, with (b1, b2) a basis of the tangent
// plane at t0. Analytic Jacobian: the Sampson distance's derivative in the entries of E times dE
// for a left rotation (carried to the chart by the left Jacobian of SO(3)) and for the tangent
// moves of t.
struct RelativePoseSampsonCost {
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 5 };
  using Scalar = double;

  const std::vector<Eigen::Vector2d>& x1;
  const std::vector<Eigen::Vector2d>& x2;
  Eigen::Matrix3d R0;
  Eigen::Vector3d t0, b1, b2;
  CauchyWeights weights;

  int NumResiduals() const { return static_cast<int>(x1.size()); }

  void Pose(const double* d, Eigen::Matrix3d* R, Eigen::Vector3d* v) const {
    *R = RotationFromAxisAngle(Eigen::Vector3d(d[0], d[1], d[2])) * R0;
    *v = t0 + d[3] * b1 + d[4] * b2;
  }

  bool operator()(const double* d, double* residuals, double* jacobian) const {
    Eigen::Matrix3d R;
    Eigen::Vector3d v;
    Pose(d, &R, &v);
    const double vn = v.norm();
    const Eigen::Vector3d t = v / vn;
    const Eigen::Matrix3d tx = SkewMatrix(t);
    const Eigen::Matrix3d E = tx * R;
    // dE/dtheta (9 x 5, row-major entries of E).
    Eigen::Matrix<double, 9, 5> G;
    if (jacobian) {
      const Eigen::Matrix3d P = (Eigen::Matrix3d::Identity() - t * t.transpose()) / vn;
      for (int k = 0; k < 5; ++k) {
        Eigen::Matrix3d dE;
        if (k < 3) {
          dE = tx * SkewMatrix(Eigen::Vector3d::Unit(k)) * R;
        } else {
          dE = SkewMatrix(P * (k == 3 ? b1 : b2)) * R;
        }
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) G(3 * a + b, k) = dE(a, b);
      }
      G.leftCols<3>() = G.leftCols<3>() * LeftJacobianSO3(Eigen::Vector3d(d[0], d[1], d[2]));
    }
    const int n = NumResiduals();
    if (jacobian) weights.BeginUpdate(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d a = x1[i].homogeneous(), b = x2[i].homogeneous();
      const Eigen::Vector3d Ea = E * a, Etb = E.transpose() * b;
      const double g = Ea.head<2>().squaredNorm() + Etb.head<2>().squaredNorm();
      if (!(g > 0)) {
        residuals[i] = 0.0;
        if (jacobian) {
          weights.Set(i, 0.0);
          for (int k = 0; k < 5; ++k) jacobian[k * n + i] = 0.0;
        }
        continue;
      }
      const double e = b.dot(Ea);
      const double inv_sqrt_g = 1.0 / std::sqrt(g);
      const double r = e * inv_sqrt_g;
      if (jacobian) weights.Set(i, r * r);
      const double sw = weights.SqrtWeight(i);
      residuals[i] = sw * r;
      if (!jacobian) continue;
      const double e_over_g = e / g;
      Eigen::Matrix<double, 1, 9> drdE;
      for (int ii = 0; ii < 3; ++ii) {
        for (int jj = 0; jj < 3; ++jj) {
          double val = b[ii] * a[jj];
          if (ii < 2) val -= e_over_g * Ea[ii] * a[jj];
          if (jj < 2) val -= e_over_g * Etb[jj] * b[ii];
          drdE(3 * ii + jj) = val * inv_sqrt_g * sw;
        }
      }
      const Eigen::Matrix<double, 1, 5> J = drdE * G;
      for (int k = 0; k < 5; ++k) jacobian[k * n + i] = J(k);
    }
    return true;
  }
};

}  // namespace mvr::internal
