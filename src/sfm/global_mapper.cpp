#include "mvr/sfm/global_mapper.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <random>
#include <set>
#include <unordered_map>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"

namespace mvr {

void RotationAveragingOptions::Check() const {
  MVR_CHECK_OPTION(max_triplet_error_deg > 0, "rotation.max_triplet_error_deg", "must be > 0");
  MVR_CHECK_OPTION(loss_scale_deg > 0, "rotation.loss_scale_deg", "must be > 0");
  MVR_CHECK_OPTION(max_residual_deg > 0, "rotation.max_residual_deg", "must be > 0");
  MVR_CHECK_OPTION(max_num_iterations >= 1, "rotation.max_num_iterations", "must be >= 1");
}

void GlobalPositioningOptions::Check() const {
  MVR_CHECK_OPTION(loss_scale > 0, "positioning.loss_scale", "must be > 0");
  MVR_CHECK_OPTION(max_num_iterations >= 1, "positioning.max_num_iterations", "must be >= 1");
  MVR_CHECK_OPTION(max_num_tracks >= 1, "positioning.max_num_tracks", "must be >= 1");
  MVR_CHECK_OPTION(tracks_per_image >= 1, "positioning.tracks_per_image", "must be >= 1");
  MVR_CHECK_OPTION(min_residuals_per_thread >= 1, "positioning.min_residuals_per_thread",
                   "must be >= 1");
}

void GlobalMapperOptions::Check() const {
  graph.Check();
  rotation.Check();
  positioning.Check();
  triplets.Check();
  triangulation.Check();
  filter.Check();
  ba.Check();
  final_ba.Check();
  MVR_CHECK_OPTION(num_refinements >= 0, "global.num_refinements", "must be >= 0");
  MVR_CHECK_OPTION(min_image_points >= 1, "global.min_image_points", "must be >= 1");
  MVR_CHECK_OPTION(reliable_tri_angle_deg >= 0, "global.reliable_tri_angle_deg", "must be >= 0");
  MVR_CHECK_OPTION(final_ba_min_track_length >= 2, "global.final_ba_min_track_length",
                   "must be >= 2");
}

namespace {

constexpr double kDegToRad = M_PI / 180.0;

double AngleDeg(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())) / kDegToRad;
}

// Union-find over image ids.
struct DisjointSets {
  std::unordered_map<image_t, image_t> parent;
  image_t Find(image_t x) {
    auto it = parent.find(x);
    if (it == parent.end()) return parent[x] = x;
    if (it->second == x) return x;
    const image_t root = Find(it->second);
    parent[x] = root;
    return root;
  }
  bool Union(image_t a, image_t b) {
    a = Find(a), b = Find(b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  }
};

// The images of the largest connected component of the given pairs (ties: smallest id).
std::set<image_t> LargestComponent(const std::vector<RotationAveragingPair>& pairs,
                                   const std::vector<char>& active) {
  DisjointSets sets;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (active[k]) sets.Union(pairs[k].image_id1, pairs[k].image_id2);
  }
  std::map<image_t, std::set<image_t>> components;
  for (const auto& [id, p] : sets.parent) components[sets.Find(id)].insert(id);
  std::set<image_t> best;
  for (const auto& [root, members] : components) {
    if (members.size() > best.size()) best = members;
  }
  return best;
}

// Drops the pairs that are in no consistent triangle (three images pairwise verified, whose
// rotations around the triangle compose to the identity) and that are the weakest pair (fewest
// inliers) of at least one inconsistent triangle. A wrong pair spoils every triangle it is in;
// blaming all three pairs of such a triangle would also drop the correct pairs of a sparse graph
// (a ring whose neighbours share triangles only with a few long, weak pairs).
size_t RejectByTriplets(const std::vector<RotationAveragingPair>& pairs, double max_error_deg,
                        std::vector<char>* active) {
  std::map<std::pair<image_t, image_t>, size_t> index;
  std::map<image_t, std::vector<image_t>> neighbors;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (!(*active)[k]) continue;
    index[{pairs[k].image_id1, pairs[k].image_id2}] = k;
    neighbors[pairs[k].image_id1].push_back(pairs[k].image_id2);
    neighbors[pairs[k].image_id2].push_back(pairs[k].image_id1);
  }
  // Relative rotation b_from_a of two images of a pair (either order) and the pair's index.
  auto relative = [&](image_t a, image_t b, Eigen::Quaterniond* q, size_t* k) {
    auto it = index.find({a, b});
    if (it != index.end()) {
      *q = pairs[it->second].cam2_from_cam1;
      *k = it->second;
      return true;
    }
    it = index.find({b, a});
    if (it == index.end()) return false;
    *q = pairs[it->second].cam2_from_cam1.conjugate();
    *k = it->second;
    return true;
  };
  std::vector<char> keep = *active;
  size_t rejected = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (!(*active)[k]) continue;
    const image_t a = pairs[k].image_id1, b = pairs[k].image_id2;
    std::vector<image_t>& na = neighbors[a];
    int good = 0, blamed = 0;
    for (image_t c : na) {
      if (c == b) continue;
      Eigen::Quaterniond ca, bc;
      size_t kac = 0, kcb = 0;
      if (!relative(a, c, &ca, &kac) || !relative(c, b, &bc, &kcb)) continue;
      // b_from_a, through c, against the pair's own.
      const Eigen::Quaterniond loop = pairs[k].cam2_from_cam1.conjugate() * (bc * ca);
      if (AngleDeg(loop) <= max_error_deg) {
        ++good;
      } else if (pairs[k].weight <= std::min(pairs[kac].weight, pairs[kcb].weight)) {
        ++blamed;
      }
    }
    if (good == 0 && blamed > 0) {
      keep[k] = 0;
      ++rejected;
    }
  }
  *active = keep;
  return rejected;
}

