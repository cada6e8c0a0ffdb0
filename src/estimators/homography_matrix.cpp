#include "mvr/estimators/homography_matrix.h"

#include <cmath>
#include <limits>

#include <ceres/tiny_solver.h>
#include <Eigen/Dense>

#include "estimators/geometry_util.h"
#include "estimators/homography_matrix_cost.h"

namespace mvr {
namespace {

using internal::HartleyNormalization;
using internal::InverseNormalization;

// Twice the signed area of the triangle (a, b, c).
inline double Area2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d u = b - a, v = c - a;
  return u.x() * v.y() - u.y() * v.x();
}

// True if three of the four points are (nearly) collinear; points are Hartley-normalised (mean
// distance sqrt(2) from their centroid), so the threshold is scale-free.
bool HasCollinearTriple(const std::vector<Eigen::Vector2d>& p) {
  constexpr double kMinArea2 = 1e-6;
  return std::abs(Area2(p[0], p[1], p[2])) < kMinArea2 ||
         std::abs(Area2(p[0], p[1], p[3])) < kMinArea2 ||
         std::abs(Area2(p[0], p[2], p[3])) < kMinArea2 ||
         std::abs(Area2(p[1], p[2], p[3])) < kMinArea2;
}

inline bool Project(const Eigen::Matrix3d& H, const Eigen::Vector2d& x, Eigen::Vector2d* y) {
  const Eigen::Vector3d p = H * x.homogeneous();
  if (!(std::abs(p.z()) > std::numeric_limits<double>::min())) return false;
  *y = p.head<2>() / p.z();
  return true;
}

}  // namespace

