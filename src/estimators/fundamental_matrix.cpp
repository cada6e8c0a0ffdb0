#include "mvr/estimators/fundamental_matrix.h"

#include <cmath>
#include <limits>

#include <ceres/tiny_solver.h>
#include <Eigen/Dense>

#include "estimators/fundamental_matrix_cost.h"
#include "estimators/geometry_util.h"

namespace mvr {
namespace {

using internal::HartleyNormalization;
using internal::InverseNormalization;

// Row of the linear system b^T F a = 0 in the entries of F (row-major).
inline Eigen::Matrix<double, 1, 9> EpipolarRow(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Matrix<double, 1, 9> row;
  row << b.x() * a.x(), b.x() * a.y(), b.x() * a.z(), b.y() * a.x(), b.y() * a.y(), b.y() * a.z(),
      b.z() * a.x(), b.z() * a.y(), b.z() * a.z();
  return row;
}

inline Eigen::Matrix3d MatrixFromRowMajor(const Eigen::Matrix<double, 9, 1>& v) {
  Eigen::Matrix3d m;
  m << v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7), v(8);
  return m;
}

}  // namespace

void FundamentalMatrixSevenPointEstimator::Estimate(const std::vector<X>& x1,
                                                    const std::vector<Y>& x2,
                                                    std::vector<M>* models) {
  if (x1.size() < 7) return;
  const Eigen::Matrix3d T1 = HartleyNormalization(x1);
  const Eigen::Matrix3d T2 = HartleyNormalization(x2);
  // The two-dimensional null space of the 7 x 9 system: the orthogonal complement of the row
  // space, from a column-pivoted QR of its transpose (much cheaper than an SVD).
  Eigen::Matrix<double, 9, 7> At;
  for (int i = 0; i < 7; ++i) {
    At.col(i) = EpipolarRow(T1 * x1[i].homogeneous(), T2 * x2[i].homogeneous()).transpose();
  }
  const Eigen::ColPivHouseholderQR<Eigen::Matrix<double, 9, 7>> qr(At);
  const auto r = qr.matrixQR().diagonal().cwiseAbs();
  if (!(r(6) > 1e-10 * r(0))) return;  // the sample constrains F less than 7 times
  const Eigen::Matrix<double, 9, 9> Q = qr.householderQ();
  const Eigen::Matrix3d F1 = MatrixFromRowMajor(Q.col(7));
  const Eigen::Matrix3d F2 = MatrixFromRowMajor(Q.col(8));
  // det(F1 + x (F2 - F1)) = 0: a cubic in x, from its values at 0, 1, -1 and its leading term.
  const Eigen::Matrix3d D = F2 - F1;
  const double c0 = F1.determinant();
  const double c3 = D.determinant();
  const double p1 = F2.determinant();
  const double pm1 = (F1 - D).determinant();
  const double c2 = 0.5 * (p1 + pm1) - c0;
  const double c1 = 0.5 * (p1 - pm1) - c3;
  double roots[3];
  const int num_roots = internal::SolveCubicReal(c3, c2, c1, c0, roots);
  for (int k = 0; k < num_roots; ++k) {
    const Eigen::Matrix3d Fn = F1 + roots[k] * D;
    Eigen::Matrix3d F = T2.transpose() * Fn * T1;
    const double norm = F.norm();
    if (!F.allFinite() || !(norm > 0)) continue;
    models->push_back(F / norm);
  }
}

void FundamentalMatrixSevenPointEstimator::Residuals(const std::vector<X>& x1,
                                                     const std::vector<Y>& x2, const M& F,
                                                     std::vector<double>* r) {
  const size_t n = x1.size();
  r->resize(n);
  const double f00 = F(0, 0), f01 = F(0, 1), f02 = F(0, 2);
  const double f10 = F(1, 0), f11 = F(1, 1), f12 = F(1, 2);
  const double f20 = F(2, 0), f21 = F(2, 1), f22 = F(2, 2);
  for (size_t i = 0; i < n; ++i) {
    const double ax = x1[i].x(), ay = x1[i].y();
    const double bx = x2[i].x(), by = x2[i].y();
    const double fa0 = f00 * ax + f01 * ay + f02;
    const double fa1 = f10 * ax + f11 * ay + f12;
    const double fa2 = f20 * ax + f21 * ay + f22;
    const double fb0 = f00 * bx + f10 * by + f20;
    const double fb1 = f01 * bx + f11 * by + f21;
    const double num = bx * fa0 + by * fa1 + fa2;
    const double den = fa0 * fa0 + fa1 * fa1 + fb0 * fb0 + fb1 * fb1;
    (*r)[i] = den > 0 ? num * num / den : std::numeric_limits<double>::max();
  }
}

