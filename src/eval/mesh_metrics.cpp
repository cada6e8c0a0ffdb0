#include "mvr/eval/mesh_metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

#include <fmt/format.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/core/random.h"
#include "mvr/core/triangle_distance.h"

namespace mvr {
namespace {

Eigen::Vector3d V(const PlyData& m, int i) {
  return m.vertices[i].cast<double>();
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Union(int a, int b) { parent[Find(a)] = Find(b); }
};

Eigen::AlignedBox3d MeshBox(const PlyData& m) {
  Eigen::AlignedBox3d box;
  for (const auto& f : m.faces)
    for (int c = 0; c < 3; ++c) box.extend(V(m, f[c]));
  return box;
}

// Sign of the edge function of the 2-D edge a -> b at p, with ties broken by moving p by
// (eps, eps^2): the same perturbation for every triangle, so that a ray through a shared edge or
// vertex is counted consistently.
int EdgeSign(double ax, double ay, double bx, double by, double px, double py) {
  const double e = (bx - ax) * (py - ay) - (by - ay) * (px - ax);
  if (e > 0) return 1;
  if (e < 0) return -1;
  const double dx = -(by - ay);  // d e / d px
  if (dx > 0) return 1;
  if (dx < 0) return -1;
  const double dy = bx - ax;  // d e / d py
  return dy > 0 ? 1 : (dy < 0 ? -1 : 0);
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - 1);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

DistanceStats Stats(const std::vector<double>& d) {
  DistanceStats s;
  if (d.empty()) return s;
  double sum = 0;
  for (double x : d) {
    sum += x;
    s.max = std::max(s.max, x);
  }
  s.mean = sum / d.size();
  s.p95 = Percentile(d, 0.95);
  return s;
}

// Distances from query points to a mesh: the kd-tree holds the mesh's vertices (standing for their
// incident faces) and surface samples (standing for their face); the exact point-to-triangle
// distance is taken over the faces of the k nearest of these proxies.
class MeshDistance {
 public:
  MeshDistance(const PlyData& mesh, const SurfaceSamples& samples) : mesh_(mesh), tree_(false) {
    // Vertex -> faces (CSR).
    const size_t nv = mesh.vertices.size();
    std::vector<int> count(nv + 1, 0);
    for (const auto& f : mesh.faces)
      for (int c = 0; c < 3; ++c) ++count[f[c] + 1];
    for (size_t i = 0; i < nv; ++i) count[i + 1] += count[i];
    vertex_face_start_ = count;
    vertex_faces_.resize(count[nv]);
    std::vector<int> fill(count.begin(), count.end() - 1);
    for (size_t fi = 0; fi < mesh.faces.size(); ++fi)
      for (int c = 0; c < 3; ++c) vertex_faces_[fill[mesh.faces[fi][c]]++] = static_cast<int>(fi);

    cloud_.reset(new pcl::PointCloud<pcl::PointXYZ>);
    for (size_t i = 0; i < nv; ++i) {
      if (vertex_face_start_[i + 1] == vertex_face_start_[i]) continue;
      cloud_->push_back(
          pcl::PointXYZ(mesh.vertices[i].x(), mesh.vertices[i].y(), mesh.vertices[i].z()));
      proxy_.push_back(static_cast<int>(i));  // >= 0: a vertex
    }
    for (size_t s = 0; s < samples.points.size(); ++s) {
      const Eigen::Vector3f p = samples.points[s].cast<float>();
      cloud_->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      proxy_.push_back(-1 - samples.faces[s]);  // < 0: a face
    }
    tree_.setInputCloud(cloud_);
  }

