#include "mvr/estimators/triangulation.h"

#include <cmath>

#include <Eigen/Dense>

#include "estimators/geometry_util.h"
#include "estimators/triangulation_cost.h"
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
  const internal::PointReprojectionCost cost{cams_from_world, points, weights};
  Eigen::VectorXd residuals(cost.NumResiduals());
  cost(xyz->data(), residuals.data(), nullptr);
  const double squared_norm0 = residuals.squaredNorm();
  if (!std::isfinite(squared_norm0)) return false;
  ceres::TinySolver<internal::PointReprojectionCost> solver;
  internal::SetRefinementOptions(max_iterations, squared_norm0, &solver);
  Eigen::Vector3d X = *xyz;
  solver.Solve(cost, &X);
  if (!X.allFinite()) return false;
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
