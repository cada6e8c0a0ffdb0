#include "mvr/estimators/triangulation.h"

#include <cmath>

#include <Eigen/Dense>

#include "mvr/core/error.h"

namespace mvr {

bool TriangulatePointDLT(const std::vector<Matrix3x4d>& cams_from_world,
                         const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* xyz) {
  MVR_CHECK(cams_from_world.size() == points.size());
  const size_t n = points.size();
  if (n < 2) return false;
  // Each view adds x * P.row(2) - P.row(0) and y * P.row(2) - P.row(1); solve by the smallest
  // eigenvector of A^T A (4x4: cheap for any number of views).
  Eigen::Matrix4d AtA = Eigen::Matrix4d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Matrix3x4d& P = cams_from_world[i];
    Eigen::Matrix<double, 2, 4> A;
    A.row(0) = points[i].x() * P.row(2) - P.row(0);
    A.row(1) = points[i].y() * P.row(2) - P.row(1);
    AtA += A.transpose() * A;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(AtA);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::Vector4d X = eig.eigenvectors().col(0);
  if (!(std::abs(X(3)) > 1e-12 * X.head<3>().norm()) || !X.allFinite()) return false;
  *xyz = X.head<3>() / X(3);
  return xyz->allFinite();
}

bool RefinePoint(const std::vector<Matrix3x4d>& cams_from_world,
                 const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* xyz,
                 int max_iterations, const std::vector<double>* weights) {
  MVR_CHECK(cams_from_world.size() == points.size());
  Eigen::Vector3d X = *xyz;
  auto cost = [&](const Eigen::Vector3d& p) {
    double c = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d q = cams_from_world[i] * p.homogeneous();
      if (q.z() <= 0) return std::numeric_limits<double>::infinity();
      const double w = weights ? (*weights)[i] : 1.0;
      c += w * w * (q.hnormalized() - points[i]).squaredNorm();
    }
    return c;
  };
  double current = cost(X);
  if (!std::isfinite(current)) return false;
  double lambda = 1e-6;
  for (int iter = 0; iter < max_iterations; ++iter) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < points.size(); ++i) {
      const Matrix3x4d& P = cams_from_world[i];
      const Eigen::Vector3d q = P * X.homogeneous();
      const double iz = 1.0 / q.z();
      const Eigen::Vector2d r = q.head<2>() * iz - points[i];
      Eigen::Matrix<double, 2, 3> J;
      J.row(0) = (P.block<1, 3>(0, 0) - q.x() * iz * P.block<1, 3>(2, 0)) * iz;
      J.row(1) = (P.block<1, 3>(1, 0) - q.y() * iz * P.block<1, 3>(2, 0)) * iz;
      const double w = weights ? (*weights)[i] : 1.0;
      JtJ += w * w * J.transpose() * J;
      Jtr += w * w * J.transpose() * r;
    }
    bool stepped = false;
    for (int attempt = 0; attempt < 10; ++attempt) {
      Eigen::Matrix3d A = JtJ;
      A.diagonal() *= 1.0 + lambda;
      const Eigen::Vector3d dx = -A.ldlt().solve(Jtr);
      if (!dx.allFinite()) return false;
      const Eigen::Vector3d Xn = X + dx;
      const double c = cost(Xn);
      if (c < current) {
        const double rel = (current - c) / std::max(current, 1e-300);
        X = Xn;
        current = c;
        lambda = std::max(1e-12, lambda * 0.1);
        stepped = true;
        if (rel < 1e-12 || dx.norm() < 1e-14 * (1 + X.norm())) {
          *xyz = X;
          return true;
        }
        break;
      }
      lambda *= 10;
    }
    if (!stepped) break;  // at a minimum (no step reduces the cost)
  }
  *xyz = X;
  return true;
}

double TriangulationAngle(const Eigen::Vector3d& center1, const Eigen::Vector3d& center2,
                          const Eigen::Vector3d& point) {
  const Eigen::Vector3d a = center1 - point;
  const Eigen::Vector3d b = center2 - point;
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace mvr
