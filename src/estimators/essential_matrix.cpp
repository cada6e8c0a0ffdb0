#include "mvr/estimators/essential_matrix.h"

#include <Eigen/Dense>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>

#include "mvr/estimators/triangulation.h"

namespace mvr {
namespace {

// Hartley normalisation: centroid to the origin, mean distance sqrt(2).
Eigen::Matrix3d NormalizingTransform(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  double dist = 0;
  for (const auto& p : pts) dist += (p - mean).norm();
  dist /= static_cast<double>(pts.size());
  const double s = dist > 0 ? std::sqrt(2.0) / dist : 1.0;
  Eigen::Matrix3d T;
  T << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
  return T;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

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
  // than OpenGV's Nister implementation, which fails on about 5% of noise-free random instances
  // (see essential_matrix_test.cpp); Stewenius' returns complex solutions, of which the real ones
  // are kept.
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
  const Eigen::Matrix3d T1 = NormalizingTransform(x1);
  const Eigen::Matrix3d T2 = NormalizingTransform(x2);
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
  return Skew(cam2_from_cam1.translation.normalized()) * cam2_from_cam1.rotation.toRotationMatrix();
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

namespace {

// Signed Sampson residuals of E = [t]x R for all correspondences.
void SampsonResiduals(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                      const std::vector<Eigen::Vector2d>& x1,
                      const std::vector<Eigen::Vector2d>& x2, Eigen::VectorXd* r) {
  const Eigen::Matrix3d E = Skew(t) * R;
  r->resize(x1.size());
  for (size_t i = 0; i < x1.size(); ++i) {
    const Eigen::Vector3d Ex1 = E * x1[i].homogeneous();
    const Eigen::Vector3d Etx2 = E.transpose() * x2[i].homogeneous();
    const double num = x2[i].homogeneous().dot(Ex1);
    const double den = Ex1.head<2>().squaredNorm() + Etx2.head<2>().squaredNorm();
    (*r)[i] = den > 0 ? num / std::sqrt(den) : 0.0;
  }
}

// Two unit vectors spanning the tangent plane of the unit sphere at t.
void TangentBasis(const Eigen::Vector3d& t, Eigen::Vector3d* b1, Eigen::Vector3d* b2) {
  const Eigen::Vector3d a =
      std::abs(t.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *b1 = t.cross(a).normalized();
  *b2 = t.cross(*b1).normalized();
}

void ApplyStep(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
               const Eigen::Matrix<double, 5, 1>& d, Eigen::Matrix3d* Rn, Eigen::Vector3d* tn) {
  Eigen::Vector3d b1, b2;
  TangentBasis(t, &b1, &b2);
  const Eigen::Vector3d w = d.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d dR = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                       : Eigen::Matrix3d::Identity();
  *Rn = dR * R;
  *tn = (t + d[3] * b1 + d[4] * b2).normalized();
}

}  // namespace

bool RefineRelativePose(const std::vector<Eigen::Vector2d>& x1,
                        const std::vector<Eigen::Vector2d>& x2, Rigid3d* cam2_from_cam1,
                        int max_iterations, double cauchy_scale) {
  if (x1.size() < 5) return false;
  Eigen::Matrix3d R = cam2_from_cam1->rotation.toRotationMatrix();
  Eigen::Vector3d t = cam2_from_cam1->translation;
  if (!(t.norm() > 0)) return false;
  t.normalize();
  Eigen::VectorXd r, rp, rm;
  // Robust cost: sum of rho(r_i) with the Cauchy loss rho(r) = s^2 log(1 + r^2 / s^2) when a scale
  // is given (iteratively reweighted Gauss-Newton), plain least squares otherwise.
  const double s2 = cauchy_scale > 0 ? cauchy_scale * cauchy_scale : 0.0;
  auto robust_cost = [&](const Eigen::VectorXd& res) {
    if (s2 == 0) return res.squaredNorm();
    double c = 0;
    for (int i = 0; i < res.size(); ++i) c += s2 * std::log1p(res[i] * res[i] / s2);
    return c;
  };
  SampsonResiduals(R, t, x1, x2, &r);
  double cost = robust_cost(r);
  Eigen::VectorXd w(x1.size());
  double lambda = 1e-4;
  Eigen::MatrixXd J(x1.size(), 5);
  for (int iter = 0; iter < max_iterations; ++iter) {
    // Central differences on the 5-dof manifold (cheap: the residual is a few flops).
    for (int k = 0; k < 5; ++k) {
      Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
      const double h = 1e-7;
      Eigen::Matrix3d Rs;
      Eigen::Vector3d ts;
      d[k] = h;
      ApplyStep(R, t, d, &Rs, &ts);
      SampsonResiduals(Rs, ts, x1, x2, &rp);
      d[k] = -h;
      ApplyStep(R, t, d, &Rs, &ts);
      SampsonResiduals(Rs, ts, x1, x2, &rm);
      J.col(k) = (rp - rm) / (2 * h);
    }
    for (int i = 0; i < r.size(); ++i) w[i] = s2 == 0 ? 1.0 : 1.0 / (1.0 + r[i] * r[i] / s2);
    const Eigen::Matrix<double, 5, 5> JtJ = J.transpose() * w.asDiagonal() * J;
    const Eigen::Matrix<double, 5, 1> Jtr = J.transpose() * w.cwiseProduct(r);
    bool improved = false;
    for (int attempt = 0; attempt < 8; ++attempt) {
      Eigen::Matrix<double, 5, 5> A = JtJ;
      A.diagonal() += lambda * JtJ.diagonal().cwiseMax(1e-12);
      const Eigen::Matrix<double, 5, 1> d = -A.ldlt().solve(Jtr);
      if (!d.allFinite()) return false;
      Eigen::Matrix3d Rn;
      Eigen::Vector3d tn;
      ApplyStep(R, t, d, &Rn, &tn);
      SampsonResiduals(Rn, tn, x1, x2, &rp);
      const double c = robust_cost(rp);
      if (c < cost) {
        const double gain = (cost - c) / std::max(cost, 1e-300);
        R = Rn;
        t = tn;
        r = rp;
        cost = c;
        lambda = std::max(1e-10, lambda * 0.3);
        improved = true;
        if (gain < 1e-10) iter = max_iterations;
        break;
      }
      lambda *= 10;
    }
    if (!improved) break;
  }
  // Re-orthonormalise against drift.
  Eigen::Quaterniond q(R);
  *cam2_from_cam1 = Rigid3d(q.normalized(), t);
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