void HomographyFourPointEstimator::Estimate(const std::vector<X>& x1, const std::vector<Y>& x2,
                                            std::vector<M>* models) {
  const size_t n = x1.size();
  if (n < 4) return;
  const Eigen::Matrix3d T1 = HartleyNormalization(x1);
  const Eigen::Matrix3d T2 = HartleyNormalization(x2);
  std::vector<Eigen::Vector2d> a(n), b(n);
  for (size_t i = 0; i < n; ++i) {
    a[i] = (T1 * x1[i].homogeneous()).head<2>();
    b[i] = (T2 * x2[i].homogeneous()).head<2>();
  }
  if (n == 4 && (HasCollinearTriple(a) || HasCollinearTriple(b))) return;
  // b x (Hn a) = 0: two rows per correspondence in the row-major entries of Hn.
  Eigen::Matrix<double, 9, 1> h;
  auto rows = [&](size_t i, Eigen::Matrix<double, 1, 9>* r1, Eigen::Matrix<double, 1, 9>* r2) {
    const Eigen::Vector3d ah = a[i].homogeneous();
    *r1 << 0, 0, 0, -ah.transpose(), b[i].y() * ah.transpose();
    *r2 << ah.transpose(), 0, 0, 0, -b[i].x() * ah.transpose();
  };
  if (n == 4) {
    // Null vector of the 8 x 9 system from a column-pivoted QR of its transpose.
    Eigen::Matrix<double, 9, 8> At;
    for (size_t i = 0; i < 4; ++i) {
      Eigen::Matrix<double, 1, 9> r1, r2;
      rows(i, &r1, &r2);
      At.col(2 * i) = r1.transpose();
      At.col(2 * i + 1) = r2.transpose();
    }
    const Eigen::ColPivHouseholderQR<Eigen::Matrix<double, 9, 8>> qr(At);
    const auto r = qr.matrixQR().diagonal().cwiseAbs();
    if (!(r(7) > 1e-10 * r(0))) return;
    const Eigen::Matrix<double, 9, 9> Q = qr.householderQ();
    h = Q.col(8);
  } else {
    Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
    for (size_t i = 0; i < n; ++i) {
      Eigen::Matrix<double, 1, 9> r1, r2;
      rows(i, &r1, &r2);
      AtA.selfadjointView<Eigen::Upper>().rankUpdate(r1.transpose());
      AtA.selfadjointView<Eigen::Upper>().rankUpdate(r2.transpose());
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(
        AtA.selfadjointView<Eigen::Upper>());
    if (eig.info() != Eigen::Success) return;
    if (!(eig.eigenvalues()(1) > 1e-12 * eig.eigenvalues()(8))) return;
    h = eig.eigenvectors().col(0);
  }
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  const Eigen::Matrix3d H = InverseNormalization(T2) * Hn * T1;
  const double norm = H.norm();
  if (!H.allFinite() || !(norm > 0)) return;
  models->push_back(H / norm);
}

void HomographyFourPointEstimator::Residuals(const std::vector<X>& x1, const std::vector<Y>& x2,
                                             const M& H, std::vector<double>* r) {
  const size_t n = x1.size();
  r->resize(n);
  const double h00 = H(0, 0), h01 = H(0, 1), h02 = H(0, 2);
  const double h10 = H(1, 0), h11 = H(1, 1), h12 = H(1, 2);
  const double h20 = H(2, 0), h21 = H(2, 1), h22 = H(2, 2);
  for (size_t i = 0; i < n; ++i) {
    const double ax = x1[i].x(), ay = x1[i].y();
    const double pz = h20 * ax + h21 * ay + h22;
    const double px = h00 * ax + h01 * ay + h02;
    const double py = h10 * ax + h11 * ay + h12;
    if (pz == 0) {
      (*r)[i] = std::numeric_limits<double>::max();
      continue;
    }
    const double iz = 1.0 / pz;
    const double dx = px * iz - x2[i].x(), dy = py * iz - x2[i].y();
    (*r)[i] = dx * dx + dy * dy;
  }
}

void HomographySymmetricEstimator::Residuals(const std::vector<X>& x1, const std::vector<Y>& x2,
                                             const M& H, std::vector<double>* r) {
  HomographyFourPointEstimator::Residuals(x1, x2, H, r);
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(H);
  if (!lu.isInvertible()) {
    std::fill(r->begin(), r->end(), std::numeric_limits<double>::max());
    return;
  }
  const Eigen::Matrix3d Hinv = lu.inverse();
  for (size_t i = 0; i < x1.size(); ++i) {
    Eigen::Vector2d back;
    if ((*r)[i] == std::numeric_limits<double>::max() || !Project(Hinv, x2[i], &back)) {
      (*r)[i] = std::numeric_limits<double>::max();
      continue;
    }
    (*r)[i] += (back - x1[i]).squaredNorm();
  }
}

bool RefineHomography(const std::vector<Eigen::Vector2d>& x1,
                      const std::vector<Eigen::Vector2d>& x2, Eigen::Matrix3d* H_inout,
                      bool symmetric, int max_iterations, double cauchy_scale) {
  const size_t n = x1.size();
  if (n < 4 || !H_inout->allFinite()) return false;
  const Eigen::Matrix3d T1 = HartleyNormalization(x1);
  const Eigen::Matrix3d T2 = HartleyNormalization(x2);
  // H = T2^-1 Hn T1, vec(Hn) a unit 9-vector.
  Eigen::Matrix3d Hn = T2 * (*H_inout) * InverseNormalization(T1);
  if (!(Hn.norm() > 0)) return false;
  Hn /= Hn.norm();
  internal::HomographyTransferCost cost{x1, x2, symmetric, T1, InverseNormalization(T2),
                                        {}, {}, {}};
  cost.weights.s2 = cauchy_scale > 0 ? cauchy_scale * cauchy_scale : 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) cost.h0(3 * a + b) = Hn(a, b);
  // The tangent space at h0: the last 8 columns of the Householder reflection taking h0 to e1.
  const Eigen::HouseholderQR<Eigen::Matrix<double, 9, 1>> qr(cost.h0);
  const Eigen::Matrix<double, 9, 9> Q = qr.householderQ();
  cost.B = Q.rightCols<8>();
  Eigen::Matrix<double, 8, 1> d = Eigen::Matrix<double, 8, 1>::Zero();
  Eigen::VectorXd residuals(cost.NumResiduals());
  cost(d.data(), residuals.data(), nullptr);
  const double squared_norm0 =
      cost.weights.WeightedSquaredNorm(residuals, cost.ResidualsPerPoint());
  if (!std::isfinite(squared_norm0)) return false;
  ceres::TinySolver<internal::HomographyTransferCost> solver;
  internal::SetRefinementOptions(max_iterations, squared_norm0, &solver);
  solver.Solve(cost, &d);
  const Eigen::Matrix3d H = cost.Compose(d.data());
  const double norm = H.norm();
  if (!H.allFinite() || !(norm > 0)) return false;
  *H_inout = H / norm;
  return true;
}

bool HomographyFourPointEstimator::Refine(const std::vector<X>& x1, const std::vector<Y>& x2,
                                          const M& initial, double max_error, M* refined) {
  *refined = initial;
  return RefineHomography(x1, x2, refined, false, 10, max_error);
}

bool HomographySymmetricEstimator::Refine(const std::vector<X>& x1, const std::vector<Y>& x2,
                                          const M& initial, double max_error, M* refined) {
  *refined = initial;
  return RefineHomography(x1, x2, refined, true, 10, max_error);
}

