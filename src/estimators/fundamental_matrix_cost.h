// The Sampson cost of a fundamental matrix on its rank-2 manifold, for ceres::TinySolver (not a
// public header; the test checks its analytic Jacobian against finite differences).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "estimators/geometry_util.h"

namespace mvr::internal {

// Left Jacobian of SO(3): exp(w + dw) = exp(J_l(w) dw) exp(w) to first order, which carries a
// derivative for a left perturbation of exp(w) R0 over to the chart parameter w.
inline Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const Eigen::Matrix3d W = SkewMatrix(w);
  if (theta2 < 1e-12) return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  const double theta = std::sqrt(theta2);
  return Eigen::Matrix3d::Identity() + (1 - std::cos(theta)) / theta2 * W +
         (theta - std::sin(theta)) / (theta2 * theta) * W * W;
}

// Signed Sampson distances of all correspondences to x2^T F x1 = 0, with iteratively reweighted
// Cauchy weights (see CauchyWeights). F = T2^T U diag(1, s, 0) V^T T1
// (T1, T2 the Hartley normalisations) keeps rank 2; the 7 parameters are a chart at
// (U0, V0, s0): U = exp(wu) U0, V = exp(wv) V0, s = s0 + ds. Analytic Jacobian: the Sampson
// distance's derivative in the entries of F, times dF for left rotations of U and V (carried to
// the chart by the left Jacobian of SO(3)) and for s.
struct FundamentalSampsonCost {
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 7 };
  using Scalar = double;

  const std::vector<Eigen::Vector2d>& x1;
  const std::vector<Eigen::Vector2d>& x2;
  Eigen::Matrix3d T1, T2, U0, V0;
  double s0;
  CauchyWeights weights;

  int NumResiduals() const { return static_cast<int>(x1.size()); }

  void Factors(const double* d, Eigen::Matrix3d* U, Eigen::Matrix3d* V, double* s) const {
    *U = RotationFromAxisAngle(Eigen::Vector3d(d[0], d[1], d[2])) * U0;
    *V = RotationFromAxisAngle(Eigen::Vector3d(d[3], d[4], d[5])) * V0;
    *s = s0 + d[6];
  }

  Eigen::Matrix3d Compose(const double* d) const {
    Eigen::Matrix3d U, V;
    double s;
    Factors(d, &U, &V, &s);
    return T2.transpose() * U * Eigen::Vector3d(1, s, 0).asDiagonal() * V.transpose() * T1;
  }

  bool operator()(const double* d, double* residuals, double* jacobian) const {
    Eigen::Matrix3d U, V;
    double s;
    Factors(d, &U, &V, &s);
    const Eigen::Matrix3d Fn = U * Eigen::Vector3d(1, s, 0).asDiagonal() * V.transpose();
    const Eigen::Matrix3d F = T2.transpose() * Fn * T1;
    // dF/dtheta (9 x 7, row-major entries of F).
    Eigen::Matrix<double, 9, 7> G;
    if (jacobian) {
      for (int k = 0; k < 7; ++k) {
        Eigen::Matrix3d dFn;
        if (k < 3) {
          dFn = SkewMatrix(Eigen::Vector3d::Unit(k)) * Fn;
        } else if (k < 6) {
          dFn = -Fn * SkewMatrix(Eigen::Vector3d::Unit(k - 3));
        } else {
          dFn = U.col(1) * V.col(1).transpose();
        }
        const Eigen::Matrix3d dF = T2.transpose() * dFn * T1;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) G(3 * a + b, k) = dF(a, b);
      }
      G.leftCols<3>() = G.leftCols<3>() * LeftJacobianSO3(Eigen::Vector3d(d[0], d[1], d[2]));
      G.middleCols<3>(3) = G.middleCols<3>(3) * LeftJacobianSO3(Eigen::Vector3d(d[3], d[4], d[5]));
    }
    const int n = NumResiduals();
    if (jacobian) weights.BeginUpdate(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d a = x1[i].homogeneous(), b = x2[i].homogeneous();
      const Eigen::Vector3d Fa = F * a, Ftb = F.transpose() * b;
      const double g = Fa.head<2>().squaredNorm() + Ftb.head<2>().squaredNorm();
      if (!(g > 0)) {
        residuals[i] = 0.0;
        if (jacobian) {
          weights.Set(i, 0.0);
          for (int k = 0; k < 7; ++k) jacobian[k * n + i] = 0.0;
        }
        continue;
      }
      const double e = b.dot(Fa);
      const double inv_sqrt_g = 1.0 / std::sqrt(g);
      const double r = e * inv_sqrt_g;
      if (jacobian) weights.Set(i, r * r);
      const double dfr = weights.SqrtWeight(i);
      residuals[i] = dfr * r;
      if (!jacobian) continue;
      // d r / d F_ij = (b_i a_j - (e/g) ([i<2] Fa_i a_j + [j<2] Ftb_j b_i)) / sqrt(g)
      const double e_over_g = e / g;
      Eigen::Matrix<double, 1, 9> drdF;
      for (int ii = 0; ii < 3; ++ii) {
        for (int jj = 0; jj < 3; ++jj) {
          double v = b[ii] * a[jj];
          if (ii < 2) v -= e_over_g * Fa[ii] * a[jj];
          if (jj < 2) v -= e_over_g * Ftb[jj] * b[ii];
          drdF(3 * ii + jj) = v * inv_sqrt_g * dfr;
        }
      }
      const Eigen::Matrix<double, 1, 7> J = drdF * G;
      for (int k = 0; k < 7; ++k) jacobian[k * n + i] = J(k);
    }
    return true;
  }
};

}  // namespace mvr::internal
