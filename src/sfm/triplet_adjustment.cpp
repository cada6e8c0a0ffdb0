#include "mvr/sfm/triplet_adjustment.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include <fmt/format.h>
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/estimators/triangulation.h"

namespace mvr {

void TripletAdjustmentOptions::Check() const {
  MVR_CHECK_OPTION(min_unreliable_share >= 0 && min_unreliable_share <= 1,
                   "triplets.min_unreliable_share", "must be in [0, 1]");
  MVR_CHECK_OPTION(min_tracks >= 6, "triplets.min_tracks", "must be >= 6");
  MVR_CHECK_OPTION(max_tracks >= min_tracks, "triplets.max_tracks", "must be >= min_tracks");
  MVR_CHECK_OPTION(triangles_per_pair >= 1, "triplets.triangles_per_pair", "must be >= 1");
  MVR_CHECK_OPTION(loss_scale_px > 0, "triplets.loss_scale_px", "must be > 0");
  MVR_CHECK_OPTION(inlier_px > 0, "triplets.inlier_px", "must be > 0");
  MVR_CHECK_OPTION(max_sigma_ratio >= 1, "triplets.max_sigma_ratio", "must be >= 1");
  MVR_CHECK_OPTION(max_num_iterations >= 1, "triplets.max_num_iterations", "must be >= 1");
}

namespace {

// Pixel reprojection error of a point in a camera (cam_from_world as quaternion + translation);
// the point's coordinates are on the camera's plane z = 1.
struct TripletReprojectionCost {
  TripletReprojectionCost(const Eigen::Vector2d& x, double f) : x(x), f(f) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* point, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> R(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> X(point), tr(t);
    const Eigen::Matrix<T, 3, 1> p = R * X + tr;
    r[0] = T(f) * (p[0] / p[2] - T(x[0]));
    r[1] = T(f) * (p[1] / p[2] - T(x[1]));
    return true;
  }
  Eigen::Vector2d x;
  double f;
};

// Index into TripletProblem::pair_poses of the pair of views u, v, and whether it is stored
// the other way (v_from_u stored as u_from_v).
int PairOf(int u, int v) {
  const int lo = std::min(u, v), hi = std::max(u, v);
  return lo == 0 ? (hi == 1 ? 0 : 1) : 2;
}

Rigid3d Relative(const TripletProblem& p, int from, int to) {
  const Rigid3d& stored = p.pair_poses[PairOf(from, to)];
  return from < to ? stored : stored.Inverse();
}

double AngleDeg(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())) * 180.0 / M_PI;
}

struct Start {
  int base_i = 0, base_j = 1, third = 2;
  std::array<Rigid3d, 3> cam_from_world;
};

// One start: the base pair's pose, the third camera's rotation through view `via` of the base,
// the points triangulated from the base pair and the third camera's translation fitted to them.
Start MakeStart(const TripletProblem& p, int i, int j, int via, const std::vector<size_t>& selected,
                std::vector<Eigen::Vector3d>* points) {
  const int k = 3 - i - j;
  Start s{i, j, k, {}};
  s.cam_from_world[i] = Rigid3d();
  s.cam_from_world[j] = Relative(p, i, j);
  s.cam_from_world[k].rotation =
      (Relative(p, via, k).rotation * s.cam_from_world[via].rotation).normalized();
  const std::vector<Matrix3x4d> base = {s.cam_from_world[i].ToMatrix(),
                                        s.cam_from_world[j].ToMatrix()};
  points->assign(selected.size(), Eigen::Vector3d::Zero());
  // Translation of the third camera: [h]x (R X + t) = 0 for each point, in least squares.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t n = 0; n < selected.size(); ++n) {
    const auto& obs = p.points[selected[n]];
    Eigen::Vector3d X;
    if (!TriangulatePointDLT(base, {obs[i], obs[j]}, &X) || !X.allFinite() ||
        PointDepth(base[0], X) <= 0 || PointDepth(base[1], X) <= 0) {
      X = 10.0 * Eigen::Vector3d(
                     obs[i].homogeneous());  // far along its ray: a placeholder the fit can move
      (*points)[n] = X;
      continue;
    }
    (*points)[n] = X;
    const Eigen::Vector3d h = obs[k].homogeneous();
    Eigen::Matrix3d H;
    H << 0, -h.z(), h.y(), h.z(), 0, -h.x(), -h.y(), h.x(), 0;
    A += H.transpose() * H;
    b -= H.transpose() * (H * (s.cam_from_world[k].rotation * X));
  }
  const Eigen::Vector3d t = A.ldlt().solve(b);
  s.cam_from_world[k].translation = t.allFinite() ? t : Eigen::Vector3d::Zero();
  return s;
}

struct Fit {
  std::array<Rigid3d, 3> cam_from_world;
  double cost = 0;
  size_t inliers = 0;
};