  double Distance(const Eigen::Vector3d& p, std::vector<int>* candidates) const {
    constexpr int kNeighbours = 8;
    pcl::Indices idx(kNeighbours);
    std::vector<float> sq(kNeighbours);
    const int found =
        tree_.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), kNeighbours, idx, sq);
    candidates->clear();
    for (int n = 0; n < found; ++n) {
      const int pr = proxy_[idx[n]];
      if (pr < 0) {
        candidates->push_back(-1 - pr);
      } else {
        for (int k = vertex_face_start_[pr]; k < vertex_face_start_[pr + 1]; ++k)
          candidates->push_back(vertex_faces_[k]);
      }
    }
    std::sort(candidates->begin(), candidates->end());
    candidates->erase(std::unique(candidates->begin(), candidates->end()), candidates->end());
    double best = std::numeric_limits<double>::infinity();
    for (int fi : *candidates) {
      const auto& f = mesh_.faces[fi];
      best =
          std::min(best, PointTriangleDistance(p, V(mesh_, f[0]), V(mesh_, f[1]), V(mesh_, f[2])));
    }
    return best;
  }

 private:
  const PlyData& mesh_;
  std::vector<int> vertex_face_start_, vertex_faces_;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_;
  std::vector<int> proxy_;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
};

std::vector<double> Distances(const std::vector<Eigen::Vector3d>& points, const MeshDistance& to,
                              int threads) {
  std::vector<double> d(points.size());
  ParallelForRange(
      0, static_cast<int64_t>(points.size()), 4096,
      [&](int64_t b, int64_t e) {
        std::vector<int> candidates;
        for (int64_t i = b; i < e; ++i) d[i] = to.Distance(points[i], &candidates);
      },
      threads);
  return d;
}

}  // namespace

MeshTopology AnalyzeMeshTopology(const PlyData& mesh) {
  MeshTopology t;
  const size_t nv = mesh.vertices.size();
  t.num_vertices = nv;
  t.num_faces = mesh.faces.size();
  std::vector<uint8_t> referenced(nv, 0);
  // Directed edges as (undirected key, forward?).
  std::vector<std::pair<uint64_t, uint8_t>> edges;
  edges.reserve(3 * mesh.faces.size());
  for (const auto& f : mesh.faces) {
    if (f[0] == f[1] || f[1] == f[2] || f[2] == f[0]) {
      ++t.degenerate_faces;
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      const uint32_t a = f[c], b = f[(c + 1) % 3];
      referenced[a] = 1;
      const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      edges.emplace_back(key, a < b);
    }
    const Eigen::Vector3d A = V(mesh, f[0]), Bv = V(mesh, f[1]), C = V(mesh, f[2]);
    t.area += 0.5 * (Bv - A).cross(C - A).norm();
    t.signed_volume += A.dot(Bv.cross(C)) / 6.0;
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    int forward = 0;
    while (j < edges.size() && edges[j].first == edges[i].first) forward += edges[j++].second;
    const size_t n = j - i;
    ++t.num_edges;
    if (n == 1) ++t.boundary_edges;
    if (n > 2) ++t.non_manifold_edges;
    if (n == 2 && forward != 1) ++t.misoriented_edges;
    i = j;
  }
  for (uint8_t r : referenced) t.unreferenced_vertices += !r;
  const size_t num_ref = nv - t.unreferenced_vertices;
  const size_t num_good_faces = t.num_faces - t.degenerate_faces;
  t.euler_characteristic = static_cast<int64_t>(num_ref) - static_cast<int64_t>(t.num_edges) +
                           static_cast<int64_t>(num_good_faces);

  // Components.
  UnionFind uf(nv);
  for (const auto& f : mesh.faces) {
    uf.Union(f[0], f[1]);
    uf.Union(f[1], f[2]);
  }
  std::vector<uint8_t> root(nv, 0);
  for (size_t i = 0; i < nv; ++i) {
    if (!referenced[i]) continue;
    const int r = uf.Find(static_cast<int>(i));
    if (!root[r]) {
      root[r] = 1;
      ++t.num_components;
    }
  }

  // Vertex fans: the link of a vertex (the opposite edges of its faces) must be one cycle (or
  // one path on a boundary).
  std::vector<int> start(nv + 1, 0);
  for (const auto& f : mesh.faces)
    for (int c = 0; c < 3; ++c) ++start[f[c] + 1];
  for (size_t i = 0; i < nv; ++i) start[i + 1] += start[i];
  std::vector<std::array<int, 2>> link(start[nv]);
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (const auto& f : mesh.faces) {
    if (f[0] == f[1] || f[1] == f[2] || f[2] == f[0]) continue;
    for (int c = 0; c < 3; ++c) link[fill[f[c]]++] = {f[(c + 1) % 3], f[(c + 2) % 3]};
  }
  std::vector<int> nodes, degree, parent;
  for (size_t v = 0; v < nv; ++v) {
    const int b = start[v], e = fill[v];
    if (b == e) continue;
    nodes.clear();
    for (int k = b; k < e; ++k) {
      nodes.push_back(link[k][0]);
      nodes.push_back(link[k][1]);
    }
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    degree.assign(nodes.size(), 0);
    parent.resize(nodes.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    for (int k = b; k < e; ++k) {
      const int a = static_cast<int>(std::lower_bound(nodes.begin(), nodes.end(), link[k][0]) -
                                     nodes.begin());
      const int c = static_cast<int>(std::lower_bound(nodes.begin(), nodes.end(), link[k][1]) -
                                     nodes.begin());
      ++degree[a];
      ++degree[c];
      parent[find(a)] = find(c);
    }
    int components = 0, ends = 0;
    bool bad = false;
    for (size_t n = 0; n < nodes.size(); ++n) {
      components += find(static_cast<int>(n)) == static_cast<int>(n);
      if (degree[n] == 1) ++ends;
      if (degree[n] > 2) bad = true;
    }
    if (bad || components != 1 || (ends != 0 && ends != 2)) ++t.non_manifold_vertices;
  }

  // Duplicate positions.
  std::vector<int> order(nv);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](int a, int b) {
    const auto& p = mesh.vertices[a];
    const auto& q = mesh.vertices[b];
    return std::tie(p.x(), p.y(), p.z()) < std::tie(q.x(), q.y(), q.z());
  };
  std::sort(order.begin(), order.end(), less);
  for (size_t i = 1; i < nv; ++i)
    t.duplicate_vertices += mesh.vertices[order[i]] == mesh.vertices[order[i - 1]];
  return t;
}