// cam_from_world rotations along a maximum spanning tree (weights) from `root`.
std::map<image_t, Eigen::Quaterniond> SpanningTreeRotations(
    const std::vector<RotationAveragingPair>& pairs, const std::vector<char>& active,
    image_t root) {
  std::vector<size_t> order;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (active[k]) order.push_back(k);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t x, size_t y) { return pairs[x].weight > pairs[y].weight; });
  DisjointSets sets;
  std::map<image_t, std::vector<std::pair<image_t, Eigen::Quaterniond>>> tree;  // to, to_from_this
  for (size_t k : order) {
    const RotationAveragingPair& p = pairs[k];
    if (!sets.Union(p.image_id1, p.image_id2)) continue;
    tree[p.image_id1].push_back({p.image_id2, p.cam2_from_cam1});
    tree[p.image_id2].push_back({p.image_id1, p.cam2_from_cam1.conjugate()});
  }
  std::map<image_t, Eigen::Quaterniond> rotations;
  rotations[root] = Eigen::Quaterniond::Identity();
  std::queue<image_t> queue;
  queue.push(root);
  while (!queue.empty()) {
    const image_t a = queue.front();
    queue.pop();
    for (const auto& [b, b_from_a] : tree[a]) {
      if (rotations.count(b)) continue;
      rotations[b] = (b_from_a * rotations[a]).normalized();
      queue.push(b);
    }
  }
  return rotations;
}

// Residual of one relative rotation: angle-axis of measured^-1 * R2 * R1^-1.
struct RelativeRotationCost {
  explicit RelativeRotationCost(const Eigen::Quaterniond& m) : m_inv(m.conjugate()) {}
  template <typename T>
  bool operator()(const T* q1, const T* q2, T* residuals) const {
    using Quat = Eigen::Quaternion<T>;
    const Eigen::Map<const Quat> R1(q1), R2(q2);
    const Quat M(T(m_inv.w()), T(m_inv.x()), T(m_inv.y()), T(m_inv.z()));
    const Quat E = M * (R2 * R1.conjugate());
    T q[4] = {E.w(), E.x(), E.y(), E.z()};
    if (q[0] < T(0)) {
      for (T& c : q) c = -c;
    }
    ceres::QuaternionToAngleAxis(q, residuals);
    return true;
  }
  Eigen::Quaterniond m_inv;
};

// Robust refinement of the rotations on every active pair; returns each pair's residual (deg).
std::vector<double> RefineRotations(const std::vector<RotationAveragingPair>& pairs,
                                    const std::vector<char>& active, image_t root,
                                    const RotationAveragingOptions& options, int num_threads,
                                    std::map<image_t, Eigen::Quaterniond>* rotations) {
  std::map<image_t, std::array<double, 4>> params;  // x, y, z, w (Eigen's order)
  for (const auto& [id, q] : *rotations) params[id] = {q.x(), q.y(), q.z(), q.w()};
  ceres::Problem problem;
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (!active[k]) continue;
    auto a = params.find(pairs[k].image_id1), b = params.find(pairs[k].image_id2);
    if (a == params.end() || b == params.end()) continue;
    auto* cost = new ceres::AutoDiffCostFunction<RelativeRotationCost, 3, 4, 4>(
        new RelativeRotationCost(pairs[k].cam2_from_cam1));
    problem.AddResidualBlock(cost, new ceres::CauchyLoss(options.loss_scale_deg * kDegToRad),
                             a->second.data(), b->second.data());
  }
  for (auto& [id, p] : params) {
    if (!problem.HasParameterBlock(p.data())) continue;
    problem.SetManifold(p.data(), new ceres::EigenQuaternionManifold);
  }
  if (problem.HasParameterBlock(params[root].data())) {
    problem.SetParameterBlockConstant(params[root].data());
  }
  ceres::Solver::Options so;
  so.logging_type = ceres::SILENT;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = options.max_num_iterations;
  so.num_threads = num_threads > 0 ? ResolveNumThreads(num_threads) : 1;  // capped to the machine
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (auto& [id, p] : params) {
    (*rotations)[id] = Eigen::Quaterniond(p[3], p[0], p[1], p[2]).normalized();
  }
  std::vector<double> residuals(pairs.size(), 0.0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    auto a = rotations->find(pairs[k].image_id1), b = rotations->find(pairs[k].image_id2);
    if (a == rotations->end() || b == rotations->end()) continue;
    residuals[k] =
        AngleDeg(pairs[k].cam2_from_cam1.conjugate() * (b->second * a->second.conjugate()));
  }
  return residuals;
}

}  // namespace