Fit Adjust(const TripletProblem& p, const TripletAdjustmentOptions& options,
           const std::vector<size_t>& selected, const Start& s, std::vector<Eigen::Vector3d> X) {
  std::array<std::array<double, 4>, 3> q;
  std::array<std::array<double, 3>, 3> t;
  for (int v = 0; v < 3; ++v) {
    const Rigid3d& c = s.cam_from_world[v];
    q[v] = {c.rotation.x(), c.rotation.y(), c.rotation.z(), c.rotation.w()};
    t[v] = {c.translation.x(), c.translation.y(), c.translation.z()};
  }
  // Scale the base pair's baseline to 1 (it is a unit translation already).
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::CauchyLoss loss(options.loss_scale_px);
  for (size_t n = 0; n < selected.size(); ++n) {
    for (int v = 0; v < 3; ++v) {
      auto* cost = new ceres::AutoDiffCostFunction<TripletReprojectionCost, 2, 4, 3, 3>(
          new TripletReprojectionCost(p.points[selected[n]][v], p.focal[v]));
      problem.AddResidualBlock(cost, &loss, q[v].data(), t[v].data(), X[n].data());
    }
  }
  for (int v = 0; v < 3; ++v) problem.SetManifold(q[v].data(), new ceres::EigenQuaternionManifold);
  // Gauge: the base's first camera held, its second camera's translation on the unit sphere.
  problem.SetParameterBlockConstant(q[s.base_i].data());
  problem.SetParameterBlockConstant(t[s.base_i].data());
  problem.SetManifold(t[s.base_j].data(), new ceres::SphereManifold<3>);
  ceres::Solver::Options so;
  so.logging_type = ceres::SILENT;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_num_iterations;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  Fit fit;
  fit.cost = summary.IsSolutionUsable() ? summary.final_cost : HUGE_VAL;
  for (int v = 0; v < 3; ++v) {
    fit.cam_from_world[v] =
        Rigid3d(Eigen::Quaterniond(q[v][3], q[v][0], q[v][1], q[v][2]).normalized(),
                Eigen::Vector3d(t[v][0], t[v][1], t[v][2]));
  }
  for (size_t n = 0; n < selected.size(); ++n) {
    bool ok = true;
    for (int v = 0; v < 3 && ok; ++v) {
      const Eigen::Vector3d x = fit.cam_from_world[v] * X[n];
      ok = x.z() > 0 &&
           p.focal[v] * (x.hnormalized() - p.points[selected[n]][v]).norm() <= options.inlier_px;
    }
    fit.inliers += ok;
  }
  return fit;
}

}  // namespace

TripletSolution AdjustTriplet(const TripletProblem& p, const TripletAdjustmentOptions& options) {
  options.Check();
  TripletSolution solution;
  if (p.points.size() < options.min_tracks) return solution;
  // An even spread of the points when there are more than max_tracks.
  std::vector<size_t> selected;
  const size_t n = p.points.size(), m = std::min(n, options.max_tracks);
  for (size_t k = 0; k < m; ++k) selected.push_back(k * n / m);
  // Starts: each pair as the base, the third camera's rotation through either base view; starts
  // whose rotations repeat an earlier one's (a consistent triangle) are skipped.
  std::vector<std::array<Eigen::Quaterniond, 3>> tried;
  double best_cost = HUGE_VAL;
  int index = -1;
  for (const auto& [i, j] : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
    for (const int via : {i, j}) {
      ++index;
      if (!p.has_pair[PairOf(i, j)] || !p.has_pair[PairOf(via, 3 - i - j)]) continue;
      std::vector<Eigen::Vector3d> points;
      const Start s = MakeStart(p, i, j, via, selected, &points);
      // The start's relative rotations, in pair_poses' order, to compare starts.
      std::array<Eigen::Quaterniond, 3> rel;
      for (const auto& [u, v] : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
        rel[PairOf(u, v)] = s.cam_from_world[v].rotation * s.cam_from_world[u].rotation.conjugate();
      }
      const bool repeated = std::any_of(tried.begin(), tried.end(), [&](const auto& r) {
        for (int e = 0; e < 3; ++e) {
          if (AngleDeg(r[e].conjugate() * rel[e]) > 0.5) return false;
        }
        return true;
      });
      if (repeated) continue;
      tried.push_back(rel);
      const Fit fit = Adjust(p, options, selected, s, std::move(points));
      if (!(fit.cost < best_cost)) continue;
      best_cost = fit.cost;
      solution.success = fit.inliers >= options.min_tracks;
      solution.cost = fit.cost;
      solution.num_inliers = fit.inliers;
      // Residuals 6 per point; parameters 3 per point and 11 for the cameras (gauge taken out).
      const double dof = std::max(1.0, 3.0 * static_cast<double>(selected.size()) - 11.0);
      solution.sigma_px = std::sqrt(2.0 * fit.cost / dof);
      solution.start = index;
      for (const auto& [u, v] : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
        solution.rotations[PairOf(u, v)] =
            (fit.cam_from_world[v].rotation * fit.cam_from_world[u].rotation.conjugate())
                .normalized();
      }
    }
  }
  return solution;
}

}  // namespace mvr
