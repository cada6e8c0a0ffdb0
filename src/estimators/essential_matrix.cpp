#include "mvr/estimators/essential_matrix.h"

#include <ceres/tiny_solver.h>
#include <Eigen/Dense>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>

#include "estimators/essential_matrix_cost.h"
#include "estimators/geometry_util.h"
#include "mvr/estimators/triangulation.h"

namespace mvr {
namespace {

using internal::HartleyNormalization;
using internal::SkewMatrix;

}  // namespace

double SquaredSampsonError(const Eigen::Matrix3d& M, const Eigen::Vector2d& x1,
                           const Eigen::Vector2d& x2) {
  const Eigen::Vector3d Mx1 = M * x1.homogeneous();
  const Eigen::Vector3d Mtx2 = M.transpose() * x2.homogeneous();
  const double num = x2.homogeneous().dot(Mx1);
  const double den =
      Mx1.x() * Mx1.x() + Mx1.y() * Mx1.y() + Mtx2.x() * Mtx2.x() + Mtx2.y() * Mtx2.y();
  if (!(den > 0)) return std::numeric_limits<double>::max();
  return num * num / den;
}

void EssentialMatrixFivePointEstimator::Estimate(const std::vector<X>& x1, const std::vector<Y>& x2,
                                                 std::vector<M>* models) {
  opengv::bearingVectors_t b1, b2;
  b1.reserve(x1.size());
  b2.reserve(x2.size());
  for (size_t i = 0; i < x1.size(); ++i) {
    b1.push_back(x1[i].homogeneous().normalized());
    b2.push_back(x2[i].homogeneous().normalized());
  }
  opengv::relative_pose::CentralRelativeAdapter adapter(b1, b2);
  // OpenGV's E satisfies b1^T E b2 = 0 (E = [t]x R with R = R_1_from_2, t the centre of view 2 in
  // view 1); ours satisfies x2^T E x1 = 0, so it is the transpose. Stewenius' solver is used rather
  // than OpenGV's Nister implementation, which fails on a share of noise-free random instances
  // (the README's results give it; essential_matrix_test.cpp bounds ours); Stewenius' returns
  // complex solutions, of which the real ones are kept.
  const opengv::complexEssentials_t essentials = opengv::relative_pose::fivept_stewenius(adapter);
  for (const auto& Ec : essentials) {
    const Eigen::Matrix3d E = Ec.real();
    const double n = E.norm();
    if (!E.allFinite() || !(n > 0) || Ec.imag().norm() > 1e-8 * n) continue;
    models->push_back(E.transpose() / n);
  }
}

void EssentialMatrixFivePointEstimator::Residuals(const std::vector<X>& x1,
                                                  const std::vector<Y>& x2, const M& E,
                                                  std::vector<double>* r) {
  r->resize(x1.size());
  for (size_t i = 0; i < x1.size(); ++i) (*r)[i] = SquaredSampsonError(E, x1[i], x2[i]);
}

void EssentialMatrixEightPointEstimator::Estimate(const std::vector<X>& x1,
                                                  const std::vector<Y>& x2,
                                                  std::vector<M>* models) {
  const size_t n = x1.size();
  if (n < 8) return;
  const Eigen::Matrix3d T1 = HartleyNormalization(x1);
  const Eigen::Matrix3d T2 = HartleyNormalization(x2);
  Eigen::Matrix<double, Eigen::Dynamic, 9> A(n, 9);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = T1 * x1[i].homogeneous();
    const Eigen::Vector3d b = T2 * x2[i].homogeneous();
    A.row(i) << b.x() * a.x(), b.x() * a.y(), b.x() * a.z(), b.y() * a.x(), b.y() * a.y(),
        b.y() * a.z(), b.z() * a.x(), b.z() * a.y(), b.z() * a.z();
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 9>> svd(A, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> e = svd.matrixV().col(8);
  Eigen::Matrix3d En;
  En << e(0), e(1), e(2), e(3), e(4), e(5), e(6), e(7), e(8);
  Eigen::Matrix3d E = T2.transpose() * En * T1;
  // Project onto the essential manifold: singular values (1, 1, 0).
  const Eigen::JacobiSVD<Eigen::Matrix3d> s(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  E = s.matrixU() * Eigen::Vector3d(1, 1, 0).asDiagonal() * s.matrixV().transpose();
  if (!E.allFinite()) return;
  models->push_back(E / E.norm());
}

Eigen::Matrix3d EssentialMatrixFromPose(const Rigid3d& cam2_from_cam1) {
  return SkewMatrix(cam2_from_cam1.translation.normalized()) *
         cam2_from_cam1.rotation.toRotationMatrix();
}

int PoseFromEssentialMatrix(const Eigen::Matrix3d& E, const std::vector<Eigen::Vector2d>& x1,
                            const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                            std::vector<char>* in_front) {
  MVR_CHECK(x1.size() == x2.size());
  if (!E.allFinite() || !(E.norm() > 0)) return 0;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  Eigen::Matrix3d V = svd.matrixV();
  if (U.determinant() < 0) U *= -1;
  if (V.determinant() < 0) V *= -1;
  Eigen::Matrix3d W;
  W << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const Eigen::Matrix3d Ra = U * W * V.transpose();
  const Eigen::Matrix3d Rb = U * W.transpose() * V.transpose();
  const Eigen::Vector3d t = U.col(2).normalized();
  const std::pair<Eigen::Matrix3d, Eigen::Vector3d> candidates[4] = {
      {Ra, t}, {Ra, -t}, {Rb, t}, {Rb, -t}};
  Matrix3x4d P1 = Matrix3x4d::Zero();
  P1.leftCols<3>().setIdentity();
  int best = -1, best_count = 0;
  std::vector<char> best_mask, mask(x1.size());
  std::vector<Matrix3x4d> poses(2);
  std::vector<Eigen::Vector2d> obs(2);
  for (int c = 0; c < 4; ++c) {
    Matrix3x4d P2;
    P2.leftCols<3>() = candidates[c].first;
    P2.col(3) = candidates[c].second;
    poses[0] = P1;
    poses[1] = P2;
    int count = 0;
    for (size_t i = 0; i < x1.size(); ++i) {
      obs[0] = x1[i];
      obs[1] = x2[i];
      Eigen::Vector3d X;
      const bool ok = TriangulatePointDLT(poses, obs, &X) && X.z() > 0 && PointDepth(P2, X) > 0;
      mask[i] = ok;
      count += ok;
    }
    if (count > best_count) {
      best_count = count;
      best = c;
      best_mask = mask;
    }
  }
  if (best < 0) return 0;
  Eigen::Quaterniond q(candidates[best].first);
  *cam2_from_cam1 = Rigid3d(q.normalized(), candidates[best].second);
  if (in_front) *in_front = best_mask;
  return best_count;
}

bool RefineRelativePose(const std::vector<Eigen::Vector2d>& x1,
                        const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                        int max_iterations, double cauchy_scale) {
  if (x1.size() < 5) return false;
  const Eigen::Vector3d t = cam2_from_cam1->translation;
  if (!(t.norm() > 0)) return false;
  internal::RelativePoseSampsonCost cost{
      x1, x2, cam2_from_cam1->rotation.toRotationMatrix(), t.normalized(), {}, {}, {}};
  cost.weights.s2 = cauchy_scale > 0 ? cauchy_scale * cauchy_scale : 0.0;
  internal::TangentBasis(cost.t0, &cost.b1, &cost.b2);
  Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
  Eigen::VectorXd residuals(cost.NumResiduals());
  cost(d.data(), residuals.data(), nullptr);
  ceres::TinySolver<internal::RelativePoseSampsonCost> solver;
  internal::SetRefinementOptions(max_iterations, cost.weights.WeightedSquaredNorm(residuals, 1),
                                 &solver);
  solver.Solve(cost, &d);
  if (!d.allFinite()) return false;
  const Eigen::Matrix3d R = internal::RotationFromAxisAngle(d.head<3>()) * cost.R0;
  const Eigen::Vector3d tn = (cost.t0 + d[3] * cost.b1 + d[4] * cost.b2).normalized();
  // Re-orthonormalise against drift.
  *cam2_from_cam1 = Rigid3d(Eigen::Quaterniond(R).normalized(), tn);
  return true;
}

bool EssentialMatrixRefineEstimator::Refine(const std::vector<X>& x1, const std::vector<Y>& x2,
                                            const M& initial, double max_error, M* refined) {
  Rigid3d pose;
  if (PoseFromEssentialMatrix(initial, x1, x2, &pose) < 5) return false;
  if (!RefineRelativePose(x1, x2, &pose, 20, 0.5 * max_error)) return false;
  *refined = EssentialMatrixFromPose(pose);
  return refined->allFinite();
}

RansacReport<Eigen::Matrix3d> EstimateEssentialMatrix(const std::vector<Eigen::Vector2d>& x1,
                                                      const std::vector<Eigen::Vector2d>& x2,
                                                      const RansacOptions& options) {
  return Ransac<EssentialMatrixFivePointEstimator, EssentialMatrixRefineEstimator>(options)
      .Estimate(x1, x2);
}

}  // namespace mvr