RotationAveragingResult AverageRotations(const std::vector<RotationAveragingPair>& pairs,
                                         const RotationAveragingOptions& options, int num_threads) {
  options.Check();
  RotationAveragingResult result;
  std::vector<char> active(pairs.size(), 1);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const RotationAveragingPair& p = pairs[k];
    active[k] = p.image_id1 != p.image_id2 && std::isfinite(p.cam2_from_cam1.norm()) &&
                p.cam2_from_cam1.norm() > 0.5;
  }
  result.num_triplet_rejected = RejectByTriplets(pairs, options.max_triplet_error_deg, &active);
  // Two rounds: fit, drop the pairs far from the fit, fit again from the tree of the rest.
  for (int round = 0; round < 2; ++round) {
    const std::set<image_t> component = LargestComponent(pairs, active);
    if (component.empty()) return result;
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (active[k] && !component.count(pairs[k].image_id1)) active[k] = 0;
    }
    const image_t root = *component.begin();
    std::map<image_t, Eigen::Quaterniond> rotations = SpanningTreeRotations(pairs, active, root);
    const std::vector<double> residuals =
        RefineRotations(pairs, active, root, options, num_threads, &rotations);
    result.cam_from_world = rotations;
    std::vector<double> kept;
    bool dropped = false;
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (!active[k]) continue;
      if (residuals[k] > options.max_residual_deg) {
        active[k] = 0;
        dropped = true;
      } else {
        kept.push_back(residuals[k]);
      }
    }
    if (!kept.empty()) {
      std::nth_element(kept.begin(), kept.begin() + kept.size() / 2, kept.end());
      result.residual_deg_median = kept[kept.size() / 2];
    }
    if (!dropped) break;
  }
  // The final component (dropping outliers can split it).
  const std::set<image_t> component = LargestComponent(pairs, active);
  for (auto it = result.cam_from_world.begin(); it != result.cam_from_world.end();) {
    it = component.count(it->first) ? std::next(it) : result.cam_from_world.erase(it);
  }
  for (size_t k = 0; k < pairs.size(); ++k) {
    if (!active[k]) result.outlier_pairs.push_back(k);
  }
  return result;
}

namespace {

// Ray residual of global positioning: direction - scale * (point - centre), scale >= 0. Scaling
// the whole scene scales the scales inversely: the cost has no pull towards a collapse.
struct RayCost {
  explicit RayCost(const Eigen::Vector3d& v) : v(v) {}
  template <typename T>
  bool operator()(const T* center, const T* point, const T* scale, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(v[k]) - scale[0] * (point[k] - center[k]);
    return true;
  }
  Eigen::Vector3d v;
};

}  // namespace

double RotationPairReliability(size_t num_inliers, double tri_angle_deg,
                               double reliable_tri_angle_deg) {
  const double n = static_cast<double>(num_inliers);
  if (!(reliable_tri_angle_deg > 0)) return n;
  // Floored, so that a pair with no triangulation angle at all still ranks by its inliers.
  return n * std::clamp(tri_angle_deg / reliable_tri_angle_deg, 0.01, 1.0);
}

PositioningResult PositionCamerasAndPoints(const std::vector<PositioningRay>& rays,
                                           size_t num_points,
                                           const GlobalPositioningOptions& options, uint64_t seed,
                                           int num_threads) {
  options.Check();
  PositioningResult result;
  if (rays.empty() || num_points == 0) return result;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::map<image_t, std::array<double, 3>> centers;
  for (const PositioningRay& r : rays) {
    MVR_CHECK(r.point < num_points);
    if (!centers.count(r.image_id)) centers[r.image_id] = {0, 0, 0};
  }
  for (auto& [id, c] : centers) c = {uniform(rng), uniform(rng), uniform(rng)};
  std::vector<std::array<double, 3>> points(num_points);
  for (auto& p : points) p = {uniform(rng), uniform(rng), uniform(rng)};
  std::vector<double> scales(rays.size(), 1.0);

  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss loss(options.loss_scale);
  for (size_t k = 0; k < rays.size(); ++k) {
    auto* cost = new ceres::AutoDiffCostFunction<RayCost, 3, 3, 3, 1>(
        new RayCost(rays[k].direction.normalized()));
    problem.AddResidualBlock(cost, &loss, centers[rays[k].image_id].data(),
                             points[rays[k].point].data(), &scales[k]);
    problem.SetParameterLowerBound(&scales[k], 0, 1e-5);
  }
  // Gauge: the first camera's centre is held (the scale is free and harmless).
  problem.SetParameterBlockConstant(centers.begin()->second.data());
  ceres::Solver::Options so;
  so.logging_type = ceres::SILENT;
  so.linear_solver_type = ceres::SPARSE_SCHUR;
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) &&
      !ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    so.linear_solver_type = ceres::ITERATIVE_SCHUR;
    so.preconditioner_type = ceres::SCHUR_JACOBI;
  }
  so.max_num_iterations = options.max_num_iterations;
  so.function_tolerance = 1e-6;
  const int threads = num_threads > 0 ? ResolveNumThreads(num_threads) : 1;  // capped
  const int64_t useful =
      1 + problem.NumResiduals() / std::max<int64_t>(1, options.min_residuals_per_thread);
  so.num_threads = static_cast<int>(std::min<int64_t>(threads, useful));
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  result.num_iterations = static_cast<int>(summary.iterations.size());
  result.success = summary.IsSolutionUsable();
  for (const auto& [id, c] : centers) result.centers[id] = Eigen::Vector3d(c[0], c[1], c[2]);
  result.points.reserve(num_points);
  for (const auto& p : points) result.points.emplace_back(p[0], p[1], p[2]);
  for (const auto& [id, c] : result.centers) result.success = result.success && c.allFinite();
  return result;
}

