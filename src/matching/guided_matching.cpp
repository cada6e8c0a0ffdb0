#include "matching/guided_matching.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "matching/bruteforce_kernels.h"
#include "mvr/core/error.h"

namespace mvr::internal {

GuidedDescriptors::GuidedDescriptors(const FeatureDescriptors& d) {
  const int n = static_cast<int>(d.rows());
  dim = static_cast<int>(d.cols());
  s8.resize(static_cast<size_t>(n) * dim);
  norm2.resize(n);
  sum.resize(n);
  for (int i = 0; i < n; ++i) {
    const uint8_t* row = d.data() + static_cast<size_t>(i) * dim;
    int32_t n2 = 0, s = 0;
    for (int k = 0; k < dim; ++k) {
      n2 += static_cast<int32_t>(row[k]) * row[k];
      s += row[k];
      s8[static_cast<size_t>(i) * dim + k] = static_cast<int8_t>(static_cast<int>(row[k]) - 128);
    }
    norm2[i] = n2;
    sum[i] = s;
  }
}

namespace {

// q . b for the candidates, from q . (b - 128) + 128 sum(q).
void Dots(const uint8_t* q, int32_t q_sum, const GuidedDescriptors& db, const int32_t* cand, int n,
          int32_t* out) {
  const int dim = db.dim;
  if (dim % 64 == 0 && BestKernelIsa() == KernelIsa::kAvx512Vnni) {
    DotsU8S8Avx512Vnni(q, db.s8.data(), dim, cand, n, out);
  } else {
    for (int c = 0; c < n; ++c) {
      const int8_t* b = db.s8.data() + static_cast<size_t>(cand[c]) * dim;
      int32_t s = 0;
      for (int k = 0; k < dim; ++k) s += static_cast<int32_t>(q[k]) * b[k];
      out[c] = s;
    }
  }
  for (int c = 0; c < n; ++c) out[c] += 128 * q_sum;
}

struct Best2 {
  int32_t d1 = INT32_MAX, d2 = INT32_MAX;
  int idx = -1;
  void Add(int32_t d, int i) {
    if (d < d1 || (d == d1 && i < idx)) {
      d2 = d1;
      d1 = d;
      idx = i;
    } else if (d < d2) {
      d2 = d;
    }
  }
};

}  // namespace

FeatureMatches GuidedMatch(const FeatureSet& a, const GuidedDescriptors& da, const Camera& ca,
                           const FeatureSet& b, const GuidedDescriptors& db, const Camera& cb,
                           bool calibrated, const TwoViewGeometry& geometry,
                           const MatcherOptions& options, double band_px, GuidedMatchStats* stats) {
  const int na = static_cast<int>(a.keypoints.size()), nb = static_cast<int>(b.keypoints.size());
  FeatureMatches matches;
  if (na == 0 || nb == 0) return matches;
  MVR_CHECK(da.dim == db.dim);
  // Points in the coordinates of the epipolar geometry; the band in those units.
  std::vector<Eigen::Vector2d> pa(na), pb(nb);
  for (int i = 0; i < na; ++i) {
    const Eigen::Vector2d x(a.keypoints[i].x, a.keypoints[i].y);
    pa[i] = calibrated ? ca.CamFromImg(x) : x;
  }
  for (int j = 0; j < nb; ++j) {
    const Eigen::Vector2d x(b.keypoints[j].x, b.keypoints[j].y);
    pb[j] = calibrated ? cb.CamFromImg(x) : x;
  }
  const Eigen::Matrix3d G = calibrated ? geometry.E : geometry.F;
  const double band = calibrated ? cb.CamFromImgThreshold(band_px) : band_px;

  // Every epipolar line of b passes through b's epipole e (e^T G = 0). b's points are indexed by
  // their direction from e, in rings of doubling radius: a point at distance r from e within
  // `band` of a line through e lies within asin(band / r) of the line's direction, so ring k
  // (r >= r0 2^k) is searched in a window of asin(band / (r0 2^k)) around both directions of the
  // line, through a table of angle bins. Points closer than r0 are checked for every line. An
  // epipole at infinity (or nearly: parallel lines) indexes the points by their offset along the
  // common normal instead.
  Eigen::Vector2d lo = pb[0], hi = pb[0];
  for (const auto& p : pb) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), band});
  Eigen::Vector3d e = G.col(0).cross(G.col(1));
  for (const Eigen::Vector3d& c :
       {Eigen::Vector3d(G.col(0).cross(G.col(2))), Eigen::Vector3d(G.col(1).cross(G.col(2)))}) {
    if (c.norm() > e.norm()) e = c;
  }
  const bool parallel = !(std::abs(e.z()) * 1e6 * extent > (e.head<2>() - e.z() * centre).norm());
  constexpr int kBins = 4096;
  struct Ring {
    double window = 0;           // angle (or offset) half-width
    std::vector<double> key;     // angle in [-pi, pi) (or offset), sorted
    std::vector<int32_t> point;  // b's index, in key order
    std::vector<int32_t> bin;    // first entry of each key bin, kBins + 1
    double key_lo = 0, key_scale = 1;
  };
  std::vector<Ring> rings;
  std::vector<int32_t> near;
  Eigen::Vector2d ep = Eigen::Vector2d::Zero(), normal = Eigen::Vector2d::Zero();
  const double r0 = 8.0 * band;
  {
    std::vector<std::vector<std::pair<double, int32_t>>> members;
    if (parallel) {
      normal = Eigen::Vector2d(e.y(), -e.x()).normalized();  // normal of lines along (e.x, e.y)
      members.resize(1);
      for (int j = 0; j < nb; ++j) members[0].push_back({normal.dot(pb[j]), j});
    } else {
      ep = e.head<2>() / e.z();
      for (int j = 0; j < nb; ++j) {
        const Eigen::Vector2d d = pb[j] - ep;
        const double r = d.norm();
        if (r < r0) {
          near.push_back(j);
          continue;
        }
        const int k = std::min(40, static_cast<int>(std::log2(r / r0)));
        if (static_cast<int>(members.size()) <= k) members.resize(k + 1);
        members[k].push_back({std::atan2(d.y(), d.x()), j});
      }
    }
    for (size_t k = 0; k < members.size(); ++k) {
      auto& m = members[k];
      if (m.empty()) continue;
      std::sort(m.begin(), m.end());
      Ring ring;
      if (parallel) {
        ring.window = band;
        ring.key_lo = m.front().first;
        ring.key_scale = kBins / std::max(m.back().first - m.front().first, 1e-12);
      } else {
        ring.window = std::asin(std::min(1.0, band / (r0 * std::ldexp(1.0, static_cast<int>(k)))));
        ring.key_lo = -M_PI;
        ring.key_scale = kBins / (2 * M_PI);
      }
      ring.key.reserve(m.size());
      ring.point.reserve(m.size());
      ring.bin.assign(kBins + 1, 0);
      for (const auto& [key, j] : m) {
        ring.key.push_back(key);
        ring.point.push_back(j);
        const int bi =
            std::clamp(static_cast<int>((key - ring.key_lo) * ring.key_scale), 0, kBins - 1);
        ++ring.bin[bi + 1];
      }
      for (int bi = 0; bi < kBins; ++bi) ring.bin[bi + 1] += ring.bin[bi];
      rings.push_back(std::move(ring));
    }
  }

  const double ratio2 = options.max_ratio * options.max_ratio;
  const double maxd2 = options.max_distance * options.max_distance;
  std::vector<Best2> row_best(na), col_best(nb);
  std::vector<int32_t> cand, dots;
  cand.reserve(1024);
  dots.reserve(1024);
  int64_t num_candidates = 0;
  for (int i = 0; i < na; ++i) {
    Eigen::Vector3d l = G * pa[i].homogeneous();
    const double ln = std::hypot(l.x(), l.y());
    if (!(ln > 0)) continue;
    l /= ln;  // distance of (x, y) to the line: |l0 x + l1 y + l2|
    cand.clear();
    auto check = [&](int32_t j) {
      if (std::abs(l.x() * pb[j].x() + l.y() * pb[j].y() + l.z()) < band) cand.push_back(j);
    };
    for (int32_t j : near) check(j);
    // Entries of a ring with keys in [k0, k1] (k0 <= k1, within the key range).
    auto scan = [&](const Ring& ring, double k0, double k1) {
      const int b0 =
          std::clamp(static_cast<int>((k0 - ring.key_lo) * ring.key_scale), 0, kBins - 1);
      const int b1 =
          std::clamp(static_cast<int>((k1 - ring.key_lo) * ring.key_scale), 0, kBins - 1);
      for (int32_t t = ring.bin[b0]; t < ring.bin[b1 + 1]; ++t) {
        if (ring.key[t] >= k0 && ring.key[t] <= k1) check(ring.point[t]);
      }
    };
    if (parallel) {
      // The line's offset along the common normal (its normal is +-normal).
      const double s = l.head<2>().dot(normal) >= 0 ? 1.0 : -1.0;
      const double offset = -s * l.z();
      for (const Ring& ring : rings) scan(ring, offset - ring.window, offset + ring.window);
    } else {
      const double phi = std::atan2(-l.x(), l.y());  // direction (l1, -l0) of the line
      for (const Ring& ring : rings) {
        for (double dir : {phi, phi >= 0 ? phi - M_PI : phi + M_PI}) {
          double k0 = dir - ring.window, k1 = dir + ring.window;
          if (k0 < -M_PI) {
            scan(ring, k0 + 2 * M_PI, M_PI);
            k0 = -M_PI;
          }
          if (k1 >= M_PI) {
            scan(ring, -M_PI, k1 - 2 * M_PI);
            k1 = M_PI;
          }
          scan(ring, k0, k1);
        }
      }
    }
    if (cand.empty()) continue;
    num_candidates += static_cast<int64_t>(cand.size());
    dots.resize(cand.size());
    const uint8_t* q = a.descriptors.data() + static_cast<size_t>(i) * da.dim;
    Dots(q, da.sum[i], db, cand.data(), static_cast<int>(cand.size()), dots.data());
    for (size_t c = 0; c < cand.size(); ++c) {
      const int j = cand[c];
      const int32_t d2 = da.norm2[i] + db.norm2[j] - 2 * dots[c];
      row_best[i].Add(d2, j);
      col_best[j].Add(d2, i);
    }
  }
  auto passes = [&](const Best2& r, int32_t norm_a, int32_t norm_b) {
    if (r.idx < 0 || norm_a <= 0 || norm_b <= 0) return false;
    if (options.max_ratio < 1.0 && r.d2 != INT32_MAX &&
        !(static_cast<double>(r.d1) < ratio2 * static_cast<double>(r.d2))) {
      return false;
    }
    if (options.max_distance < 2.0 &&
        !(static_cast<double>(r.d1) <=
          maxd2 * std::sqrt(static_cast<double>(norm_a) * static_cast<double>(norm_b)))) {
      return false;
    }
    return true;
  };
  for (int i = 0; i < na; ++i) {
    const Best2& r = row_best[i];
    if (!passes(r, da.norm2[i], r.idx >= 0 ? db.norm2[r.idx] : 0)) continue;
    if (options.cross_check) {
      const Best2& c = col_best[r.idx];
      if (c.idx != i || !passes(c, da.norm2[i], db.norm2[r.idx])) continue;
    }
    matches.push_back(FeatureMatch{static_cast<point2D_t>(i), static_cast<point2D_t>(r.idx)});
  }
  if (stats) stats->num_candidates = num_candidates;
  return matches;
}

}  // namespace mvr::internal