std::vector<HomographyDecomposition> DecomposeHomographyMatrix(const Eigen::Matrix3d& Hn) {
  std::vector<HomographyDecomposition> out;
  if (!Hn.allFinite()) return out;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(Hn, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv(1) > 0) || !(sv(2) >= 0)) return out;
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  const double s = U.determinant() * V.determinant();
  const double l1 = sv(0) / sv(1), l3 = sv(2) / sv(1);
  // Hn / sv(1) = U diag(l1, 1, l3) V^T = d R + T n^T (Faugeras), d = s * d', R = s U R' V^T,
  // T = U t', n = V n'; our form divides by d: Hn ~ R + (T / d) n^T.
  if (l1 - l3 < 1e-9) {
    // A multiple of a rotation: no parallax.
    HomographyDecomposition dec;
    dec.R = s * U * V.transpose();
    dec.t.setZero();
    dec.n = Eigen::Vector3d::UnitZ();
    out.push_back(dec);
    return out;
  }
  const double den = l1 * l1 - l3 * l3;
  const double x1 = std::sqrt(std::max(0.0, (l1 * l1 - 1.0) / den));
  const double x3 = std::sqrt(std::max(0.0, (1.0 - l3 * l3) / den));
  for (int d_sign : {1, -1}) {
    const double d = s * d_sign;
    if (d < 0) continue;  // reads Hn with a negative scale
    for (double e1 : {1.0, -1.0}) {
      for (double e3 : {1.0, -1.0}) {
        Eigen::Matrix3d Rp;
        Eigen::Vector3d tp;
        const Eigen::Vector3d np(e1 * x1, 0.0, e3 * x3);
        if (d_sign > 0) {
          const double st = (l1 - l3) * e1 * e3 * x1 * x3;
          const double ct = l1 * x3 * x3 + l3 * x1 * x1;
          Rp << ct, 0, -st, 0, 1, 0, st, 0, ct;
          tp << (l1 - l3) * e1 * x1, 0, -(l1 - l3) * e3 * x3;
        } else {
          const double sp = (l1 + l3) * e1 * e3 * x1 * x3;
          const double cp = l3 * x1 * x1 - l1 * x3 * x3;
          Rp << cp, 0, sp, 0, -1, 0, sp, 0, -cp;
          tp << (l1 + l3) * e1 * x1, 0, (l1 + l3) * e3 * x3;
        }
        HomographyDecomposition dec;
        dec.R = s * U * Rp * V.transpose();
        dec.t = U * tp / d;
        dec.n = V * np;
        out.push_back(dec);
      }
    }
  }
  return out;
}

Eigen::Matrix3d HomographyFromPlane(const Rigid3d& cam2_from_cam1, const Eigen::Vector3d& n) {
  return cam2_from_cam1.rotation.toRotationMatrix() + cam2_from_cam1.translation * n.transpose();
}

int PoseFromHomographyMatrix(const Eigen::Matrix3d& Hn_in, const std::vector<Eigen::Vector2d>& x1,
                             const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                             Eigen::Vector3d* normal) {
  MVR_CHECK(x1.size() == x2.size());
  if (!Hn_in.allFinite() || !(Hn_in.norm() > 0)) return 0;
  // Fix the sign of Hn so that it maps x1 to a positive multiple of x2 for most correspondences.
  int positive = 0;
  for (size_t i = 0; i < x1.size(); ++i) {
    positive += x2[i].homogeneous().dot(Hn_in * x1[i].homogeneous()) > 0;
  }
  const Eigen::Matrix3d Hn = 2 * positive >= static_cast<int>(x1.size()) ? Hn_in : -Hn_in;
  const std::vector<HomographyDecomposition> decs = DecomposeHomographyMatrix(Hn);
  int best_count = 0;
  for (const HomographyDecomposition& dec : decs) {
    // Points on the plane n^T X = 1 of camera 1: X1 = x1 / (n^T x1); in front of both cameras.
    int count = 0;
    const bool rotation_only = dec.t.squaredNorm() == 0;
    for (size_t i = 0; i < x1.size(); ++i) {
      const Eigen::Vector3d r1 = x1[i].homogeneous();
      if (rotation_only) {
        count += (dec.R * r1).z() > 0;
        continue;
      }
      const double nd = dec.n.dot(r1);
      if (!(nd > 0)) continue;
      const Eigen::Vector3d X2 = dec.R * (r1 / nd) + dec.t;
      count += X2.z() > 0;
    }
    if (count > best_count) {
      best_count = count;
      *cam2_from_cam1 = Rigid3d(Eigen::Quaterniond(dec.R).normalized(), dec.t);
      if (normal) *normal = dec.n;
    }
  }
  return best_count;
}

RansacReport<Eigen::Matrix3d> EstimateHomography(const std::vector<Eigen::Vector2d>& x1,
                                                 const std::vector<Eigen::Vector2d>& x2,
                                                 const RansacOptions& options,
                                                 bool symmetric_error) {
  if (symmetric_error) {
    return Ransac<HomographySymmetricEstimator>(options).Estimate(x1, x2);
  }
  return Ransac<HomographyFourPointEstimator>(options).Estimate(x1, x2);
}

}  // namespace mvr