namespace {

class GlobalModelBuilder {
 public:
  GlobalModelBuilder(const CorrespondenceGraph& graph, const Reconstruction& images,
                     const GlobalMapperOptions& options, MapperReport* report,
                     GlobalMapperReport* global)
      : graph_(graph), o_(options), rec_(images), report_(*report), global_(*global) {
    for (BundleAdjustmentOptions* ba : {&o_.ba, &o_.final_ba}) ba->num_threads = o_.num_threads;
  }

  bool Build() {
    Timer timer;
    if (!EstimateRotations()) return false;
    global_.seconds_rotation = timer.ElapsedSeconds();
    timer.Restart();
    if (!EstimatePositions()) return false;
    global_.seconds_positioning = timer.ElapsedSeconds();
    timer.Restart();
    Refine();
    global_.seconds_refinement = timer.ElapsedSeconds();
    return rec_.NumRegImages() >= 2;
  }

  Reconstruction& model() { return rec_; }

 private:
  bool EstimateRotations() {
    std::vector<RotationAveragingPair> pairs;
    std::vector<size_t> graph_index;  // of each pair
    for (size_t g = 0; g < graph_.pairs().size(); ++g) {
      const CorrespondenceGraphPair& p = graph_.pairs()[g];
      if (p.config == TwoViewConfig::kDegenerate || p.config == TwoViewConfig::kUndefined) {
        continue;
      }
      pairs.push_back({p.image_id1, p.image_id2, p.cam2_from_cam1.rotation,
                       RotationPairReliability(p.inlier_matches.size(), p.tri_angle_deg,
                                               o_.reliable_tri_angle_deg)});
      graph_index.push_back(g);
    }
    global_.num_view_graph_pairs = pairs.size();
    if (o_.triplets.enabled) RotationsFromTriangles(graph_index, &pairs);
    const RotationAveragingResult r = AverageRotations(pairs, o_.rotation, o_.num_threads);
    global_.num_rotation_outliers = r.outlier_pairs.size();
    global_.num_triplet_rejected = r.num_triplet_rejected;
    global_.rotation_residual_deg_median = r.residual_deg_median;
    global_.num_component_images = r.cam_from_world.size();
    rotations_ = r.cam_from_world;
    LogInfo(
        "global mapper: rotations of {} images from {} pairs ({} dropped by triangles, {} "
        "outliers in all; median residual {:.3f} deg)",
        rotations_.size(), pairs.size(), r.num_triplet_rejected, r.outlier_pairs.size(),
        r.residual_deg_median);
    return rotations_.size() >= 2;
  }

  // Three images a < b < c of which at least two pairs are verified, and the keypoints matched
  // consistently by those pairs (by all three when the triangle is closed; else chained through
  // the common image).
  static constexpr size_t kNoPair = static_cast<size_t>(-1);
  struct Triangle {
    std::array<image_t, 3> images;
    std::array<size_t, 3> pairs;  // into the averaging pairs: (a,b), (a,c), (b,c); or kNoPair
    std::vector<std::array<point2D_t, 3>> points;
  };

