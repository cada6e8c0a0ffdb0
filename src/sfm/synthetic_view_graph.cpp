#include "mvr/sfm/synthetic_view_graph.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/SVD>

namespace mvr {
namespace {

Eigen::Quaterniond RandomRotation(std::mt19937_64* rng, double max_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_deg * M_PI / 180.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(*rng), n(*rng), n(*rng)).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(u(*rng), axis));
}

Eigen::Vector3d RandomUnit(std::mt19937_64* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(*rng), n(*rng), n(*rng)).normalized();
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

}  // namespace

SyntheticViewGraph MakeSyntheticViewGraph(const SyntheticViewGraphOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0), u(-1.0, 1.0);
  SyntheticViewGraph g;
  const int n = std::max(2, o.num_images);
  // Cameras on a ring of radius 5 around the origin, looking at it, with some jitter.
  for (int i = 1; i <= n; ++i) {
    const double a = 2 * M_PI * (i - 1) / n;
    const Eigen::Vector3d c(5 * std::cos(a), 5 * std::sin(a), 0.5 * u(rng));
    const Eigen::Vector3d z = (-c).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d R;  // rows: camera axes in world coordinates
    R.row(0) = x.transpose();
    R.row(1) = z.cross(x).transpose();
    R.row(2) = z.transpose();
    g.cam_from_world[i] = (RandomRotation(&rng, 5.0) * Eigen::Quaterniond(R)).normalized();
    g.centers[i] = c;
  }
  auto add_pair = [&](image_t a, image_t b) {
    if (a == b) return;
    RotationAveragingPair p;
    p.image_id1 = std::min(a, b);
    p.image_id2 = std::max(a, b);
    for (const RotationAveragingPair& q : g.pairs) {
      if (q.image_id1 == p.image_id1 && q.image_id2 == p.image_id2) return;
    }
    p.cam2_from_cam1 = RandomRotation(&rng, o.rotation_noise_deg) *
                       (g.cam_from_world[p.image_id2] * g.cam_from_world[p.image_id1].conjugate());
    if (u01(rng) < o.outlier_ratio) {
      p.cam2_from_cam1 = RandomRotation(&rng, 180.0);
      g.outlier_pairs.insert(g.pairs.size());
    }
    p.weight = 100;
    g.pairs.push_back(p);
  };
  for (int i = 1; i <= n; ++i) {
    for (int d = 1; d <= o.ring_degree; ++d) add_pair(i, (i - 1 + d) % n + 1);
  }
  std::uniform_int_distribution<int> pick(1, n);
  for (int k = 0; k < o.num_random_pairs; ++k) add_pair(pick(rng), pick(rng));
  // Points in the unit ball around the origin; rays from the cameras that face them.
  for (int k = 0; k < o.num_points; ++k) {
    g.points.push_back(1.5 * std::cbrt(u01(rng)) * RandomUnit(&rng));
    for (const auto& [id, c] : g.centers) {
      const Eigen::Vector3d d = (g.points.back() - c).normalized();
      const Eigen::Vector3d axis = g.cam_from_world[id].conjugate() * Eigen::Vector3d::UnitZ();
      if (AngleDeg(d, axis) > 60) continue;
      const Eigen::Vector3d ray = u01(rng) < o.ray_outlier_ratio ? RandomUnit(&rng) : d;
      g.rays.push_back({id, static_cast<uint32_t>(k), ray});
    }
  }
  return g;
}

std::vector<double> RotationErrorsDeg(const std::map<image_t, Eigen::Quaterniond>& truth,
                                      const std::map<image_t, Eigen::Quaterniond>& estimated) {
  // Gauge: the rotation G (truth world from estimated world) closest to every R_est^T R_true.
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& [id, q] : estimated) {
    auto it = truth.find(id);
    if (it != truth.end()) sum += (q.conjugate() * it->second).toRotationMatrix();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Quaterniond gauge(Eigen::Matrix3d(svd.matrixU() * D * svd.matrixV().transpose()));
  std::vector<double> errors;
  for (const auto& [id, q] : estimated) {
    auto it = truth.find(id);
    if (it != truth.end()) errors.push_back((q * gauge).angularDistance(it->second) * 180 / M_PI);
  }
  return errors;
}

std::vector<double> CenterDirectionErrorsDeg(const std::map<image_t, Eigen::Vector3d>& truth,
                                             const std::map<image_t, Eigen::Vector3d>& estimated) {
  std::vector<double> errors;
  for (auto a = estimated.begin(); a != estimated.end(); ++a) {
    for (auto b = std::next(a); b != estimated.end(); ++b) {
      auto ta = truth.find(a->first), tb = truth.find(b->first);
      if (ta == truth.end() || tb == truth.end()) continue;
      errors.push_back(AngleDeg(tb->second - ta->second, b->second - a->second));
    }
  }
  return errors;
}

}  // namespace mvr
