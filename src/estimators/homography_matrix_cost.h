// The transfer cost of a homography on the unit sphere of its entries, for ceres::TinySolver (not
// a public header; the test checks its analytic Jacobian against finite differences).
#pragma once

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "estimators/geometry_util.h"

namespace mvr::internal {

// Robust transfer errors of all correspondences under H (forward x2 - H(x1), and with symmetric
// also backward x1 - H^-1(x2)): 2 or 4 residuals per correspondence, scaled so that their squared
// norm is the correspondence's squared error under iteratively reweighted Cauchy weights (one per
// correspondence, see CauchyWeights).
// H = T2^-1 Hn T1 (T1, T2 the Hartley normalisations) with vec(Hn) on the unit sphere; the 8
// parameters are a chart at vec(Hn0): vec(Hn) = (vec(Hn0) + B d) / |.|, B an orthonormal basis of
// the tangent space. A point mapped to infinity makes all residuals infinite (a rejected step).
struct HomographyTransferCost {
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = 8 };
  using Scalar = double;

  const std::vector<Eigen::Vector2d>& x1;
  const std::vector<Eigen::Vector2d>& x2;
  bool symmetric;
  Eigen::Matrix3d T1, T2inv;
  Eigen::Matrix<double, 9, 1> h0;
  Eigen::Matrix<double, 9, 8> B;
  CauchyWeights weights;

  int ResidualsPerPoint() const { return symmetric ? 4 : 2; }
  int NumResiduals() const { return ResidualsPerPoint() * static_cast<int>(x1.size()); }

  static Eigen::Matrix3d FromRowMajor(const Eigen::Matrix<double, 9, 1>& h) {
    Eigen::Matrix3d m;
    m << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
    return m;
  }

  Eigen::Matrix3d Compose(const double* d) const {
    const Eigen::Map<const Eigen::Matrix<double, 8, 1>> delta(d);
    return T2inv * FromRowMajor((h0 + B * delta).normalized()) * T1;
  }

  bool operator()(const double* d, double* residuals, double* jacobian) const {
    const Eigen::Map<const Eigen::Matrix<double, 8, 1>> delta(d);
    const Eigen::Matrix<double, 9, 1> v = h0 + B * delta;
    const double nv = v.norm();
    const Eigen::Matrix<double, 9, 1> h = v / nv;
    const Eigen::Matrix3d H = T2inv * FromRowMajor(h) * T1;
    const int m = NumResiduals(), k = ResidualsPerPoint();
    auto fail = [&]() {
      for (int j = 0; j < m; ++j) residuals[j] = std::numeric_limits<double>::infinity();
      if (jacobian) std::fill(jacobian, jacobian + 8 * m, 0.0);
      return true;
    };
    Eigen::Matrix3d Hinv = Eigen::Matrix3d::Zero();  // used only when symmetric
    if (symmetric) {
      const double det = H.determinant();
      if (!(std::abs(det) > 0)) return fail();
      Hinv = H.inverse();
    }
    Eigen::Matrix3d dH[8];
    if (jacobian) {
      // d vec(Hn) / d delta = (I - h h^T) B / |v|.
      const Eigen::Matrix<double, 9, 8> G = (B - h * (h.transpose() * B)) / nv;
      for (int j = 0; j < 8; ++j) dH[j] = T2inv * FromRowMajor(G.col(j)) * T1;
    }
    constexpr double kMin = std::numeric_limits<double>::min();
    if (jacobian) weights.BeginUpdate(static_cast<int>(x1.size()));
    for (size_t i = 0; i < x1.size(); ++i) {
      double* r = residuals + k * i;
      Eigen::Matrix<double, 4, 8> J;
      const Eigen::Vector3d a = x1[i].homogeneous();
      const Eigen::Vector3d p = H * a;
      if (!(std::abs(p.z()) > kMin)) return fail();
      r[0] = p.x() / p.z() - x2[i].x();
      r[1] = p.y() / p.z() - x2[i].y();
      if (jacobian) {
        for (int j = 0; j < 8; ++j) {
          const Eigen::Vector3d dp = dH[j] * a;
          J(0, j) = (dp.x() - p.x() / p.z() * dp.z()) / p.z();
          J(1, j) = (dp.y() - p.y() / p.z() * dp.z()) / p.z();
        }
      }
      if (symmetric) {
        const Eigen::Vector3d q = Hinv * x2[i].homogeneous();
        if (!(std::abs(q.z()) > kMin)) return fail();
        r[2] = q.x() / q.z() - x1[i].x();
        r[3] = q.y() / q.z() - x1[i].y();
        if (jacobian) {
          for (int j = 0; j < 8; ++j) {
            const Eigen::Vector3d dq = -(Hinv * (dH[j] * q));
            J(2, j) = (dq.x() - q.x() / q.z() * dq.z()) / q.z();
            J(3, j) = (dq.y() - q.y() / q.z() * dq.z()) / q.z();
          }
        }
      }
      if (jacobian) {
        double e2 = 0;
        for (int c = 0; c < k; ++c) e2 += r[c] * r[c];
        weights.Set(static_cast<int>(i), e2);
      }
      const double sw = weights.SqrtWeight(static_cast<int>(i));
      if (jacobian) {
        for (int c = 0; c < k; ++c) {
          for (int j = 0; j < 8; ++j) jacobian[j * m + k * i + c] = sw * J(c, j);
        }
      }
      for (int c = 0; c < k; ++c) r[c] *= sw;
    }
    return true;
  }
};

}  // namespace mvr::internal
