#include "mvr/hull/marching_cubes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>

#include "hull_grid.h"
#include "mvr/core/error.h"
#include "mvr/core/parallel.h"

namespace mvr {
namespace {

// ---------------------------------------------------------------------------------------------
// The case table. Cube corner k sits at (k & 1, (k >> 1) & 1, (k >> 2) & 1). Edge e runs along
// axis e / 4 from corner kEdgeCorner[e] to kEdgeCorner[e] + (1 << axis).

struct CaseTable {
  std::array<std::array<int8_t, 3>, 12> edge_corner_offset;  // offset of the edge's first corner
  std::array<int, 12> edge_axis;
  std::array<int, 12> edge_first_corner;
  // Triangles of each of the 256 sign patterns (bit k set: corner k inside), as edge triples.
  std::array<std::vector<std::array<int8_t, 3>>, 256> triangles;
};

Eigen::Vector3d CornerPos(int k) {
  return Eigen::Vector3d(k & 1, (k >> 1) & 1, (k >> 2) & 1);
}

CaseTable BuildCaseTable() {
  CaseTable t;
  // The two axes other than a, in increasing order.
  auto others = [](int a, int* a1, int* a2) {
    *a1 = a == 0 ? 1 : 0;
    *a2 = a == 2 ? 1 : 2;
  };
  std::array<std::array<int, 2>, 12> edge_corners;
  for (int e = 0; e < 12; ++e) {
    const int axis = e / 4, r = e % 4;
    int a1, a2;
    others(axis, &a1, &a2);
    const int c0 = ((r & 1) << a1) | ((r >> 1) << a2);
    edge_corners[e] = {c0, c0 | (1 << axis)};
    t.edge_axis[e] = axis;
    t.edge_first_corner[e] = c0;
    for (int d = 0; d < 3; ++d) t.edge_corner_offset[e][d] = static_cast<int8_t>((c0 >> d) & 1);
  }
  auto edge_between = [&](int a, int b) {
    for (int e = 0; e < 12; ++e) {
      if ((edge_corners[e][0] == a && edge_corners[e][1] == b) ||
          (edge_corners[e][0] == b && edge_corners[e][1] == a))
        return e;
    }
    MVR_CHECK(false);
    return -1;
  };
  // Faces of an edge: (axis, side) for the two axes the edge does not run along, as a bit mask
  // over the 6 faces 2 * axis + side.
  std::array<int, 12> edge_faces;
  for (int e = 0; e < 12; ++e) {
    edge_faces[e] = 0;
    for (int d = 0; d < 3; ++d) {
      if (d == t.edge_axis[e]) continue;
      edge_faces[e] |= 1 << (2 * d + ((edge_corners[e][0] >> d) & 1));
    }
  }
  auto midpoint = [&](int e) -> Eigen::Vector3d {
    return 0.5 * (CornerPos(edge_corners[e][0]) + CornerPos(edge_corners[e][1]));
  };
  struct Face {
    std::array<int, 4> corners;  // cyclic
    Eigen::Vector3d normal;      // outward
  };
  std::vector<Face> faces;
  for (int axis = 0; axis < 3; ++axis) {
    int a1, a2;
    others(axis, &a1, &a2);
    for (int side = 0; side < 2; ++side) {
      Face f;
      const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int i = 0; i < 4; ++i)
        f.corners[i] = (side << axis) | (uv[i][0] << a1) | (uv[i][1] << a2);
      f.normal = Eigen::Vector3d::Zero();
      f.normal[axis] = side ? 1.0 : -1.0;
      faces.push_back(f);
    }
  }

