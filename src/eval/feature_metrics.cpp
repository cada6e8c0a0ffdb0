#include "mvr/eval/feature_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "mvr/core/error.h"

namespace mvr {

void FeatureMetricsOptions::Check() const {
  MVR_CHECK_OPTION(max_error_px > 0, "max_error_px", "must be > 0");
  MVR_CHECK_OPTION(depth_tolerance > 0, "depth_tolerance", "must be > 0");
  MVR_CHECK_OPTION(ratio > 0 && ratio <= 1, "ratio", "must be in (0, 1]");
  MVR_CHECK_OPTION(max_scale_ratio <= 0 || max_scale_ratio >= 1, "max_scale_ratio",
                   "must be >= 1 (or <= 0 to disable)");
}

namespace {

bool DepthAt(const BitmapF& depth, const Eigen::Vector2d& xy, double* z) {
  const int x = static_cast<int>(std::floor(xy.x())), y = static_cast<int>(std::floor(xy.y()));
  if (x < 0 || y < 0 || x >= depth.width || y >= depth.height) return false;
  const float d = depth(x, y);
  if (!(d > 0.f) || !std::isfinite(d)) return false;
  *z = d;
  return true;
}

void CheckView(const FeatureEvalView& v) {
  MVR_CHECK(v.depth != nullptr);
  MVR_CHECK_MSG(v.depth->width == v.camera.width && v.depth->height == v.camera.height &&
                    v.depth->channels == 1,
                "depth map size must match the camera");
}

// Keypoints of one view bucketed by pixel cell (cell size = the search radius).
class KeypointGrid {
 public:
  KeypointGrid(const std::vector<Keypoint>& kps, double cell) : kps_(kps), cell_(cell) {
    for (size_t i = 0; i < kps.size(); ++i) cells_[Key(kps[i].x, kps[i].y)].push_back(i);
  }
  // Calls fn(index) for keypoints within radius of (x, y) until fn returns true.
  template <typename Fn>
  bool AnyWithin(double x, double y, double radius, Fn fn) const {
    const int cx = static_cast<int>(std::floor(x / cell_)),
              cy = static_cast<int>(std::floor(y / cell_));
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        auto it = cells_.find(Pack(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (size_t i : it->second) {
          const double ex = kps_[i].x - x, ey = kps_[i].y - y;
          if (ex * ex + ey * ey <= radius * radius && fn(i)) return true;
        }
      }
    }
    return false;
  }

