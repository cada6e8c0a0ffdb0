#include "mvr/eval/match_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "mvr/core/error.h"

namespace mvr {
namespace {

// Keypoints on a grid of cells max_dist wide, for nearest-neighbour queries within max_dist.
class KeypointGrid {
 public:
  KeypointGrid(const std::vector<Keypoint>& kps, double cell) : kps_(kps), cell_(cell) {
    for (size_t i = 0; i < kps.size(); ++i) cells_[Key(kps[i].x, kps[i].y)].push_back(i);
  }
  // Nearest keypoint within max_dist of p, or -1.
  int Nearest(const Eigen::Vector2d& p, double max_dist) const {
    const int64_t cx = static_cast<int64_t>(std::floor(p.x() / cell_));
    const int64_t cy = static_cast<int64_t>(std::floor(p.y() / cell_));
    int best = -1;
    double best_d2 = max_dist * max_dist;
    for (int64_t dy = -1; dy <= 1; ++dy) {
      for (int64_t dx = -1; dx <= 1; ++dx) {
        const auto it = cells_.find(Pack(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (size_t i : it->second) {
          const double ex = kps_[i].x - p.x(), ey = kps_[i].y - p.y();
          const double d2 = ex * ex + ey * ey;
          if (d2 <= best_d2) {
            if (d2 < best_d2 || best < 0 || static_cast<int>(i) < best) best = static_cast<int>(i);
            best_d2 = d2;
          }
        }
      }
    }
    return best;
  }

 private:
  static int64_t Pack(int64_t x, int64_t y) { return (x << 32) ^ (y & 0xffffffff); }
  int64_t Key(double x, double y) const {
    return Pack(static_cast<int64_t>(std::floor(x / cell_)),
                static_cast<int64_t>(std::floor(y / cell_)));
  }
  const std::vector<Keypoint>& kps_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

bool HasSurface(const FeatureEvalView& view, const Eigen::Vector2d& xy) {
  const int x = static_cast<int>(std::floor(xy.x())), y = static_cast<int>(std::floor(xy.y()));
  if (!view.depth || x < 0 || y < 0 || x >= view.depth->width || y >= view.depth->height) {
    return false;
  }
  const float z = (*view.depth)(x, y);
  return std::isfinite(z) && z > 0;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

void MatchMetricsOptions::Check() const {
  MVR_CHECK_OPTION(max_epipolar_px > 0, "metrics.max_epipolar_px", "must be > 0");
  MVR_CHECK_OPTION(max_transfer_px > 0, "metrics.max_transfer_px", "must be > 0");
  MVR_CHECK_OPTION(depth_tolerance > 0, "metrics.depth_tolerance", "must be > 0");
}

double SymmetricEpipolarDistance(const Eigen::Matrix3d& F, const Eigen::Vector2d& x1,
                                 const Eigen::Vector2d& x2) {
  const Eigen::Vector3d l2 = F * x1.homogeneous();              // line in image 2
  const Eigen::Vector3d l1 = F.transpose() * x2.homogeneous();  // line in image 1
  const double e = x2.homogeneous().dot(l2);
  const double n2 = l2.head<2>().squaredNorm(), n1 = l1.head<2>().squaredNorm();
  if (!(n1 > 0) || !(n2 > 0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(e * e / n2 + e * e / n1);
}

Eigen::Matrix3d FundamentalFromViews(const Camera& c1, const Rigid3d& cam1_from_world,
                                     const Camera& c2, const Rigid3d& cam2_from_world) {
  const Rigid3d rel = cam2_from_world * cam1_from_world.Inverse();
  const Eigen::Matrix3d E = Skew(rel.translation) * rel.rotation.toRotationMatrix();
  return c2.CalibrationMatrix().inverse().transpose() * E * c1.CalibrationMatrix().inverse();
}

void RelativePoseError(const Rigid3d& est, const Rigid3d& truth, double* rot, double* trans) {
  *rot = RotationDistanceDeg(est.rotation, truth.rotation);
  const double ne = est.translation.norm(), nt = truth.translation.norm();
  if (!(ne > 0) || !(nt > 0)) {
    *trans = -1.0;
    return;
  }
  const double c = std::clamp(est.translation.dot(truth.translation) / (ne * nt), -1.0, 1.0);
  *trans = std::acos(c) * 180.0 / M_PI;
}

MatchPairMetrics EvaluateMatchPair(const std::vector<Keypoint>& k1, const FeatureEvalView& view1,
                                   const std::vector<Keypoint>& k2, const FeatureEvalView& view2,
                                   const FeatureMatches& verified, const Rigid3d* estimated,
                                   const MatchMetricsOptions& o) {
  o.Check();
  MatchPairMetrics m;
  const Eigen::Matrix3d F =
      FundamentalFromViews(view1.camera, view1.cam_from_world, view2.camera, view2.cam_from_world);
  const bool with_depth = view1.depth != nullptr && view2.depth != nullptr;
  m.num_verified = static_cast<int>(verified.size());
  const Eigen::Matrix3d K1 = view1.camera.CalibrationMatrix(),
                        K2 = view2.camera.CalibrationMatrix();
  for (const FeatureMatch& x : verified) {
    MVR_CHECK(x.idx1 < k1.size() && x.idx2 < k2.size());
    const Eigen::Vector2d a(k1[x.idx1].x, k1[x.idx1].y), b(k2[x.idx2].x, k2[x.idx2].y);
    // The epipolar distance in undistorted pixels.
    const Eigen::Vector2d au = (K1 * view1.camera.CamFromImg(a).homogeneous()).hnormalized();
    const Eigen::Vector2d bu = (K2 * view2.camera.CamFromImg(b).homogeneous()).hnormalized();
    m.num_epipolar_correct += SymmetricEpipolarDistance(F, au, bu) < o.max_epipolar_px;
    if (with_depth && HasSurface(view1, a)) {
      ++m.num_depth_evaluable;
      Eigen::Vector2d t;
      if (TransferPixel(view1, view2, a, o.depth_tolerance, &t) &&
          (t - b).norm() < o.max_transfer_px) {
        ++m.num_depth_correct;
      }
    }
  }
  if (with_depth) {
    // True correspondences: mutual nearest neighbours under the true transfer.
    const KeypointGrid g1(k1, o.max_transfer_px), g2(k2, o.max_transfer_px);
    std::vector<int> verified_of(k1.size(), -1);
    for (const FeatureMatch& x : verified) verified_of[x.idx1] = static_cast<int>(x.idx2);
    for (size_t i = 0; i < k1.size(); ++i) {
      Eigen::Vector2d t;
      if (!TransferPixel(view1, view2, Eigen::Vector2d(k1[i].x, k1[i].y), o.depth_tolerance, &t)) {
        continue;
      }
      const int j = g2.Nearest(t, o.max_transfer_px);
      if (j < 0) continue;
      Eigen::Vector2d back;
      if (!TransferPixel(view2, view1, Eigen::Vector2d(k2[j].x, k2[j].y), o.depth_tolerance,
                         &back)) {
        continue;
      }
      if (g1.Nearest(back, o.max_transfer_px) != static_cast<int>(i)) continue;
      ++m.num_true_correspondences;
      m.num_true_recovered += verified_of[i] == j;
    }
  }
  if (m.num_verified > 0) {
    m.precision_epipolar = double(m.num_epipolar_correct) / m.num_verified;
  }
  if (m.num_depth_evaluable > 0) {
    m.precision_depth = double(m.num_depth_correct) / m.num_depth_evaluable;
  }
  if (m.num_true_correspondences > 0) {
    m.recall = double(m.num_true_recovered) / m.num_true_correspondences;
  }
  if (estimated != nullptr) {
    m.has_pose = true;
    const Rigid3d truth = view2.cam_from_world * view1.cam_from_world.Inverse();
    RelativePoseError(*estimated, truth, &m.rotation_error_deg, &m.translation_error_deg);
  }
  return m;
}

}  // namespace mvr