  for (int config = 0; config < 256; ++config) {
    auto inside = [&](int k) { return (config >> k) & 1; };
    // Oriented segments on the faces: the inside lies to the left of (Q - P) x n.
    std::array<int, 12> next;
    next.fill(-1);
    for (const Face& f : faces) {
      std::array<int, 4> fe;
      for (int i = 0; i < 4; ++i) fe[i] = edge_between(f.corners[i], f.corners[(i + 1) % 4]);
      std::vector<int> crossed;
      for (int i = 0; i < 4; ++i)
        if (inside(f.corners[i]) != inside(f.corners[(i + 1) % 4])) crossed.push_back(i);
      std::vector<std::pair<int, int>> segments;
      if (crossed.size() == 2) {
        segments.emplace_back(fe[crossed[0]], fe[crossed[1]]);
      } else if (crossed.size() == 4) {
        // Alternating signs: join the inside corners, i.e. cut off each outside corner.
        for (int i = 0; i < 4; ++i)
          if (!inside(f.corners[i])) segments.emplace_back(fe[(i + 3) % 4], fe[i]);
      }
      if (segments.empty()) continue;
      Eigen::Vector3d ref = Eigen::Vector3d::Zero();
      int n_in = 0;
      for (int c : f.corners) {
        if (inside(c)) {
          ref += CornerPos(c);
          ++n_in;
        }
      }
      ref /= n_in;
      for (auto [e1, e2] : segments) {
        const Eigen::Vector3d P = midpoint(e1), Q = midpoint(e2);
        if ((Q - P).cross(f.normal).dot(ref - P) < 0) std::swap(e1, e2);
        MVR_CHECK(next[e1] == -1);
        next[e1] = e2;
      }
    }
    std::array<bool, 12> used{};
    std::vector<std::vector<int>> loops;
    for (int start = 0; start < 12; ++start) {
      if (next[start] < 0 || used[start]) continue;
      std::vector<int> loop;
      for (int e = start; !used[e]; e = next[e]) {
        used[e] = true;
        loop.push_back(e);
        MVR_CHECK(next[e] >= 0);
      }
      loops.push_back(loop);
    }
    // Two inside corners at the ends of a body diagonal are the only inside corners that no face
    // connects: join them through the cube by a tube (the same "inside connected" rule as on the
    // faces), so that an inside sample linked to the others only diagonally does not become a
    // bubble of its own. The tube joins the two loops with opposite traversal, so every loop
    // segment keeps its direction; its edges join cube edges that share no face.
    const bool diagonal_pair = __builtin_popcount(config) == 2 && loops.size() == 2 && [&] {
      int a = -1, b = -1;
      for (int k = 0; k < 8; ++k)
        if (inside(k)) (a < 0 ? a : b) = k;
      return (a ^ b) == 7;
    }();
    if (diagonal_pair) {
      const std::vector<int>& A = loops[0];
      std::vector<int> Bp(loops[1].rbegin(), loops[1].rend());  // B reversed
      MVR_CHECK(A.size() == 3 && Bp.size() == 3);
      int best_shift = 0;
      double best_length = std::numeric_limits<double>::max();
      for (int shift = 0; shift < 3; ++shift) {
        double length = 0;
        for (int i = 0; i < 3; ++i)
          length += (midpoint(A[i]) - midpoint(Bp[(i + shift) % 3])).norm();
        if (length < best_length) {
          best_length = length;
          best_shift = shift;
        }
      }
      auto b = [&](int i) { return static_cast<int8_t>(Bp[(i + best_shift) % 3]); };
      for (int i = 0; i < 3; ++i) {
        const int8_t a0 = static_cast<int8_t>(A[i]), a1 = static_cast<int8_t>(A[(i + 1) % 3]);
        MVR_CHECK(!(edge_faces[A[(i + 1) % 3]] & edge_faces[b(i)]));
        t.triangles[config].push_back({a0, a1, b(i)});
        t.triangles[config].push_back({a1, b(i + 1), b(i)});
      }
      continue;
    }
    // Loops, triangulated by ear clipping with "safe" diagonals only (between edges that share
    // no cube face), trying the best-shaped ear first and backtracking if stuck.
    for (const std::vector<int>& loop : loops) {
      std::vector<std::array<int8_t, 3>> tris;
      std::function<bool(std::vector<int>)> clip = [&](std::vector<int> poly) -> bool {
        const size_t n = poly.size();
        if (n == 3) {
          tris.push_back({static_cast<int8_t>(poly[0]), static_cast<int8_t>(poly[1]),
                          static_cast<int8_t>(poly[2])});
          return true;
        }
        std::vector<std::pair<double, size_t>> ears;
        for (size_t i = 0; i < n; ++i) {
          const int a = poly[(i + n - 1) % n], b = poly[i], c = poly[(i + 1) % n];
          if (edge_faces[a] & edge_faces[c]) continue;
          const Eigen::Vector3d A = midpoint(a), Bv = midpoint(b), C = midpoint(c);
          auto angle = [](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
            return std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0));
          };
          const double q =
              std::min({angle(Bv - A, C - A), angle(A - Bv, C - Bv), angle(A - C, Bv - C)});
          ears.emplace_back(-q, i);
        }
        std::sort(ears.begin(), ears.end());
        for (const auto& [q, i] : ears) {
          const size_t mark = tris.size();
          tris.push_back({static_cast<int8_t>(poly[(i + n - 1) % n]), static_cast<int8_t>(poly[i]),
                          static_cast<int8_t>(poly[(i + 1) % n])});
          std::vector<int> rest = poly;
          rest.erase(rest.begin() + i);
          if (clip(rest)) return true;
          tris.resize(mark);
        }
        return false;
      };
      MVR_CHECK_MSG(clip(loop), "marching cubes table: no safe triangulation");
      for (const auto& tri : tris) t.triangles[config].push_back(tri);
    }
  }
  return t;
}