namespace mvr::internal {
namespace {

// Nearest two of the listed rows of `from` among all rows of `to`.
NearestTwo<int32_t> NearestOfRows(const FeatureDescriptors& from, const std::vector<int>& rows,
                                  const FeatureDescriptors& to) {
  const int dim = static_cast<int>(from.cols());
  std::vector<uint8_t> gathered(rows.size() * static_cast<size_t>(dim));
  for (size_t r = 0; r < rows.size(); ++r) {
    std::copy_n(from.data() + static_cast<size_t>(rows[r]) * dim, dim, gathered.data() + r * dim);
  }
  NearestTwo<int32_t> nearest, unused;
  NearestTwoU8(gathered.data(), static_cast<int>(rows.size()), to.data(),
               static_cast<int>(to.rows()), dim, BestKernelIsa(), &nearest, &unused);
  return nearest;
}

int32_t Norm2(const FeatureDescriptors& d, int row) {
  const uint8_t* p = d.data() + static_cast<size_t>(row) * d.cols();
  int32_t s = 0;
  for (Eigen::Index k = 0; k < d.cols(); ++k) s += static_cast<int32_t>(p[k]) * p[k];
  return s;
}

}  // namespace

FeatureMatches KeepGlobalNearest(const FeatureDescriptors& a, const FeatureDescriptors& b,
                                 const FeatureMatches& matches, const MatcherOptions& options) {
  if (matches.empty()) return {};
  MVR_CHECK(a.cols() == b.cols());
  std::vector<int> ia, ib;
  ia.reserve(matches.size());
  ib.reserve(matches.size());
  for (const FeatureMatch& m : matches) {
    ia.push_back(static_cast<int>(m.idx1));
    ib.push_back(static_cast<int>(m.idx2));
  }
  const double ratio2 = options.max_ratio * options.max_ratio;
  const double maxd2 = options.max_distance * options.max_distance;
  auto passes = [&](int32_t d1, int32_t d2, int32_t norm_a, int32_t norm_b) {
    if (norm_a <= 0 || norm_b <= 0) return false;
    if (options.max_ratio < 1.0 && d2 != std::numeric_limits<int32_t>::max() &&
        !(static_cast<double>(d1) < ratio2 * static_cast<double>(d2))) {
      return false;
    }
    return options.max_distance >= 2.0 ||
           static_cast<double>(d1) <=
               maxd2 * std::sqrt(static_cast<double>(norm_a) * static_cast<double>(norm_b));
  };
  const NearestTwo<int32_t> fwd = NearestOfRows(a, ia, b);
  NearestTwo<int32_t> bwd;
  if (options.cross_check) bwd = NearestOfRows(b, ib, a);
  FeatureMatches kept;
  kept.reserve(matches.size());
  for (size_t k = 0; k < matches.size(); ++k) {
    const int32_t na = Norm2(a, ia[k]), nb = Norm2(b, ib[k]);
    if (fwd.idx[k] != ib[k] || !passes(fwd.d1[k], fwd.d2[k], na, nb)) continue;
    if (options.cross_check && (bwd.idx[k] != ia[k] || !passes(bwd.d1[k], bwd.d2[k], na, nb))) {
      continue;
    }
    kept.push_back(matches[k]);
  }
  return kept;
}

}  // namespace mvr::internal