  std::vector<Triangle> FindTriangles(const std::vector<size_t>& graph_index,
                                      const std::vector<RotationAveragingPair>& pairs) const {
    std::map<std::pair<image_t, image_t>, size_t> index;
    std::map<image_t, std::vector<image_t>> neighbors;
    for (size_t k = 0; k < pairs.size(); ++k) {
      index[{pairs[k].image_id1, pairs[k].image_id2}] = k;
      neighbors[pairs[k].image_id1].push_back(pairs[k].image_id2);
      neighbors[pairs[k].image_id2].push_back(pairs[k].image_id1);
    }
    auto pair_index = [&](image_t u, image_t v) {
      auto it = index.find({u, v});
      return it == index.end() ? kNoPair : it->second;
    };
    // Per pair: keypoint in the first image -> keypoint in the second, and back.
    std::vector<std::unordered_map<point2D_t, point2D_t>> forward(pairs.size()),
        backward(pairs.size());
    for (const auto& [ids, k] : index) {
      for (const FeatureMatch& m : graph_.pairs()[graph_index[k]].inlier_matches) {
        forward[k].emplace(m.idx1, m.idx2);
        backward[k].emplace(m.idx2, m.idx1);
      }
    }
    // Keypoint in view `to` matched by pair k to keypoint x of view `from`.
    auto follow = [&](size_t k, bool from_first, point2D_t x, point2D_t* y) {
      const auto& map = from_first ? forward[k] : backward[k];
      auto it = map.find(x);
      if (it == map.end()) return false;
      *y = it->second;
      return true;
    };
    std::set<std::array<image_t, 3>> candidates;
    for (auto& [m, nb] : neighbors) {
      std::sort(nb.begin(), nb.end());
      for (size_t u = 0; u < nb.size(); ++u) {
        for (size_t v = u + 1; v < nb.size(); ++v) {
          std::array<image_t, 3> t = {m, nb[u], nb[v]};
          std::sort(t.begin(), t.end());
          candidates.insert(t);
        }
      }
    }
    std::vector<Triangle> triangles;
    for (const auto& ids : candidates) {
      Triangle t{
          ids,
          {pair_index(ids[0], ids[1]), pair_index(ids[0], ids[2]), pair_index(ids[1], ids[2])},
          {}};
      // Chained through each image whose two pairs are verified; a chain the third pair
      // contradicts (it matches the first keypoint to another one) is left out.
      const size_t ab = t.pairs[0], ac = t.pairs[1], bc = t.pairs[2];
      auto agrees = [&](size_t k, point2D_t x, point2D_t y) {
        point2D_t z = kInvalidPoint2DIdx;
        return k == kNoPair || !follow(k, true, x, &z) || z == y;
      };
      std::set<std::array<point2D_t, 3>> found;
      if (ab != kNoPair && ac != kNoPair) {  // through a
        for (const auto& [ia, ib] : forward[ab]) {
          point2D_t ic = kInvalidPoint2DIdx;
          if (follow(ac, true, ia, &ic) && agrees(bc, ib, ic)) found.insert({ia, ib, ic});
        }
      }
      if (ab != kNoPair && bc != kNoPair) {  // through b
        for (const auto& [ib, ia] : backward[ab]) {
          point2D_t ic = kInvalidPoint2DIdx;
          if (follow(bc, true, ib, &ic) && agrees(ac, ia, ic)) found.insert({ia, ib, ic});
        }
      }
      if (ac != kNoPair && bc != kNoPair) {  // through c
        for (const auto& [ic, ia] : backward[ac]) {
          point2D_t ib = kInvalidPoint2DIdx;
          if (follow(bc, false, ic, &ib) && agrees(ab, ia, ib)) found.insert({ia, ib, ic});
        }
      }
      // And the tracks seen once in each of the three images (joined through other images too).
      const FeatureTracks& tracks = graph_.tracks();
      for (point2D_t ia = 0; ia < rec_.GetImage(ids[0]).points2D.size(); ++ia) {
        const track_t tr = tracks.TrackOf(ids[0], ia);
        if (tr == kInvalidTrackId) continue;
        std::array<point2D_t, 3> x = {ia, kInvalidPoint2DIdx, kInvalidPoint2DIdx};
        std::array<int, 3> seen = {0, 0, 0};
        for (const TrackElement* el = tracks.TrackBegin(tr); el != tracks.TrackEnd(tr); ++el) {
          for (int v = 0; v < 3; ++v) {
            if (el->image_id == ids[v]) {
              ++seen[v];
              x[v] = el->point2D_idx;
            }
          }
        }
        if (seen[0] == 1 && seen[1] == 1 && seen[2] == 1 && agrees(ab, x[0], x[1]) &&
            agrees(ac, x[0], x[2]) && agrees(bc, x[1], x[2])) {
          found.insert(x);
        }
      }
      // A keypoint in two chains that disagree is left out of both.
      std::map<std::pair<int, point2D_t>, int> uses;
      for (const auto& x : found) {
        for (int v = 0; v < 3; ++v) ++uses[{v, x[v]}];
      }
      for (const auto& x : found) {
        bool unique = true;
        for (int v = 0; v < 3; ++v) unique = unique && uses[{v, x[v]}] == 1;
        if (unique) t.points.push_back(x);
      }
      if (t.points.size() < o_.triplets.min_tracks) continue;
      triangles.push_back(std::move(t));  // sorted (from the set): the spread sample is stable
    }
    return triangles;
  }