const CaseTable& Table() {
  static const CaseTable table = BuildCaseTable();
  return table;
}

// ---------------------------------------------------------------------------------------------
// Block-parallel extraction. Samples s(i, j, k) for i in [0, n); cube c (corners c + {0,1}^3)
// for c in [-1, n - 1]^3 belongs to the block of kB^3 holding c + 1. Cube c owns the vertices on
// its three edges leaving corner c, so every vertex is made once, by the block of its cube.

constexpr int kB = VisualHull::Impl::kBlock;

struct ActiveBlock {
  Eigen::Vector3i block;
  bool all_cubes;  // false: only the cubes reaching into the blocks below (c + 1 on a min face)
};

struct BlockMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<int32_t> edge_vertex;                // kB^3 * 3 local vertex ids, -1 none
  std::vector<std::pair<int32_t, uint8_t>> cubes;  // local cube index, sign pattern
  std::vector<Eigen::Vector3i> faces;
};

// gather(first, out) writes the samples first + (x, y, z), x, y, z in [0, kB], to
// out[(z * (kB + 1) + y) * (kB + 1) + x] (samples beyond the grid: a negative value).
template <typename Gather>
PlyData ExtractSurface(const Gather& gather, const Eigen::Vector3i& n,
                       const Eigen::Vector3i& num_blocks, const std::vector<ActiveBlock>& active,
                       const Eigen::Vector3d& origin, double spacing,
                       const SurfaceOptions& options) {
  const CaseTable& table = Table();
  const int threads = options.num_threads;
  std::vector<BlockMesh> meshes(active.size());
  std::vector<int32_t> slot(static_cast<size_t>(num_blocks.x()) * num_blocks.y() * num_blocks.z(),
                            -1);
  auto block_index = [&](const Eigen::Vector3i& b) {
    return (static_cast<size_t>(b.z()) * num_blocks.y() + b.y()) * num_blocks.x() + b.x();
  };
  for (size_t a = 0; a < active.size(); ++a)
    slot[block_index(active[a].block)] = static_cast<int32_t>(a);
  auto local_cube = [](int x, int y, int z) { return (z * kB + y) * kB + x; };

  // Pass 1: sign patterns and the vertices each block owns.
  ParallelFor(
      0, static_cast<int64_t>(active.size()),
      [&](int64_t a) {
        const ActiveBlock& ab = active[a];
        BlockMesh& m = meshes[a];
        const Eigen::Vector3i base = ab.block * kB;  // c + 1 of the block's first cube
        constexpr int G = kB + 1;
        float samples[G * G * G];
        gather(base - Eigen::Vector3i::Ones(), samples);
        int positive = 0;
        for (int i = 0; i < G * G * G; ++i) positive += samples[i] > 0;
        if (positive == 0 || positive == G * G * G) return;  // no crossing in this block
        auto visit = [&](int x, int y, int z) {
          const int ci = base.x() + x - 1, cj = base.y() + y - 1, ck = base.z() + z - 1;
          if (ci >= n.x() || cj >= n.y() || ck >= n.z()) return;
          float v[8];
          int config = 0;
          const float* s0 = samples + (z * G + y) * G + x;
          for (int k = 0; k < 8; ++k) {
            v[k] = s0[((k >> 2) & 1) * G * G + ((k >> 1) & 1) * G + (k & 1)];
            config |= (v[k] > 0) << k;
          }
          if (config == 0 || config == 255) return;
          const int lc = local_cube(x, y, z);
          m.cubes.emplace_back(lc, static_cast<uint8_t>(config));
          if (m.edge_vertex.empty()) m.edge_vertex.assign(kB * kB * kB * 3, -1);
          for (int axis = 0; axis < 3; ++axis) {
            const int other = 1 << axis;
            if ((v[0] > 0) == (v[other] > 0)) continue;
            double t = v[0] / (v[0] - v[other]);
            t = std::clamp(t, 1e-3, 1.0 - 1e-3);
            Eigen::Vector3d p(ci, cj, ck);
            p[axis] += t;
            m.edge_vertex[lc * 3 + axis] = static_cast<int32_t>(m.vertices.size());
            m.vertices.push_back((origin + spacing * p).cast<float>());
          }
        };
        if (ab.all_cubes) {
          for (int z = 0; z < kB; ++z)
            for (int y = 0; y < kB; ++y)
              for (int x = 0; x < kB; ++x) visit(x, y, z);
        } else {
          for (int z = 0; z < kB; ++z)
            for (int y = 0; y < kB; ++y)
              for (int x = 0; x < kB; ++x)
                if (x == 0 || y == 0 || z == 0) visit(x, y, z);
        }
      },
      threads);

  std::vector<int64_t> vertex_offset(active.size() + 1, 0);
  for (size_t a = 0; a < active.size(); ++a)
    vertex_offset[a + 1] = vertex_offset[a] + static_cast<int64_t>(meshes[a].vertices.size());
  MVR_CHECK_MSG(vertex_offset.back() < std::numeric_limits<int32_t>::max(),
                "marching cubes: too many vertices for 32-bit indices");

  // Pass 2: triangles, with vertex ids looked up in the owning blocks.
  ParallelFor(
      0, static_cast<int64_t>(active.size()),
      [&](int64_t a) {
        BlockMesh& m = meshes[a];
        const Eigen::Vector3i base = active[a].block * kB;
        for (const auto& [lc, config] : m.cubes) {
          const int x = lc % kB, y = (lc / kB) % kB, z = lc / (kB * kB);
          const Eigen::Vector3i c(base.x() + x - 1, base.y() + y - 1, base.z() + z - 1);
          for (const auto& tri : table.triangles[config]) {
            Eigen::Vector3i face;
            for (int corner = 0; corner < 3; ++corner) {
              const int e = tri[corner];
              const Eigen::Vector3i owner = c + Eigen::Vector3i(table.edge_corner_offset[e][0],
                                                                table.edge_corner_offset[e][1],
                                                                table.edge_corner_offset[e][2]);
              const Eigen::Vector3i q = owner + Eigen::Vector3i::Ones();  // its "c + 1"
              const Eigen::Vector3i ob(q.x() / kB, q.y() / kB, q.z() / kB);
              const int32_t s = slot[block_index(ob)];
              MVR_CHECK(s >= 0);
              const BlockMesh& om = meshes[s];
              MVR_CHECK(!om.edge_vertex.empty());
              const int olc =
                  local_cube(q.x() - ob.x() * kB, q.y() - ob.y() * kB, q.z() - ob.z() * kB);
              const int32_t lv = om.edge_vertex[olc * 3 + table.edge_axis[e]];
              MVR_CHECK(lv >= 0);
              face[corner] = static_cast<int>(vertex_offset[s] + lv);
            }
            m.faces.push_back(face);
          }
        }
      },
      threads);

  PlyData mesh;
  mesh.vertices.resize(vertex_offset.back());
  size_t num_faces = 0;
  for (const auto& m : meshes) num_faces += m.faces.size();
  mesh.faces.reserve(num_faces);
  for (size_t a = 0; a < active.size(); ++a) {
    std::copy(meshes[a].vertices.begin(), meshes[a].vertices.end(),
              mesh.vertices.begin() + vertex_offset[a]);
    mesh.faces.insert(mesh.faces.end(), meshes[a].faces.begin(), meshes[a].faces.end());
  }
  if (options.compute_normals && !mesh.faces.empty()) {
    // Area-weighted face normals, summed at the vertices (face normals in parallel).
    std::vector<Eigen::Vector3f> face_normals(mesh.faces.size());
    ParallelForRange(
        0, static_cast<int64_t>(mesh.faces.size()), 1 << 14,
        [&](int64_t b, int64_t e) {
          for (int64_t i = b; i < e; ++i) {
            const auto& f = mesh.faces[i];
            const Eigen::Vector3f A = mesh.vertices[f[0]];
            face_normals[i] = (mesh.vertices[f[1]] - A).cross(mesh.vertices[f[2]] - A);
          }
        },
        threads);
    std::vector<Eigen::Vector3f> normals(mesh.vertices.size(), Eigen::Vector3f::Zero());
    for (size_t i = 0; i < mesh.faces.size(); ++i)
      for (int c = 0; c < 3; ++c) normals[mesh.faces[i][c]] += face_normals[i];
    ParallelForRange(
        0, static_cast<int64_t>(normals.size()), 1 << 14,
        [&](int64_t b, int64_t e) {
          for (int64_t i = b; i < e; ++i) {
            const float len = normals[i].norm();
            normals[i] = len > 0 ? Eigen::Vector3f(normals[i] / len) : Eigen::Vector3f::UnitZ();
          }
        },
        threads);
    mesh.normals = std::move(normals);
  }
  return mesh;
}

}  // namespace

