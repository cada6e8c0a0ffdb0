#include "mvr/sfm/view_graph_partition.h"

#include <algorithm>
#include <map>
#include <queue>
#include <set>

#include "mvr/core/error.h"

#ifdef MVR_WITH_METIS
#include <metis.h>
#endif

namespace mvr {

void ViewGraphPartitionOptions::Check() const {
  MVR_CHECK_OPTION(max_cluster_views >= 3, "sparse.partition_max_cluster_views", "must be >= 3");
  MVR_CHECK_OPTION(overlap_views >= 2, "sparse.partition_overlap_views",
                   "must be >= 2 (a similarity needs two shared camera centres)");
  MVR_CHECK_OPTION(min_num_inliers >= 1, "graph.min_num_inliers", "must be >= 1");
}

std::vector<image_t> ViewGraphPartition::Cluster::Images() const {
  std::vector<image_t> all = own;
  all.insert(all.end(), overlap.begin(), overlap.end());
  std::sort(all.begin(), all.end());
  return all;
}

bool BuiltWithMetis() {
#ifdef MVR_WITH_METIS
  return true;
#else
  return false;
#endif
}

namespace {

// The weighted graph on vertices 0..n-1; neighbours sorted by vertex (deterministic CSR).
struct WeightedGraph {
  std::vector<image_t> image_of_vertex;
  std::vector<std::vector<std::pair<int, int64_t>>> neighbors;  // (vertex, weight)
};

WeightedGraph BuildGraph(const std::vector<image_t>& images,
                         const std::vector<ImagePairMatches>& pairs, int min_num_inliers,
                         std::vector<image_t>* isolated) {
  const std::set<image_t> wanted(images.begin(), images.end());
  std::map<std::pair<image_t, image_t>, int64_t> weight;
  for (const ImagePairMatches& p : pairs) {
    if (p.geometry.config == TwoViewConfig::kDegenerate ||
        p.geometry.config == TwoViewConfig::kUndefined ||
        static_cast<int>(p.geometry.inlier_matches.size()) < min_num_inliers ||
        p.image_id1 == p.image_id2 || !wanted.count(p.image_id1) || !wanted.count(p.image_id2)) {
      continue;
    }
    const auto key = std::minmax(p.image_id1, p.image_id2);
    weight[{key.first, key.second}] += static_cast<int64_t>(p.geometry.inlier_matches.size());
  }
  std::set<image_t> connected;
  for (const auto& [key, w] : weight) {
    connected.insert(key.first);
    connected.insert(key.second);
  }
  WeightedGraph g;
  std::map<image_t, int> vertex_of_image;
  for (image_t id : wanted) {
    if (!connected.count(id)) {
      isolated->push_back(id);
      continue;
    }
    vertex_of_image[id] = static_cast<int>(g.image_of_vertex.size());
    g.image_of_vertex.push_back(id);
  }
  g.neighbors.resize(g.image_of_vertex.size());
  for (const auto& [key, w] : weight) {
    const int a = vertex_of_image.at(key.first), b = vertex_of_image.at(key.second);
    g.neighbors[a].emplace_back(b, w);
    g.neighbors[b].emplace_back(a, w);
  }
  for (auto& n : g.neighbors) std::sort(n.begin(), n.end());
  return g;
}

// Without METIS: vertices in breadth-first order from the first one (each component in turn,
// neighbours by decreasing weight), cut into num_parts consecutive runs. On the chains and
// rings of ordered captures that is close to a minimal cut; on denser graphs it is only a
// balanced one.
std::vector<int> PartitionBreadthFirst(const WeightedGraph& g, int num_parts) {
  const int n = static_cast<int>(g.image_of_vertex.size());
  std::vector<int> order;
  std::vector<char> seen(n, 0);
  for (int start = 0; start < n; ++start) {
    if (seen[start]) continue;
    std::queue<int> queue;
    queue.push(start);
    seen[start] = 1;
    while (!queue.empty()) {
      const int v = queue.front();
      queue.pop();
      order.push_back(v);
      auto nb = g.neighbors[v];
      std::stable_sort(nb.begin(), nb.end(),
                       [](const auto& a, const auto& b) { return a.second > b.second; });
      for (const auto& [u, w] : nb) {
        if (!seen[u]) {
          seen[u] = 1;
          queue.push(u);
        }
      }
    }
  }
  std::vector<int> part(n, 0);
  for (int k = 0; k < n; ++k) part[order[k]] = static_cast<int>(int64_t{k} * num_parts / n);
  return part;
}

// Whether every vertex can be reached from vertex 0.
bool IsConnected(const WeightedGraph& g) {
  const size_t n = g.image_of_vertex.size();
  if (n == 0) return true;
  std::vector<char> seen(n, 0);
  std::vector<int> stack{0};
  seen[0] = 1;
  size_t reached = 1;
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    for (const auto& [u, w] : g.neighbors[v]) {
      if (!seen[u]) {
        seen[u] = 1;
        ++reached;
        stack.push_back(u);
      }
    }
  }
  return reached == n;
}

#ifdef MVR_WITH_METIS
// METIS' k-way partition minimising the inlier matches cut, parts balanced in image count. On a
// connected graph the parts are contiguous (METIS_OPTION_CONTIG): a cluster is one piece of the
// graph, not two stretches of a scene (e.g. the two lanes of a street) that its mapper cannot
// join.
bool PartitionMetis(const WeightedGraph& g, int num_parts, uint64_t seed, std::vector<int>* part) {
  idx_t nvtxs = static_cast<idx_t>(g.image_of_vertex.size());
  idx_t ncon = 1;
  idx_t nparts = num_parts;
  std::vector<idx_t> xadj{0}, adjncy, adjwgt;
  for (const auto& nb : g.neighbors) {
    for (const auto& [u, w] : nb) {
      adjncy.push_back(u);
      // METIS' weights are idx_t (32 bits here): clamp, the cut only needs their order.
      adjwgt.push_back(static_cast<idx_t>(std::min<int64_t>(w, 1 << 24)));
    }
    xadj.push_back(static_cast<idx_t>(adjncy.size()));
  }
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED] = static_cast<idx_t>(seed & 0x7fffffff);
  options[METIS_OPTION_NUMBERING] = 0;
  // METIS refuses CONTIG on a graph of several components.
  options[METIS_OPTION_CONTIG] = IsConnected(g) ? 1 : 0;
  idx_t edgecut = 0;
  std::vector<idx_t> result(nvtxs, 0);
  const int status = METIS_PartGraphKway(&nvtxs, &ncon, xadj.data(), adjncy.data(), nullptr,
                                         nullptr, adjwgt.data(), &nparts, nullptr, nullptr, options,
                                         &edgecut, result.data());
  if (status != METIS_OK) return false;
  part->assign(result.begin(), result.end());
  return true;
}
#endif

