#include "mvr/estimators/absolute_pose.h"

#include <cmath>
#include <limits>

#include <ceres/tiny_solver.h>
#include <Eigen/Dense>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>

#include "estimators/absolute_pose_cost.h"
#include "estimators/geometry_util.h"

namespace mvr {
namespace {

void ToOpenGV(const std::vector<Eigen::Vector2d>& points2D,
              const std::vector<Eigen::Vector3d>& points3D, opengv::bearingVectors_t* bearings,
              opengv::points_t* points) {
  bearings->reserve(points2D.size());
  points->reserve(points3D.size());
  for (size_t i = 0; i < points2D.size(); ++i) {
    bearings->push_back(points2D[i].homogeneous().normalized());
    points->push_back(points3D[i]);
  }
}

// OpenGV returns [R | t] with R the orientation of the camera in the world (world_from_cam) and t
// its position.
bool FromOpenGV(const opengv::transformation_t& T, Rigid3d* cam_from_world) {
  if (!T.allFinite()) return false;
  const Eigen::Matrix3d R = T.leftCols<3>();
  // Reject non-rotations (degenerate samples can return garbage).
  if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6)) return false;
  const Eigen::Quaterniond q_world_from_cam(R);
  const Eigen::Quaterniond q = q_world_from_cam.conjugate().normalized();
  *cam_from_world = Rigid3d(q, -(q * T.col(3)));
  return true;
}

template <typename Solve>
void EstimateP3P(const std::vector<Eigen::Vector2d>& points2D,
                 const std::vector<Eigen::Vector3d>& points3D, std::vector<Rigid3d>* models,
                 Solve solve) {
  opengv::bearingVectors_t bearings;
  opengv::points_t points;
  ToOpenGV(points2D, points3D, &bearings, &points);
  opengv::absolute_pose::CentralAbsoluteAdapter adapter(bearings, points);
  const opengv::transformations_t solutions = solve(adapter);
  for (const auto& T : solutions) {
    Rigid3d pose;
    if (FromOpenGV(T, &pose)) models->push_back(pose);
  }
}

}  // namespace

void AbsolutePoseResiduals(const std::vector<Eigen::Vector2d>& points2D,
                           const std::vector<Eigen::Vector3d>& points3D,
                           const Rigid3d& cam_from_world, std::vector<double>* squared_residuals) {
  squared_residuals->resize(points2D.size());
  const Eigen::Matrix3d R = cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d& t = cam_from_world.translation;
  for (size_t i = 0; i < points2D.size(); ++i) {
    const Eigen::Vector3d p = R * points3D[i] + t;
    if (!(p.z() > std::numeric_limits<double>::epsilon())) {
      (*squared_residuals)[i] = std::numeric_limits<double>::max();
      continue;
    }
    (*squared_residuals)[i] = (p.head<2>() / p.z() - points2D[i]).squaredNorm();
  }
}

void P3PKneipEstimator::Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                                 std::vector<M>* models) {
  EstimateP3P(points2D, points3D, models, [](const auto& adapter) {
    return opengv::absolute_pose::p3p_kneip(adapter, 0, 1, 2);
  });
}

void P3PGaoEstimator::Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                               std::vector<M>* models) {
  EstimateP3P(points2D, points3D, models,
              [](const auto& adapter) { return opengv::absolute_pose::p3p_gao(adapter, 0, 1, 2); });
}

void EPnPEstimator::Estimate(const std::vector<X>& points2D, const std::vector<Y>& points3D,
                             std::vector<M>* models) {
  if (points2D.size() < static_cast<size_t>(kMinNumSamples)) return;
  opengv::bearingVectors_t bearings;
  opengv::points_t points;
  ToOpenGV(points2D, points3D, &bearings, &points);
  opengv::absolute_pose::CentralAbsoluteAdapter adapter(bearings, points);
  Rigid3d pose;
  if (FromOpenGV(opengv::absolute_pose::epnp(adapter), &pose)) models->push_back(pose);
}

bool RefineAbsolutePose(const std::vector<Eigen::Vector2d>& points2D,
                        const std::vector<Eigen::Vector3d>& points3D, Rigid3d* cam_from_world,
                        int max_iterations, double cauchy_scale) {
  MVR_CHECK(points2D.size() == points3D.size());
  const size_t n = points2D.size();
  if (n < 3) return false;
  internal::ReprojectionCost cost{points2D,
                                  points3D,
                                  cam_from_world->rotation.toRotationMatrix(),
                                  cam_from_world->translation,
                                  {}};
  cost.weights.s2 = cauchy_scale > 0 ? cauchy_scale * cauchy_scale : 0.0;
  Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::VectorXd residuals(cost.NumResiduals());
  cost(d.data(), residuals.data(), nullptr);
  const double squared_norm0 = cost.weights.WeightedSquaredNorm(residuals, 2);
  if (!std::isfinite(squared_norm0)) return false;
  ceres::TinySolver<internal::ReprojectionCost> solver;
  internal::SetRefinementOptions(max_iterations, squared_norm0, &solver);
  solver.Solve(cost, &d);
  if (!d.allFinite()) return false;
  const Eigen::Matrix3d dR = internal::RotationFromAxisAngle(d.head<3>());
  const Eigen::Quaterniond q(dR * cost.R0);
  *cam_from_world = Rigid3d(q.normalized(), dR * cost.t0 + d.tail<3>());
  return cam_from_world->translation.allFinite();
}

bool AbsolutePoseRefineEstimator::Refine(const std::vector<X>& points2D,
                                         const std::vector<Y>& points3D, const M& initial,
                                         double max_error, M* refined) {
  *refined = initial;
  // A few iterations suffice inside RANSAC: the final polish runs to convergence.
  return RefineAbsolutePose(points2D, points3D, refined, 5, 0.5 * max_error);
}

RansacReport<Rigid3d> EstimateAbsolutePose(const std::vector<Eigen::Vector2d>& points2D,
                                           const std::vector<Eigen::Vector3d>& points3D,
                                           const RansacOptions& options, P3PSolver solver) {
  if (solver == P3PSolver::kGao) {
    return Ransac<P3PGaoEstimator, AbsolutePoseRefineEstimator>(options).Estimate(points2D,
                                                                                  points3D);
  }
  return Ransac<P3PKneipEstimator, AbsolutePoseRefineEstimator>(options).Estimate(points2D,
                                                                                  points3D);
}

}  // namespace mvr