PlyData ExtractHullSurface(const VisualHull& hull, const SurfaceOptions& options) {
  options.Check();
  if (hull.IsEmpty()) return PlyData();
  const VisualHull::Impl& g = hull.impl();
  const Eigen::Vector3i nb = g.num_blocks;
  // Kind of each block: 0 uniform empty, 1 uniform full, 2 anything else (mixed or with a field).
  auto kind = [&](int bx, int by, int bz) -> int {
    if (!g.BlockInRange(bx, by, bz)) return 0;
    const size_t b = g.BlockIndex(bx, by, bz);
    if (g.block_field[b] >= 0 || g.block_state[b] >= 0) return 2;
    return g.block_state[b] == VisualHull::Impl::kUniformFull ? 1 : 0;
  };
  std::vector<ActiveBlock> active;
  for (int bz = 0; bz < nb.z(); ++bz) {
    for (int by = 0; by < nb.y(); ++by) {
      for (int bx = 0; bx < nb.x(); ++bx) {
        const int k = kind(bx, by, bz);
        if (k == 2) {
          active.push_back({Eigen::Vector3i(bx, by, bz), true});
          continue;
        }
        bool differs = false;
        for (int d = 1; d < 8 && !differs; ++d)
          differs = kind(bx - (d & 1), by - ((d >> 1) & 1), bz - ((d >> 2) & 1)) != k;
        if (differs) active.push_back({Eigen::Vector3i(bx, by, bz), false});
      }
    }
  }
  // Samples of the 2x2x2 blocks around a block corner, copied block by block.
  auto gather = [&g](const Eigen::Vector3i& first, float* out) {
    using Impl = VisualHull::Impl;
    constexpr int G = kB + 1;
    const Eigen::Vector3i b_lo(first.x() >= 0 ? first.x() / kB : -1,
                               first.y() >= 0 ? first.y() / kB : -1,
                               first.z() >= 0 ? first.z() / kB : -1);
    for (int d = 0; d < 8; ++d) {
      const Eigen::Vector3i b = b_lo + Eigen::Vector3i(d & 1, (d >> 1) & 1, (d >> 2) & 1);
      // Range of local sample indices [lo, hi) in this block.
      int lo[3], hi[3];
      bool empty_range = false;
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::max(0, b[a] * kB - first[a]);
        hi[a] = std::min(G, (b[a] + 1) * kB - first[a]);
        empty_range |= lo[a] >= hi[a];
      }
      if (empty_range) continue;
      const float* field = nullptr;
      const uint8_t* states = nullptr;
      float uniform = -g.truncation;
      if (g.BlockInRange(b.x(), b.y(), b.z())) {
        const size_t bi = g.BlockIndex(b.x(), b.y(), b.z());
        if (g.block_field[bi] >= 0) {
          field = g.fields[g.block_field[bi]].data();
        } else if (g.block_state[bi] >= 0) {
          states = g.mixed[g.block_state[bi]].data();
        } else if (g.block_state[bi] == Impl::kUniformFull) {
          uniform = g.truncation;
        }
      }
      for (int z = lo[2]; z < hi[2]; ++z)
        for (int y = lo[1]; y < hi[1]; ++y)
          for (int x = lo[0]; x < hi[0]; ++x) {
            const int li = Impl::LocalIndex(first.x() + x - b.x() * kB, first.y() + y - b.y() * kB,
                                            first.z() + z - b.z() * kB);
            float v = uniform;
            if (field) {
              v = field[li];
            } else if (states) {
              v = states[li] == static_cast<uint8_t>(VisualHull::State::kEmpty) ? -g.truncation
                                                                                : g.truncation;
            }
            out[(z * G + y) * G + x] = v;
          }
    }
  };
  const Eigen::Vector3d origin = g.origin + Eigen::Vector3d::Constant(0.5 * g.voxel_size);
  return ExtractSurface(gather, g.dims, nb, active, origin, g.voxel_size, options);
}