// The images of cluster `from`'s own set that `to` takes in: grown from the boundary, each time
// the image most strongly connected (inlier matches) to `to`'s own images and those taken so far.
std::vector<int> GrowInto(const WeightedGraph& g, const std::vector<int>& part, int to, int from,
                          int count) {
  std::vector<int> taken;
  std::vector<char> in(g.image_of_vertex.size(), 0);
  for (size_t v = 0; v < part.size(); ++v) in[v] = part[v] == to;
  while (static_cast<int>(taken.size()) < count) {
    std::map<int, int64_t> score;
    for (size_t v = 0; v < part.size(); ++v) {
      if (!in[v]) continue;
      for (const auto& [u, w] : g.neighbors[v]) {
        if (part[u] == from && !in[u]) score[u] += w;
      }
    }
    if (score.empty()) break;
    int best = score.begin()->first;
    for (const auto& [u, s] : score) {
      if (s > score[best]) best = u;  // ties: the lower vertex (map order)
    }
    in[best] = 1;
    taken.push_back(best);
  }
  return taken;
}

}  // namespace

ViewGraphPartition PartitionViewGraph(const std::vector<image_t>& images,
                                      const std::vector<ImagePairMatches>& pairs,
                                      const ViewGraphPartitionOptions& options) {
  options.Check();
  ViewGraphPartition result;
  const WeightedGraph g = BuildGraph(images, pairs, options.min_num_inliers, &result.isolated);
  const int n = static_cast<int>(g.image_of_vertex.size());
  if (n == 0) return result;
  const int num_parts = (n + options.max_cluster_views - 1) / options.max_cluster_views;
  std::vector<int> part(n, 0);
  result.method = "single";
  if (num_parts > 1) {
#ifdef MVR_WITH_METIS
    result.method = PartitionMetis(g, num_parts, options.random_seed, &part) ? "metis" : "";
#endif
    if (result.method != "metis") {
      part = PartitionBreadthFirst(g, num_parts);
      result.method = "bfs";
    }
  }
  // Parts renumbered by their first vertex, empty ones dropped.
  std::map<int, int> renumber;
  for (int v = 0; v < n; ++v) renumber.emplace(part[v], static_cast<int>(renumber.size()));
  for (int& p : part) p = renumber.at(p);
  const int k = static_cast<int>(renumber.size());
  result.clusters.resize(k);
  for (int v = 0; v < n; ++v) {
    result.clusters[part[v]].own.push_back(g.image_of_vertex[v]);
    for (const auto& [u, w] : g.neighbors[v]) {
      if (u > v && part[u] != part[v]) result.edge_cut += w;
    }
  }
  // Neighbouring clusters: joined by at least one pair.
  std::set<std::pair<int, int>> adjacent;
  for (int v = 0; v < n; ++v) {
    for (const auto& [u, w] : g.neighbors[v]) {
      if (part[u] != part[v]) adjacent.insert({part[v], part[u]});
    }
  }
  for (const auto& [to, from] : adjacent) {
    for (int v : GrowInto(g, part, to, from, options.overlap_views)) {
      result.clusters[to].overlap.push_back(g.image_of_vertex[v]);
    }
  }
  for (auto& c : result.clusters) {
    std::sort(c.overlap.begin(), c.overlap.end());
    c.overlap.erase(std::unique(c.overlap.begin(), c.overlap.end()), c.overlap.end());
  }
  return result;
}

}  // namespace mvr
