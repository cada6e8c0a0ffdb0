#include "mvr/estimators/absolute_pose.h"

#include <cmath>
#include <limits>

#include <Eigen/Dense>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>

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

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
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
  Eigen::Matrix3d R = cam_from_world->rotation.toRotationMatrix();
  Eigen::Vector3d t = cam_from_world->translation;
  const double s2 = cauchy_scale > 0 ? cauchy_scale * cauchy_scale : 0.0;
  // Robust cost sum rho(|r_i|^2), rho(x) = s^2 log(1 + x / s^2) (Cauchy) or x.
  auto cost_of = [&](const Eigen::Matrix3d& Rc, const Eigen::Vector3d& tc) {
    double c = 0;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p = Rc * points3D[i] + tc;
      if (!(p.z() > 0)) return std::numeric_limits<double>::infinity();
      const double r2 = (p.head<2>() / p.z() - points2D[i]).squaredNorm();
      c += s2 > 0 ? s2 * std::log1p(r2 / s2) : r2;
    }
    return c;
  };
  double cost = cost_of(R, t);
  if (!std::isfinite(cost)) return false;
  double lambda = 1e-4;
  for (int iter = 0; iter < max_iterations; ++iter) {
    // Gauss-Newton normal equations with IRLS weights; left perturbation of the pose:
    // (R, t) <- (exp(w) R, exp(w) t + dt), so that p = R X + t moves by -[p]x w + dt.
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p = R * points3D[i] + t;
      const double iz = 1.0 / p.z();
      const Eigen::Vector2d r = p.head<2>() * iz - points2D[i];
      Eigen::Matrix<double, 2, 3> Jp;
      Jp << iz, 0, -p.x() * iz * iz, 0, iz, -p.y() * iz * iz;
      Eigen::Matrix<double, 2, 6> J;
      J.leftCols<3>() = -Jp * Skew(p);
      J.rightCols<3>() = Jp;
      const double w = s2 > 0 ? 1.0 / (1.0 + r.squaredNorm() / s2) : 1.0;
      H.noalias() += w * J.transpose() * J;
      g.noalias() += w * J.transpose() * r;
    }
    bool stepped = false;
    for (int attempt = 0; attempt < 10; ++attempt) {
      Eigen::Matrix<double, 6, 6> A = H;
      A.diagonal() += lambda * H.diagonal().cwiseMax(1e-12);
      const Eigen::Matrix<double, 6, 1> d = -A.ldlt().solve(g);
      if (!d.allFinite()) return false;
      const Eigen::Vector3d w = d.head<3>();
      const double angle = w.norm();
      const Eigen::Matrix3d dR = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                           : Eigen::Matrix3d::Identity();
      const Eigen::Matrix3d Rn = dR * R;
      const Eigen::Vector3d tn = dR * t + d.tail<3>();
      const double c = cost_of(Rn, tn);
      if (c < cost) {
        const double rel = (cost - c) / std::max(cost, 1e-300);
        R = Rn;
        t = tn;
        cost = c;
        lambda = std::max(1e-10, lambda * 0.3);
        stepped = true;
        if (rel < 1e-9) iter = max_iterations;  // converged
        break;
      }
      lambda *= 10;
    }
    if (!stepped) break;
  }
  Eigen::Quaterniond q(R);
  *cam_from_world = Rigid3d(q.normalized(), t);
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