  // Each pair's rotation from the adjustment of its best-supported triangle (most points fitting
  // all three views), where one holds. The triangles, most common points first, are adjusted
  // while one of their pairs is in fewer than triangles_per_pair adjusted ones.
  void RotationsFromTriangles(const std::vector<size_t>& graph_index,
                              std::vector<RotationAveragingPair>* pairs) {
    // Only where the two-view rotations are in doubt: in a view graph of well-triangulating
    // pairs the triangles would cost time and change nothing.
    size_t unreliable = 0;
    for (size_t g : graph_index) {
      unreliable += graph_.pairs()[g].tri_angle_deg < o_.reliable_tri_angle_deg;
    }
    if (static_cast<double>(unreliable) <
        o_.triplets.min_unreliable_share * static_cast<double>(graph_index.size())) {
      LogInfo("global mapper: no triangles adjusted ({} of {} pairs barely triangulate)",
              unreliable, graph_index.size());
      return;
    }
    std::vector<Triangle> triangles = FindTriangles(graph_index, *pairs);
    std::stable_sort(triangles.begin(), triangles.end(), [](const auto& x, const auto& y) {
      return x.points.size() > y.points.size();
    });
    std::vector<size_t> used(pairs->size(), 0);
    std::vector<const Triangle*> selected;
    for (const Triangle& t : triangles) {
      bool wanted = false;
      for (size_t k : t.pairs) {
        wanted = wanted || (k != kNoPair && used[k] < o_.triplets.triangles_per_pair);
      }
      if (!wanted) continue;
      for (size_t k : t.pairs) used[k] += k != kNoPair;
      selected.push_back(&t);
    }
    std::vector<TripletSolution> solutions(selected.size());
    ParallelFor(
        0, static_cast<int64_t>(selected.size()),
        [&](int64_t n) {
          const Triangle& t = *selected[n];
          TripletProblem problem;
          const std::array<image_t, 3>& ids = t.images;
          for (int e = 0; e < 3; ++e) {
            problem.has_pair[e] = t.pairs[e] != kNoPair;
            if (problem.has_pair[e]) {
              problem.pair_poses[e] = graph_.pairs()[graph_index[t.pairs[e]]].cam2_from_cam1;
            }
          }
          std::array<const Image*, 3> images;
          std::array<const Camera*, 3> cameras;
          for (int v = 0; v < 3; ++v) {
            images[v] = &rec_.GetImage(ids[v]);
            cameras[v] = &rec_.GetCamera(images[v]->camera_id);
            problem.focal[v] = cameras[v]->MeanFocalLength();
          }
          problem.points.reserve(t.points.size());
          for (const auto& idx : t.points) {
            std::array<Eigen::Vector2d, 3> x;
            for (int v = 0; v < 3; ++v) {
              x[v] = cameras[v]->CamFromImg(images[v]->points2D[idx[v]].xy);
            }
            problem.points.push_back(x);
          }
          solutions[n] = AdjustTriplet(problem, o_.triplets);
        },
        o_.num_threads);
    std::vector<double> sigmas;
    for (const TripletSolution& t : solutions) {
      if (t.success) sigmas.push_back(t.sigma_px);
    }
    double max_sigma = 0;
    if (!sigmas.empty()) {
      std::nth_element(sigmas.begin(), sigmas.begin() + sigmas.size() / 2, sigmas.end());
      max_sigma = o_.triplets.max_sigma_ratio * sigmas[sigmas.size() / 2];
    }
    std::vector<int> best(pairs->size(), -1);
    for (size_t n = 0; n < selected.size(); ++n) {
      if (!solutions[n].success || solutions[n].sigma_px > max_sigma) continue;
      ++global_.num_triangles_adjusted;
      for (size_t k : selected[n]->pairs) {
        if (k == kNoPair) continue;
        if (best[k] < 0 || solutions[n].sigma_px < solutions[best[k]].sigma_px) {
          best[k] = static_cast<int>(n);
        }
      }
    }
    for (size_t k = 0; k < pairs->size(); ++k) {
      if (best[k] < 0) continue;
      const Triangle& t = *selected[best[k]];
      const int e =
          static_cast<int>(std::find(t.pairs.begin(), t.pairs.end(), k) - t.pairs.begin());
      const Eigen::Quaterniond q = solutions[best[k]].rotations[e];
      ++global_.num_pairs_from_triangles;
      if (AngleDeg(q.conjugate() * (*pairs)[k].cam2_from_cam1) > 2.0) {
        ++global_.num_pairs_changed;
        LogDebug("global mapper: pair {}-{} rotation moved {:.2f} deg by its triangle",
                 rec_.GetImage((*pairs)[k].image_id1).name,
                 rec_.GetImage((*pairs)[k].image_id2).name,
                 AngleDeg(q.conjugate() * (*pairs)[k].cam2_from_cam1));
      }
      (*pairs)[k].cam2_from_cam1 = q;
      // The third view resolved the relief: the pair is weighed by its inliers alone.
      (*pairs)[k].weight =
          static_cast<double>(graph_.pairs()[graph_index[k]].inlier_matches.size());
    }
    LogInfo(
        "global mapper: {} of {} triangles adjusted on their common points; {} pair rotations "
        "from them ({} moved by more than 2 deg)",
        global_.num_triangles_adjusted, triangles.size(), global_.num_pairs_from_triangles,
        global_.num_pairs_changed);
  }