PlyData MarchingCubes(const std::vector<float>& values, const Eigen::Vector3i& dims,
                      const Eigen::Vector3d& origin, double spacing,
                      const SurfaceOptions& options) {
  options.Check();
  MVR_CHECK((dims.array() >= 1).all());
  MVR_CHECK(values.size() == static_cast<size_t>(dims.x()) * dims.y() * dims.z());
  const Eigen::Vector3i nb(dims.x() / kB + 1, dims.y() / kB + 1, dims.z() / kB + 1);
  std::vector<ActiveBlock> active;
  for (int bz = 0; bz < nb.z(); ++bz)
    for (int by = 0; by < nb.y(); ++by)
      for (int bx = 0; bx < nb.x(); ++bx) active.push_back({Eigen::Vector3i(bx, by, bz), true});
  auto gather = [&](const Eigen::Vector3i& first, float* out) {
    constexpr int G = kB + 1;
    for (int z = 0; z < G; ++z)
      for (int y = 0; y < G; ++y)
        for (int x = 0; x < G; ++x) {
          const int i = first.x() + x, j = first.y() + y, k = first.z() + z;
          const bool in =
              i >= 0 && j >= 0 && k >= 0 && i < dims.x() && j < dims.y() && k < dims.z();
          out[(z * G + y) * G + x] =
              in ? values[(static_cast<size_t>(k) * dims.y() + j) * dims.x() + i] : -1.0f;
        }
  };
  return ExtractSurface(gather, dims, nb, active, origin, spacing, options);
}

}  // namespace mvr