VoxelGridSpec VoxelGridSpec::Covering(const Eigen::AlignedBox3d& box, int resolution) {
  MVR_CHECK(!box.isEmpty() && resolution >= 1);
  VoxelGridSpec g;
  g.voxel_size = box.sizes().maxCoeff() / resolution;
  MVR_CHECK(g.voxel_size > 0);
  g.origin = box.min();
  for (int a = 0; a < 3; ++a)
    g.dims[a] = std::max(1, static_cast<int>(std::ceil(box.sizes()[a] / g.voxel_size - 1e-9)));
  return g;
}

std::vector<uint8_t> VoxelizeMesh(const PlyData& mesh, const VoxelGridSpec& grid, int num_threads) {
  const int nx = grid.dims.x(), ny = grid.dims.y(), nz = grid.dims.z();
  const double h = grid.voxel_size;
  std::vector<uint8_t> out(grid.NumVoxels(), 0);
  // Faces by the rows (j) of column centres their xy-projection spans.
  std::vector<std::vector<int>> rows(ny);
  for (size_t fi = 0; fi < mesh.faces.size(); ++fi) {
    const auto& f = mesh.faces[fi];
    double ymin = std::numeric_limits<double>::max(), ymax = -ymin;
    for (int c = 0; c < 3; ++c) {
      ymin = std::min(ymin, static_cast<double>(mesh.vertices[f[c]].y()));
      ymax = std::max(ymax, static_cast<double>(mesh.vertices[f[c]].y()));
    }
    const int j0 = std::max(0, static_cast<int>(std::ceil((ymin - grid.origin.y()) / h - 0.5)));
    const int j1 =
        std::min(ny - 1, static_cast<int>(std::floor((ymax - grid.origin.y()) / h - 0.5)));
    for (int j = j0; j <= j1; ++j) rows[j].push_back(static_cast<int>(fi));
  }
  ParallelFor(
      0, ny,
      [&](int64_t j) {
        struct Crossing {
          int i;
          double z;
          int sign;
        };
        std::vector<Crossing> crossings;
        const double py = grid.origin.y() + (j + 0.5) * h;
        for (int fi : rows[j]) {
          const auto& f = mesh.faces[fi];
          const Eigen::Vector3d a = V(mesh, f[0]), b = V(mesh, f[1]), c = V(mesh, f[2]);
          const double xmin = std::min({a.x(), b.x(), c.x()}),
                       xmax = std::max({a.x(), b.x(), c.x()});
          const int i0 =
              std::max(0, static_cast<int>(std::ceil((xmin - grid.origin.x()) / h - 0.5)));
          const int i1 =
              std::min(nx - 1, static_cast<int>(std::floor((xmax - grid.origin.x()) / h - 0.5)));
          const double area2 =
              (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
          if (area2 == 0) continue;  // seen edge-on: the ray does not cross it
          for (int i = i0; i <= i1; ++i) {
            const double px = grid.origin.x() + (i + 0.5) * h;
            const int s0 = EdgeSign(b.x(), b.y(), c.x(), c.y(), px, py);
            const int s1 = EdgeSign(c.x(), c.y(), a.x(), a.y(), px, py);
            const int s2 = EdgeSign(a.x(), a.y(), b.x(), b.y(), px, py);
            if (s0 == 0 || s0 != s1 || s1 != s2) continue;
            const double w0 = (c.x() - b.x()) * (py - b.y()) - (c.y() - b.y()) * (px - b.x());
            const double w1 = (a.x() - c.x()) * (py - c.y()) - (a.y() - c.y()) * (px - c.x());
            const double w2 = (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
            const double z = (w0 * a.z() + w1 * b.z() + w2 * c.z()) / (w0 + w1 + w2);
            crossings.push_back({i, z, area2 > 0 ? 1 : -1});
          }
        }
        std::sort(crossings.begin(), crossings.end(), [](const Crossing& x, const Crossing& y) {
          return x.i != y.i ? x.i < y.i : x.z > y.z;
        });
        for (size_t s = 0; s < crossings.size();) {
          size_t e = s;
          while (e < crossings.size() && crossings[e].i == crossings[s].i) ++e;
          const int i = crossings[s].i;
          int winding = 0;
          size_t next = s;
          for (int k = nz - 1; k >= 0; --k) {
            const double zk = grid.origin.z() + (k + 0.5) * h;
            while (next < e && crossings[next].z > zk) winding += crossings[next++].sign;
            if (winding != 0) out[grid.Index(i, static_cast<int>(j), k)] = 1;
          }
          s = e;
        }
      },
      num_threads);
  return out;
}

SurfaceSamples SampleMeshSurface(const PlyData& mesh, size_t num_samples, uint64_t seed) {
  SurfaceSamples s;
  std::vector<double> cumulative(mesh.faces.size());
  double total = 0;
  for (size_t fi = 0; fi < mesh.faces.size(); ++fi) {
    const auto& f = mesh.faces[fi];
    total += 0.5 * (V(mesh, f[1]) - V(mesh, f[0])).cross(V(mesh, f[2]) - V(mesh, f[0])).norm();
    cumulative[fi] = total;
  }
  if (!(total > 0)) return s;
  Rng rng(seed);
  s.points.reserve(num_samples);
  s.faces.reserve(num_samples);
  for (size_t n = 0; n < num_samples; ++n) {
    const double u = rng.Uniform(0, total);
    size_t fi = std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin();
    fi = std::min(fi, mesh.faces.size() - 1);
    const auto& f = mesh.faces[fi];
    const double r1 = std::sqrt(rng.Uniform()), r2 = rng.Uniform();
    s.points.push_back((1 - r1) * V(mesh, f[0]) + r1 * (1 - r2) * V(mesh, f[1]) +
                       r1 * r2 * V(mesh, f[2]));
    s.faces.push_back(static_cast<int>(fi));
  }
  return s;
}

void MeshComparisonOptions::Check() const {
  MVR_CHECK_OPTION(voxel_size >= 0, "voxel_size", "must be >= 0");
  MVR_CHECK_OPTION(resolution >= 1 && resolution <= 2048, "resolution", "must be in [1, 2048]");
  MVR_CHECK_OPTION(containment_tolerance_voxels >= 0, "containment_tolerance_voxels",
                   "must be >= 0");
  MVR_CHECK_OPTION(num_samples >= 1, "num_samples", "must be >= 1");
}

MeshComparison CompareMeshes(const PlyData& estimate, const PlyData& truth,
                             const MeshComparisonOptions& options) {
  options.Check();
  MVR_CHECK_MSG(!estimate.faces.empty() && !truth.faces.empty(),
                "CompareMeshes needs two meshes with faces");
  const int threads = options.num_threads;
  MeshComparison c;
  const Eigen::AlignedBox3d truth_box = MeshBox(truth);
  c.object_diagonal = truth_box.diagonal().norm();
  Eigen::AlignedBox3d box = truth_box;
  box.extend(MeshBox(estimate));
  const double h =
      options.voxel_size > 0 ? options.voxel_size : box.sizes().maxCoeff() / options.resolution;
  box.min().array() -= 2 * h;
  box.max().array() += 2 * h;
  c.grid.voxel_size = h;
  c.grid.origin = box.min();
  for (int a = 0; a < 3; ++a)
    c.grid.dims[a] = std::max(1, static_cast<int>(std::ceil(box.sizes()[a] / h)));
  MVR_CHECK_MSG(c.grid.NumVoxels() < (size_t(1) << 32), "CompareMeshes: IoU grid too large");

  const std::vector<uint8_t> a = VoxelizeMesh(estimate, c.grid, threads);
  const std::vector<uint8_t> b = VoxelizeMesh(truth, c.grid, threads);
  size_t na = 0, nb = 0, ni = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    na += a[i];
    nb += b[i];
    ni += a[i] & b[i];
  }
  const double v = h * h * h;
  c.volume_estimate = na * v;
  c.volume_truth = nb * v;
  c.volume_intersection = ni * v;
  c.iou = (na + nb - ni) > 0 ? static_cast<double>(ni) / (na + nb - ni) : 0.0;
  c.truth_volume_covered = nb > 0 ? static_cast<double>(ni) / nb : 0.0;

  const SurfaceSamples est_samples =
      SampleMeshSurface(estimate, options.num_samples, options.random_seed);
  const SurfaceSamples truth_samples =
      SampleMeshSurface(truth, options.num_samples, options.random_seed + 1);
  c.num_samples = options.num_samples;
  const MeshDistance to_truth(truth, truth_samples);
  const MeshDistance to_estimate(estimate, est_samples);
  const std::vector<double> d_et = Distances(est_samples.points, to_truth, threads);
  const std::vector<double> d_te = Distances(truth_samples.points, to_estimate, threads);
  c.estimate_to_truth = Stats(d_et);
  c.truth_to_estimate = Stats(d_te);
  c.chamfer_mean = 0.5 * (c.estimate_to_truth.mean + c.truth_to_estimate.mean);
  const double diag = c.object_diagonal > 0 ? c.object_diagonal : 1.0;
  c.chamfer_mean_rel = c.chamfer_mean / diag;
  c.estimate_to_truth_p95_rel = c.estimate_to_truth.p95 / diag;
  c.truth_to_estimate_p95_rel = c.truth_to_estimate.p95 / diag;

  c.containment_tolerance = options.containment_tolerance_voxels * h;
  size_t contained = 0;
  for (size_t s = 0; s < truth_samples.points.size(); ++s) {
    const Eigen::Vector3d g = (truth_samples.points[s] - c.grid.origin) / h;
    const Eigen::Vector3i q = g.array().floor().cast<int>();
    const bool inside = (q.array() >= 0).all() && (q.array() < c.grid.dims.array()).all() &&
                        a[c.grid.Index(q.x(), q.y(), q.z())];
    if (inside || d_te[s] <= c.containment_tolerance) {
      ++contained;
    }
    if (!inside) c.max_outside_distance = std::max(c.max_outside_distance, d_te[s]);
  }
  c.containment = truth_samples.points.empty()
                      ? 0.0
                      : static_cast<double>(contained) / truth_samples.points.size();
  return c;
}

std::string MeshComparisonToJson(const MeshComparison& c) {
  auto stats = [](const DistanceStats& s) {
    return nlohmann::json{{"mean", s.mean}, {"p95", s.p95}, {"max", s.max}};
  };
  nlohmann::json j;
  j["object_diagonal"] = c.object_diagonal;
  j["grid"] = {{"voxel_size", c.grid.voxel_size},
               {"dims", {c.grid.dims.x(), c.grid.dims.y(), c.grid.dims.z()}}};
  j["iou"] = c.iou;
  j["volume_estimate"] = c.volume_estimate;
  j["volume_truth"] = c.volume_truth;
  j["volume_intersection"] = c.volume_intersection;
  j["truth_volume_covered"] = c.truth_volume_covered;
  j["estimate_to_truth"] = stats(c.estimate_to_truth);
  j["truth_to_estimate"] = stats(c.truth_to_estimate);
  j["chamfer_mean"] = c.chamfer_mean;
  j["chamfer_mean_rel"] = c.chamfer_mean_rel;
  j["estimate_to_truth_p95_rel"] = c.estimate_to_truth_p95_rel;
  j["truth_to_estimate_p95_rel"] = c.truth_to_estimate_p95_rel;
  j["containment"] = c.containment;
  j["containment_tolerance"] = c.containment_tolerance;
  j["max_outside_distance"] = c.max_outside_distance;
  j["num_samples"] = c.num_samples;
  return j.dump(2);
}

std::string FormatMeshComparison(const MeshComparison& c) {
  std::string s;
  s += fmt::format("volumetric IoU        {:.4f}  (grid {}x{}x{}, voxel {:.6g})\n", c.iou,
                   c.grid.dims.x(), c.grid.dims.y(), c.grid.dims.z(), c.grid.voxel_size);
  s += fmt::format("volume estimate/truth {:.6g} / {:.6g}  (truth covered {:.4f})\n",
                   c.volume_estimate, c.volume_truth, c.truth_volume_covered);
  s += fmt::format("chamfer mean          {:.6g}  ({:.4f}% of the diagonal {:.6g})\n",
                   c.chamfer_mean, 100 * c.chamfer_mean_rel, c.object_diagonal);
  s += fmt::format("estimate -> truth     mean {:.6g}  p95 {:.6g} ({:.4f}%)  max {:.6g}\n",
                   c.estimate_to_truth.mean, c.estimate_to_truth.p95,
                   100 * c.estimate_to_truth_p95_rel, c.estimate_to_truth.max);
  s += fmt::format("truth -> estimate     mean {:.6g}  p95 {:.6g} ({:.4f}%)  max {:.6g}\n",
                   c.truth_to_estimate.mean, c.truth_to_estimate.p95,
                   100 * c.truth_to_estimate_p95_rel, c.truth_to_estimate.max);
  s += fmt::format("containment           {:.4f}%  (tolerance {:.6g}; worst outside {:.6g})\n",
                   100 * c.containment, c.containment_tolerance, c.max_outside_distance);
  return s;
}

std::string MeshTopologyToJson(const MeshTopology& t) {
  nlohmann::json j;
  j["vertices"] = t.num_vertices;
  j["faces"] = t.num_faces;
  j["edges"] = t.num_edges;
  j["boundary_edges"] = t.boundary_edges;
  j["non_manifold_edges"] = t.non_manifold_edges;
  j["misoriented_edges"] = t.misoriented_edges;
  j["non_manifold_vertices"] = t.non_manifold_vertices;
  j["duplicate_vertices"] = t.duplicate_vertices;
  j["degenerate_faces"] = t.degenerate_faces;
  j["components"] = t.num_components;
  j["euler_characteristic"] = t.euler_characteristic;
  j["area"] = t.area;
  j["signed_volume"] = t.signed_volume;
  j["watertight"] = t.IsWatertight();
  j["manifold"] = t.IsManifold();
  j["consistently_oriented"] = t.IsConsistentlyOriented();
  return j.dump(2);
}

}  // namespace mvr