  // Tracks with at least two observations in the component, longest first (stable).
  std::vector<std::pair<size_t, track_t>> TracksByLength() const {
    const FeatureTracks& tracks = graph_.tracks();
    std::vector<std::pair<size_t, track_t>> order;
    for (track_t t = 0; t < tracks.NumTracks(); ++t) {
      size_t n = 0;
      for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
        n += rotations_.count(el->image_id);
      }
      if (n >= 2) order.emplace_back(n, t);
    }
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    return order;
  }

  // The positions need a well-spread sample, not every track: longest first, a track kept while
  // one of its images has fewer than tracks_per_image kept so far. The refinement triangulates
  // all of them afterwards.
  std::vector<track_t> SamplePositioningTracks() const {
    const FeatureTracks& tracks = graph_.tracks();
    std::unordered_map<image_t, size_t> per_image;
    std::vector<track_t> sample;
    for (const auto& entry : TracksByLength()) {
      if (sample.size() >= o_.positioning.max_num_tracks) break;
      bool wanted = false;
      for (const TrackElement* el = tracks.TrackBegin(entry.second);
           el != tracks.TrackEnd(entry.second); ++el) {
        wanted = wanted || (rotations_.count(el->image_id) &&
                            per_image[el->image_id] < o_.positioning.tracks_per_image);
      }
      if (!wanted) continue;
      for (const TrackElement* el = tracks.TrackBegin(entry.second);
           el != tracks.TrackEnd(entry.second); ++el) {
        ++per_image[el->image_id];
      }
      sample.push_back(entry.second);
    }
    return sample;
  }