 private:
  static int64_t Pack(int x, int y) {
    return static_cast<int64_t>((static_cast<uint64_t>(static_cast<uint32_t>(x)) << 32) |
                                static_cast<uint32_t>(y));
  }
  int64_t Key(double x, double y) const {
    return Pack(static_cast<int>(std::floor(x / cell_)), static_cast<int>(std::floor(y / cell_)));
  }
  const std::vector<Keypoint>& kps_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

// Counts covisible and repeated keypoints of `a` (in view va) against `b` (in view vb); fills
// transfers of a's keypoints (NaN when not covisible).
void CountRepeated(const std::vector<Keypoint>& a, const FeatureEvalView& va,
                   const std::vector<Keypoint>& b, const FeatureEvalView& vb,
                   const FeatureMetricsOptions& o, int* covisible, int* repeated,
                   std::vector<Eigen::Vector2d>* transfers) {
  const KeypointGrid grid(b, o.max_error_px);
  *covisible = 0;
  *repeated = 0;
  transfers->assign(a.size(), Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
  for (size_t i = 0; i < a.size(); ++i) {
    Eigen::Vector2d t;
    double scale_change = 1.0;
    if (!TransferPixel(va, vb, Eigen::Vector2d(a[i].x, a[i].y), o.depth_tolerance, &t,
                       &scale_change)) {
      continue;
    }
    (*transfers)[i] = t;
    ++*covisible;
    const double expected = a[i].scale * scale_change;
    const bool found = grid.AnyWithin(t.x(), t.y(), o.max_error_px, [&](size_t j) {
      if (o.max_scale_ratio <= 0) return true;
      const double r = b[j].scale / expected;
      return r <= o.max_scale_ratio && r >= 1.0 / o.max_scale_ratio;
    });
    if (found) ++*repeated;
  }
}

}  // namespace

bool TransferPixel(const FeatureEvalView& from, const FeatureEvalView& to,
                   const Eigen::Vector2d& xy, double depth_tolerance, Eigen::Vector2d* xy_to,
                   double* scale_change) {
  double z = 0;
  if (!DepthAt(*from.depth, xy, &z)) return false;
  const Eigen::Vector2d n = from.camera.CamFromImg(xy);
  const Eigen::Vector3d in_from(n.x() * z, n.y() * z, z);
  const Eigen::Vector3d in_world = from.cam_from_world.Inverse() * in_from;
  const Eigen::Vector3d in_to = to.cam_from_world * in_world;
  if (!(in_to.z() > 1e-9)) return false;
  const Eigen::Vector2d p = to.camera.ImgFromCam(in_to);
  if (!(p.x() >= 0 && p.y() >= 0 && p.x() < to.camera.width && p.y() < to.camera.height)) {
    return false;
  }
  double z_to = 0;
  if (!DepthAt(*to.depth, p, &z_to)) return false;
  if (std::abs(z_to - in_to.z()) > depth_tolerance * in_to.z()) return false;
  *xy_to = p;
  if (scale_change != nullptr) {
    *scale_change = to.camera.MeanFocalLength() * z / (from.camera.MeanFocalLength() * in_to.z());
  }
  return true;
}

FeatureMatches MatchDescriptorsRatioTest(const FeatureDescriptors& d1, const FeatureDescriptors& d2,
                                         double ratio, bool cross_check) {
  FeatureMatches matches;
  const Eigen::Index n1 = d1.rows(), n2 = d2.rows();
  if (n1 == 0 || n2 < 2 || d1.cols() != d2.cols()) return matches;
  const Eigen::MatrixXf a = d1.cast<float>(), b = d2.cast<float>();
  const Eigen::VectorXf na = a.rowwise().squaredNorm(), nb = b.rowwise().squaredNorm();
  // Squared distances, n1 x n2, in blocks of rows to bound memory.
  std::vector<int> best12(n1, -1), best21(n2, -1);
  std::vector<float> best21_dist(n2, std::numeric_limits<float>::max());
  const float r2 = static_cast<float>(ratio * ratio);
  constexpr Eigen::Index kBlock = 1024;
  for (Eigen::Index r0 = 0; r0 < n1; r0 += kBlock) {
    const Eigen::Index rn = std::min(kBlock, n1 - r0);
    Eigen::MatrixXf dist = (-2.f * a.middleRows(r0, rn)) * b.transpose();
    dist.colwise() += na.segment(r0, rn);
    dist.rowwise() += nb.transpose();
    for (Eigen::Index i = 0; i < rn; ++i) {
      float d_best = std::numeric_limits<float>::max(), d_second = d_best;
      int j_best = -1;
      for (Eigen::Index j = 0; j < n2; ++j) {
        const float d = std::max(0.f, dist(i, j));
        if (d < d_best) {
          d_second = d_best;
          d_best = d;
          j_best = static_cast<int>(j);
        } else if (d < d_second) {
          d_second = d;
        }
        if (d < best21_dist[j]) {
          best21_dist[j] = d;
          best21[j] = static_cast<int>(r0 + i);
        }
      }
      if (j_best >= 0 && d_best < r2 * d_second) best12[r0 + i] = j_best;
    }
  }
  for (Eigen::Index i = 0; i < n1; ++i) {
    const int j = best12[i];
    if (j < 0) continue;
    if (cross_check && best21[j] != static_cast<int>(i)) continue;
    matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(j)});
  }
  return matches;
}

FeaturePairMetrics EvaluateFeaturePair(const std::vector<Keypoint>& kp1,
                                       const FeatureDescriptors& d1, const FeatureEvalView& v1,
                                       const std::vector<Keypoint>& kp2,
                                       const FeatureDescriptors& d2, const FeatureEvalView& v2,
                                       const FeatureMetricsOptions& o) {
  o.Check();
  CheckView(v1);
  CheckView(v2);
  FeaturePairMetrics m;
  m.num_keypoints1 = static_cast<int>(kp1.size());
  m.num_keypoints2 = static_cast<int>(kp2.size());
  std::vector<Eigen::Vector2d> t12, t21;
  CountRepeated(kp1, v1, kp2, v2, o, &m.num_covisible1, &m.num_repeated1, &t12);
  CountRepeated(kp2, v2, kp1, v1, o, &m.num_covisible2, &m.num_repeated2, &t21);
  const int cov = m.num_covisible1 + m.num_covisible2;
  m.repeatability = cov > 0 ? static_cast<double>(m.num_repeated1 + m.num_repeated2) / cov : 0.0;
  if (static_cast<size_t>(d1.rows()) == kp1.size() &&
      static_cast<size_t>(d2.rows()) == kp2.size()) {
    const FeatureMatches matches = MatchDescriptorsRatioTest(d1, d2, o.ratio, o.cross_check);
    m.num_matches = static_cast<int>(matches.size());
    for (const FeatureMatch& match : matches) {
      const Eigen::Vector2d& t = t12[match.idx1];
      if (!std::isfinite(t.x())) continue;
      const double ex = t.x() - kp2[match.idx2].x, ey = t.y() - kp2[match.idx2].y;
      if (ex * ex + ey * ey <= o.max_error_px * o.max_error_px) ++m.num_correct_matches;
    }
    m.matching_score =
        m.num_matches > 0 ? static_cast<double>(m.num_correct_matches) / m.num_matches : 0.0;
  }
  return m;
}

}  // namespace mvr