void FundamentalMatrixEightPointEstimator::Estimate(const std::vector<X>& x1,
                                                    const std::vector<Y>& x2,
                                                    std::vector<M>* models) {
  const size_t n = x1.size();
  if (n < 8) return;
  const Eigen::Matrix3d T1 = HartleyNormalization(x1);
  const Eigen::Matrix3d T2 = HartleyNormalization(x2);
  Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Matrix<double, 1, 9> row =
        EpipolarRow(T1 * x1[i].homogeneous(), T2 * x2[i].homogeneous());
    AtA.selfadjointView<Eigen::Upper>().rankUpdate(row.transpose());
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(
      AtA.selfadjointView<Eigen::Upper>());
  if (eig.info() != Eigen::Success) return;
  const Eigen::VectorXd ev = eig.eigenvalues();
  // A second (near-)null direction means the points do not determine F (e.g. all on a plane).
  if (!(ev(1) > 1e-12 * ev(8))) return;
  Eigen::Matrix3d Fn = MatrixFromRowMajor(eig.eigenvectors().col(0));
  const Eigen::JacobiSVD<Eigen::Matrix3d> s(Fn, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d = s.singularValues();
  d(2) = 0;
  Fn = s.matrixU() * d.asDiagonal() * s.matrixV().transpose();
  const Eigen::Matrix3d F = T2.transpose() * Fn * T1;
  const double norm = F.norm();
  if (!F.allFinite() || !(norm > 0)) return;
  models->push_back(F / norm);
}

bool RefineFundamentalMatrix(const std::vector<Eigen::Vector2d>& x1,
                             const std::vector<Eigen::Vector2d>& x2, Eigen::Matrix3d* F_inout,
                             int max_iterations, double cauchy_scale) {
  const size_t n = x1.size();
  if (n < 8 || !F_inout->allFinite()) return false;
  const Eigen::Matrix3d T1 = HartleyNormalization(x1);
  const Eigen::Matrix3d T2 = HartleyNormalization(x2);
  // F = T2^T Fn T1; Fn = U diag(1, s, 0) V^T with det(U) = det(V) = 1.
  const Eigen::Matrix3d Fn0 =
      InverseNormalization(T2).transpose() * (*F_inout) * InverseNormalization(T1);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(Fn0, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv(0) > 0) || !(sv(1) > 1e-12 * sv(0))) return false;
  Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  if (U.determinant() < 0) U.col(2) *= -1;  // the third singular value is dropped, so the sign of
  if (V.determinant() < 0) V.col(2) *= -1;  // the third columns does not matter
  internal::FundamentalSampsonCost cost{x1, x2, T1, T2, U, V, sv(1) / sv(0), {}};
  cost.weights.s2 = cauchy_scale > 0 ? cauchy_scale * cauchy_scale : 0.0;
  Eigen::Matrix<double, 7, 1> d = Eigen::Matrix<double, 7, 1>::Zero();
  Eigen::VectorXd residuals(cost.NumResiduals());
  cost(d.data(), residuals.data(), nullptr);
  ceres::TinySolver<internal::FundamentalSampsonCost> solver;
  internal::SetRefinementOptions(max_iterations, cost.weights.WeightedSquaredNorm(residuals, 1),
                                 &solver);
  solver.Solve(cost, &d);
  const Eigen::Matrix3d F = cost.Compose(d.data());
  const double norm = F.norm();
  if (!F.allFinite() || !(norm > 0)) return false;
  *F_inout = F / norm;
  return true;
}

bool FundamentalMatrixRefineEstimator::Refine(const std::vector<X>& x1, const std::vector<Y>& x2,
                                              const M& initial, double max_error, M* refined) {
  *refined = initial;
  return RefineFundamentalMatrix(x1, x2, refined, 10, 0.5 * max_error);
}

Eigen::Matrix3d FundamentalFromEssentialMatrix(const Eigen::Matrix3d& E, const Eigen::Matrix3d& K1,
                                               const Eigen::Matrix3d& K2) {
  const Eigen::Matrix3d F = K2.inverse().transpose() * E * K1.inverse();
  const double norm = F.norm();
  return norm > 0 ? Eigen::Matrix3d(F / norm) : F;
}

RansacReport<Eigen::Matrix3d> EstimateFundamentalMatrix(const std::vector<Eigen::Vector2d>& x1,
                                                        const std::vector<Eigen::Vector2d>& x2,
                                                        const RansacOptions& options) {
  return Ransac<FundamentalMatrixSevenPointEstimator, FundamentalMatrixRefineEstimator>(options)
      .Estimate(x1, x2);
}

}  // namespace mvr