  // The world-frame viewing rays of the tracks' observations in the rotated images (point k is
  // track_of_point[k]).
  std::vector<PositioningRay> PositioningRays(const std::vector<track_t>& track_of_point) const {
    const FeatureTracks& tracks = graph_.tracks();
    std::vector<PositioningRay> rays;
    for (size_t k = 0; k < track_of_point.size(); ++k) {
      const uint32_t point = static_cast<uint32_t>(k);
      const track_t t = track_of_point[k];
      for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
        auto it = rotations_.find(el->image_id);
        if (it == rotations_.end()) continue;
        const Image& image = rec_.GetImage(el->image_id);
        const Camera& camera = rec_.GetCamera(image.camera_id);
        const Eigen::Vector2d x = camera.CamFromImg(image.points2D[el->point2D_idx].xy);
        const Eigen::Vector3d ray = it->second.conjugate() * x.homogeneous().normalized();
        if (!ray.allFinite()) continue;
        rays.push_back({el->image_id, point, ray});
      }
    }
    return rays;
  }

  // Registers the positioned images and adds the positioned points with their observations in
  // registered images.
  void AddPositionedModel(const PositioningResult& p, const std::vector<track_t>& track_of_point) {
    const FeatureTracks& tracks = graph_.tracks();
    for (const auto& [id, c] : p.centers) {
      const Eigen::Quaterniond& R = rotations_.at(id);
      rec_.RegisterImage(id, Rigid3d(R, -(R * c)));
    }
    for (size_t k = 0; k < track_of_point.size(); ++k) {
      const track_t t = track_of_point[k];
      Track track;
      for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
        if (rec_.HasImage(el->image_id) && rec_.GetImage(el->image_id).registered) {
          track.push_back(*el);
        }
      }
      // Two-view tracks help place the cameras; as points they are left out like the
      // triangulator's (TriangulationOptions::ignore_two_view_tracks).
      const size_t min_size = o_.triangulation.ignore_two_view_tracks ? 3 : 2;
      if (track.size() >= min_size && p.points[k].allFinite()) {
        rec_.AddPoint3D(p.points[k], track);
      }
    }
  }

  bool EstimatePositions() {
    const std::vector<track_t> track_of_point = SamplePositioningTracks();
    const std::vector<PositioningRay> rays = PositioningRays(track_of_point);
    global_.num_positioning_tracks = track_of_point.size();
    const PositioningResult p = PositionCamerasAndPoints(
        rays, track_of_point.size(), o_.positioning, o_.random_seed, o_.num_threads);
    LogInfo("global mapper: positions of {} images and {} points ({} rays, {} iterations){}",
            p.centers.size(), track_of_point.size(), rays.size(), p.num_iterations,
            p.success ? "" : " failed");
    if (!p.success) return false;
    AddPositionedModel(p, track_of_point);
    return rec_.NumRegImages() >= 2;
  }

  void Refine() {
    // The positions are good in angle, not in pixels: a loose, robust first adjustment, then
    // rounds of filtering, re-triangulation and adjustment as after the incremental mapper's
    // global adjustments.
    Triangulator triangulator(graph_, &rec_, o_.triangulation);
    BundleAdjustmentOptions first = o_.ba;
    first.loss = LossType::kCauchy;
    first.loss_scale = 4.0;
    first.max_num_iterations = std::max(first.max_num_iterations, 50);
    RunBA("global-first", first);
    ObservationFilterOptions loose = o_.filter;
    loose.max_reproj_error = 4 * o_.filter.max_reproj_error;
    Filter(loose);
    RunBA("global", o_.ba);
    for (int round = 0; round < o_.num_refinements; ++round) {
      const size_t before = rec_.ComputeNumObservations();
      const size_t removed = Filter(o_.filter);
      report_.triangulation += triangulator.Retriangulate();
      const size_t after = rec_.ComputeNumObservations();
      RunBA("global", o_.ba);
      const size_t changed = removed + (after > before ? after - before : before - after);
      if (changed < 0.001 * std::max<size_t>(before, 1)) break;
    }
    Filter(o_.filter);
    RunBA("final", o_.final_ba);
    Filter(o_.filter);
  }

  size_t Filter(const ObservationFilterOptions& filter) {
    Timer timer;
    const ObservationFilterReport f = FilterObservations(filter, {}, &rec_);
    report_.filtering.num_observations_removed += f.num_observations_removed;
    report_.filtering.num_points_removed += f.num_points_removed;
    for (image_t id : rec_.RegImageIds()) {
      if (rec_.GetImage(id).NumPoints3D() < static_cast<size_t>(o_.min_image_points)) {
        LogDebug("global mapper: {} deregistered (too few points left)", rec_.GetImage(id).name);
        DeRegister(id);
      }
    }
    report_.times.filtering += timer.ElapsedSeconds();
    return f.num_observations_removed;
  }

  void DeRegister(image_t id) {
    // Points left with fewer than two observations go with the image.
    std::vector<point3D_t> touched;
    for (const Point2D& p : rec_.GetImage(id).points2D) {
      if (p.HasPoint3D()) touched.push_back(p.point3D_id);
    }
    rec_.DeRegisterImage(id);
    for (point3D_t pid : touched) {
      if (rec_.HasPoint3D(pid) && rec_.GetPoint3D(pid).track.size() < 2) rec_.DeletePoint3D(pid);
    }
  }

  void RunBA(const char* kind, const BundleAdjustmentOptions& options) {
    Timer timer;
    const std::vector<image_t> reg = rec_.RegImageIds();
    if (reg.size() < 2) return;
    BundleAdjustmentConfig config;
    for (image_t id : reg) config.images.insert(id);
    // Gauge: the image with the most points held, the scale to its best-covisible neighbour.
    image_t fixed = reg[0];
    for (image_t id : reg) {
      if (rec_.GetImage(id).NumPoints3D() > rec_.GetImage(fixed).NumPoints3D()) fixed = id;
    }
    image_t scale = kInvalidImageId;
    for (const auto& [nb, pair] : graph_.Neighbors(fixed)) {
      if (rec_.GetImage(nb).registered &&
          (scale == kInvalidImageId ||
           graph_.pairs()[pair].inlier_matches.size() >
               graph_.pairs()[graph_.PairIndex(fixed, scale)].inlier_matches.size())) {
        scale = nb;
      }
    }
    if (scale == kInvalidImageId) scale = reg[0] == fixed ? reg[1] : reg[0];
    config.constant_poses.insert(fixed);
    config.scale_reference_image = fixed;
    config.scale_fixed_image = scale;
    const BundleAdjustmentSummary s =
        std::string(kind) == "final"
            ? RunFinalBundleAdjustment(options, config, o_.final_ba_min_track_length, &rec_)
            : RunBundleAdjustment(options, config, &rec_);
    report_.bundle_adjustments.push_back({kind, 0, rec_.NumRegImages(), s});
    report_.times.global_ba += timer.ElapsedSeconds();
  }

  const CorrespondenceGraph& graph_;
  GlobalMapperOptions o_;
  Reconstruction rec_;
  MapperReport& report_;
  GlobalMapperReport& global_;
  std::map<image_t, Eigen::Quaterniond> rotations_;
};

}  // namespace

MapperResult RunGlobalMapper(const Reconstruction& images,
                             const std::vector<ImagePairMatches>& pairs,
                             const GlobalMapperOptions& options,
                             GlobalMapperReport* global_report) {
  options.Check();
  MapperResult result;
  MapperReport& report = result.report;
  GlobalMapperReport local;
  GlobalMapperReport& global = global_report ? *global_report : local;
  Timer total;
  Timer graph_timer;
  const CorrespondenceGraph graph = BuildMapperGraph(images, pairs, options.graph);
  report.graph = graph.statistics();
  report.times.graph = graph_timer.ElapsedSeconds();
  if (graph.pairs().empty()) {
    report.messages.push_back("no verified image pair with enough inlier matches");
    LogWarning("global mapper: {}", report.messages.back());
    report.times.total = total.ElapsedSeconds();
    return result;
  }
  GlobalModelBuilder builder(graph, images, options, &report, &global);
  if (builder.Build()) {
    LogInfo("global mapper: {} images, {} points", builder.model().NumRegImages(),
            builder.model().NumPoints3D());
    result.models.push_back(std::move(builder.model()));
  } else {
    report.messages.push_back(
        "global mapper: no model (the view graph gave no usable rotations "
        "or positions)");
    LogWarning("{}", report.messages.back());
  }
  report.times.total = total.ElapsedSeconds();
  return result;
}

}  // namespace mvr
