#include "mvr/hull/visual_hull.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "carving_view.h"
#include "hull_grid.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"

namespace mvr {

using hull_internal::CarvingView;
using Impl = VisualHull::Impl;
using State = VisualHull::State;

void VisualHullOptions::Check() const {
  MVR_CHECK_OPTION(resolution >= 1 && resolution <= 4096, "resolution", "must be in [1, 4096]");
  MVR_CHECK_OPTION(bounding_box_padding >= 0, "bounding_box_padding", "must be >= 0");
  MVR_CHECK_OPTION(
      !use_bounding_box || (!bounding_box.isEmpty() && (bounding_box.sizes().array() > 0).all() &&
                            bounding_box.sizes().allFinite()),
      "bounding_box", "must have a positive, finite size on every axis");
}

VisualHull::VisualHull() : impl_(std::make_unique<Impl>()) {}
VisualHull::~VisualHull() = default;
VisualHull::VisualHull(VisualHull&&) noexcept = default;
VisualHull& VisualHull::operator=(VisualHull&&) noexcept = default;
bool VisualHull::IsEmpty() const {
  return impl_->empty;
}
const Eigen::Vector3d& VisualHull::origin() const {
  return impl_->origin;
}
double VisualHull::voxel_size() const {
  return impl_->voxel_size;
}
const Eigen::Vector3i& VisualHull::dims() const {
  return impl_->dims;
}
VisualHull::State VisualHull::VoxelState(int i, int j, int k) const {
  return impl_->empty ? State::kEmpty : impl_->StateAt(i, j, k);
}
float VisualHull::Field(int i, int j, int k) const {
  return impl_->empty ? -impl_->truncation : impl_->FieldAt(i, j, k);
}
float VisualHull::truncation() const {
  return impl_->truncation;
}
bool VisualHull::Contains(const Eigen::Vector3d& point) const {
  if (impl_->empty) return false;
  const Eigen::Vector3d g = (point - impl_->origin) / impl_->voxel_size;
  if (!(g.array() >= 0).all()) return false;
  const Eigen::Vector3i v = g.array().floor().cast<int>();
  return impl_->FieldAt(v.x(), v.y(), v.z()) > 0;
}

namespace {

enum class Verdict : uint8_t { kEmpty, kFull, kSplit };
enum class ViewVerdict : uint8_t { kOutside, kInside, kAmbiguous };

// What one view says about the cube [c, c + s]^3 (world coordinates).
ViewVerdict TestView(const CarvingView& v, const Eigen::Vector3d& c, double s) {
  const double* P = v.P;
  const double bx = P[0] * c.x() + P[1] * c.y() + P[2] * c.z() + P[3];
  const double by = P[4] * c.x() + P[5] * c.y() + P[6] * c.z() + P[7];
  const double bw = P[8] * c.x() + P[9] * c.y() + P[10] * c.z() + P[11];
  double xmin = std::numeric_limits<double>::max(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (int k = 0; k < 8; ++k) {
    const double a = (k & 1) ? s : 0.0, b = (k & 2) ? s : 0.0, d = (k & 4) ? s : 0.0;
    const double w = bw + P[8] * a + P[9] * b + P[10] * d;
    if (!(w > 1e-12)) return ViewVerdict::kAmbiguous;  // behind or at the camera
    const double iw = 1.0 / w;
    const double x = (bx + P[0] * a + P[1] * b + P[2] * d) * iw;
    const double y = (by + P[4] * a + P[5] * b + P[6] * d) * iw;
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    ymin = std::min(ymin, y);
    ymax = std::max(ymax, y);
  }
  // Pixels touched by the footprint's bounding box (pixel i covers [i, i + 1)).
  constexpr double kLimit = 1e9;
  const int64_t ix0 = static_cast<int64_t>(std::floor(std::max(xmin, -kLimit)));
  const int64_t ix1 = static_cast<int64_t>(std::floor(std::min(xmax, kLimit)));
  const int64_t iy0 = static_cast<int64_t>(std::floor(std::max(ymin, -kLimit)));
  const int64_t iy1 = static_cast<int64_t>(std::floor(std::min(ymax, kLimit)));
  const int64_t area = (ix1 - ix0 + 1) * (iy1 - iy0 + 1);
  const int64_t cx0 = std::max<int64_t>(ix0, 0), cx1 = std::min<int64_t>(ix1, v.width - 1);
  const int64_t cy0 = std::max<int64_t>(iy0, 0), cy1 = std::min<int64_t>(iy1, v.height - 1);
  int64_t area_in = 0, background = 0;
  if (cx0 <= cx1 && cy0 <= cy1) {
    area_in = (cx1 - cx0 + 1) * (cy1 - cy0 + 1);
    background = v.BackgroundCount(static_cast<int>(cx0), static_cast<int>(cy0),
                                   static_cast<int>(cx1), static_cast<int>(cy1));
  }
  if (v.outside_image == OutsideImage::kBackground) background += area - area_in;
  if (background == area) return ViewVerdict::kOutside;
  if (background == 0) return ViewVerdict::kInside;
  return ViewVerdict::kAmbiguous;
}

// The verdict of all views; *hint is the view tried first (the last one that emptied a cell).
Verdict TestCell(const std::vector<CarvingView>& views, const Eigen::Vector3d& c, double s,
                 int* hint) {
  const int n = static_cast<int>(views.size());
  bool ambiguous = false;
  for (int t = 0; t < n; ++t) {
    const int vi = (*hint + t) % n;
    const ViewVerdict r = TestView(views[vi], c, s);
    if (r == ViewVerdict::kOutside) {
      *hint = vi;
      return Verdict::kEmpty;
    }
    ambiguous |= r == ViewVerdict::kAmbiguous;
  }
  return ambiguous ? Verdict::kSplit : Verdict::kFull;
}

// The signed field at a world point: min over the views of the silhouette's signed distance
// scaled to world units at the point's depth, clamped to [-trunc, trunc]. Returns -trunc as soon
// as one view puts the point that far outside.
float EvaluateField(const std::vector<CarvingView>& views, const Eigen::Vector3d& X, float trunc,
                    int* hint) {
  const int n = static_cast<int>(views.size());
  double f = std::numeric_limits<double>::infinity();
  for (int t = 0; t < n; ++t) {
    const int vi = (*hint + t) % n;
    const CarvingView& v = views[vi];
    const double* P = v.P;
    const double w = P[8] * X.x() + P[9] * X.y() + P[10] * X.z() + P[11];
    if (!(w > 1e-12)) continue;
    const double x = (P[0] * X.x() + P[1] * X.y() + P[2] * X.z() + P[3]) / w;
    const double y = (P[4] * X.x() + P[5] * X.y() + P[6] * X.z() + P[7]) / w;
    if (!(x >= 0 && y >= 0 && x < v.width && y < v.height)) {
      if (v.outside_image == OutsideImage::kBackground) {
        *hint = vi;
        return -trunc;
      }
      continue;
    }
    const double d = v.SignedDistanceAt(x, y) * w / v.focal;
    if (d < f) {
      f = d;
      if (f <= -trunc) {
        *hint = vi;
        return -trunc;
      }
    }
  }
  if (!(f < trunc)) return trunc;
  return static_cast<float>(f);
}

struct Cell {
  int x, y, z, size;  // voxel units
};

struct LevelCounts {
  std::vector<CarveLevelStats> levels;
  void Merge(const LevelCounts& o) {
    for (size_t l = 0; l < levels.size(); ++l) {
      levels[l].tested += o.levels[l].tested;
      levels[l].empty += o.levels[l].empty;
      levels[l].full += o.levels[l].full;
      levels[l].split += o.levels[l].split;
    }
  }
};

// Octree descent inside one block, writing voxel states into `states` (block-local).
struct BlockCarver {
  const std::vector<CarvingView>& views;
  const Impl& grid;
  int top_level;  // index in the level list of cells of kBlock voxels
  LevelCounts* counts;
  int hint = 0;

  Eigen::Vector3d Corner(const Cell& c) const {
    return grid.origin + grid.voxel_size * Eigen::Vector3d(c.x, c.y, c.z);
  }
  bool Inside(const Cell& c) const {
    return c.x + c.size <= grid.dims.x() && c.y + c.size <= grid.dims.y() &&
           c.z + c.size <= grid.dims.z();
  }
  bool Outside(const Cell& c) const {
    return c.x >= grid.dims.x() || c.y >= grid.dims.y() || c.z >= grid.dims.z();
  }

  Verdict Test(const Cell& c, int level) {
    CarveLevelStats& st = counts->levels[level];
    ++st.tested;
    Verdict v = TestCell(views, Corner(c), grid.voxel_size * c.size, &hint);
    if (v == Verdict::kFull && !Inside(c)) v = Verdict::kSplit;  // reaches beyond the grid
    if (v == Verdict::kEmpty) ++st.empty;
    if (v == Verdict::kFull) ++st.full;
    if (v == Verdict::kSplit) ++st.split;
    return v;
  }

  void Fill(const Cell& c, const Cell& block, uint8_t value, std::vector<uint8_t>* states) {
    for (int z = c.z; z < c.z + c.size; ++z)
      for (int y = c.y; y < c.y + c.size; ++y)
        for (int x = c.x; x < c.x + c.size; ++x)
          (*states)[Impl::LocalIndex(x - block.x, y - block.y, z - block.z)] = value;
  }

  // The cell has been split: visits its children.
  void Descend(const Cell& c, int level, const Cell& block, std::vector<uint8_t>* states) {
    const int h = c.size / 2;
    for (int k = 0; k < 8; ++k) {
      const Cell child{c.x + ((k & 1) ? h : 0), c.y + ((k & 2) ? h : 0), c.z + ((k & 4) ? h : 0),
                       h};
      if (Outside(child)) continue;  // stays EMPTY
      const Verdict v = Test(child, level + 1);
      if (v == Verdict::kEmpty) continue;
      if (v == Verdict::kFull) {
        Fill(child, block, static_cast<uint8_t>(State::kFull), states);
      } else if (h == 1) {
        (*states)[Impl::LocalIndex(child.x - block.x, child.y - block.y, child.z - block.z)] =
            static_cast<uint8_t>(State::kSurface);
      } else {
        Descend(child, level + 1, block, states);
      }
    }
  }
};

}  // namespace

VisualHull CarveVisualHull(const std::vector<HullView>& views, const VisualHullOptions& options,
                           VisualHullReport* report_out) {
  options.Check();
  VisualHullReport local_report;
  VisualHullReport& report = report_out ? *report_out : local_report;
  report = VisualHullReport();
  report.num_views = views.size();
  VisualHull hull;
  Impl& g = hull.impl();
  auto warn = [&](const std::string& message) {
    LogWarning("visual hull: {}", message);
    report.warnings.push_back(message);
  };
  if (views.empty()) {
    warn("no views: the hull is empty");
    return hull;
  }
  const int threads = options.num_threads;

  // --- views ---------------------------------------------------------------------------------
  Timer timer;
  std::vector<CarvingView> cviews(views.size());
  ParallelFor(
      0, static_cast<int64_t>(views.size()),
      [&](int64_t i) {
        cviews[i] = hull_internal::PrepareCarvingView(views[i], options.outside_image);
      },
      threads);
  report.time_prepare_s = timer.ElapsedSeconds();
  for (const CarvingView& v : cviews) {
    if (v.num_object_pixels == 0) {
      warn("the silhouette of " + v.name + " is empty: the hull is empty");
      return hull;
    }
  }

  // --- bounding box --------------------------------------------------------------------------
  timer.Restart();
  Eigen::AlignedBox3d box = options.bounding_box;
  if (!options.use_bounding_box) {
    bool bounded = false;
    if (!hull_internal::SilhouetteBoundingBox(cviews, &box, &bounded)) {
      warn("the silhouette cones do not intersect: the hull is empty");
      return hull;
    }
    if (!bounded) {
      warn(
          "the silhouette cones do not bound the object (too few or too similar views); carving "
          "a box of 100 times the camera spread");
    }
    box.min().array() -= options.bounding_box_padding * box.sizes().maxCoeff();
    box.max().array() += options.bounding_box_padding * box.sizes().maxCoeff();
    report.bounding_box_from_silhouettes = true;
  }
  report.time_bounding_box_s = timer.ElapsedSeconds();
  report.bounding_box = box;

  // --- grid ----------------------------------------------------------------------------------
  constexpr int B = Impl::kBlock;
  const double h = box.sizes().maxCoeff() / options.resolution;
  g.origin = box.min();
  g.voxel_size = h;
  for (int a = 0; a < 3; ++a) {
    g.dims[a] = std::max(1, static_cast<int>(std::ceil(box.sizes()[a] / h - 1e-9)));
    g.num_blocks[a] = g.dims[a] / B + 1;
  }
  g.truncation = static_cast<float>(2.0 * h);
  report.voxel_size = h;
  report.dims = g.dims;
  const size_t num_blocks_total =
      static_cast<size_t>(g.num_blocks.x()) * g.num_blocks.y() * g.num_blocks.z();
  g.block_state.assign(num_blocks_total, Impl::kUniformEmpty);

  // Levels: cell sizes S, S/2, ..., 1 with S = B * 2^m the smallest that covers all blocks.
  int S = B;
  while (S < g.num_blocks.maxCoeff() * B) S *= 2;
  std::vector<int> level_sizes;
  for (int s = S; s >= 1; s /= 2) level_sizes.push_back(s);
  const int block_level =
      static_cast<int>(std::find(level_sizes.begin(), level_sizes.end(), B) - level_sizes.begin());
  LevelCounts counts;
  for (int s : level_sizes) {
    CarveLevelStats st;
    st.cell_size = s;
    counts.levels.push_back(st);
  }

  // --- carving: breadth first above the block level, then one task per block ------------------
  timer.Restart();
  auto outside_grid = [&](const Cell& c) {
    return c.x >= g.dims.x() || c.y >= g.dims.y() || c.z >= g.dims.z();
  };
  auto inside_grid = [&](const Cell& c) {
    return c.x + c.size <= g.dims.x() && c.y + c.size <= g.dims.y() && c.z + c.size <= g.dims.z();
  };
  std::vector<Cell> frontier = {{0, 0, 0, S}};
  for (int level = 0; level < block_level; ++level) {
    std::vector<Verdict> verdicts(frontier.size());
    ParallelForRange(
        0, static_cast<int64_t>(frontier.size()), 16,
        [&](int64_t b, int64_t e) {
          int hint = 0;
          for (int64_t i = b; i < e; ++i) {
            const Cell& c = frontier[i];
            verdicts[i] =
                TestCell(cviews, g.origin + h * Eigen::Vector3d(c.x, c.y, c.z), h * c.size, &hint);
            if (verdicts[i] == Verdict::kFull && !inside_grid(c)) verdicts[i] = Verdict::kSplit;
          }
        },
        threads);
    std::vector<Cell> next;
    CarveLevelStats& st = counts.levels[level];
    for (size_t i = 0; i < frontier.size(); ++i) {
      const Cell& c = frontier[i];
      ++st.tested;
      if (verdicts[i] == Verdict::kEmpty) {
        ++st.empty;
      } else if (verdicts[i] == Verdict::kFull) {
        ++st.full;
        for (int bz = c.z / B; bz < (c.z + c.size) / B; ++bz)
          for (int by = c.y / B; by < (c.y + c.size) / B; ++by)
            for (int bx = c.x / B; bx < (c.x + c.size) / B; ++bx)
              g.block_state[g.BlockIndex(bx, by, bz)] = Impl::kUniformFull;
      } else {
        ++st.split;
        const int hs = c.size / 2;
        for (int k = 0; k < 8; ++k) {
          const Cell child{c.x + ((k & 1) ? hs : 0), c.y + ((k & 2) ? hs : 0),
                           c.z + ((k & 4) ? hs : 0), hs};
          if (!outside_grid(child)) next.push_back(child);
        }
      }
    }
    frontier = std::move(next);
  }

  // Blocks.
  struct BlockResult {
    int32_t uniform = Impl::kUniformEmpty;  // when states is empty
    std::vector<uint8_t> states;
  };
  std::vector<BlockResult> results(frontier.size());
  const int num_tasks = std::max<int>(1, std::min<int>(static_cast<int>(frontier.size()), 256));
  std::vector<LevelCounts> task_counts(num_tasks, counts);
  for (auto& tc : task_counts)
    for (auto& l : tc.levels) l.tested = l.empty = l.full = l.split = 0;
  ParallelFor(
      0, num_tasks,
      [&](int64_t task) {
        BlockCarver carver{cviews, g, block_level, &task_counts[task]};
        const int64_t b0 = frontier.size() * task / num_tasks;
        const int64_t b1 = frontier.size() * (task + 1) / num_tasks;
        for (int64_t i = b0; i < b1; ++i) {
          const Cell& c = frontier[i];
          BlockResult& r = results[i];
          const Verdict v = carver.Test(c, block_level);
          if (v == Verdict::kEmpty) continue;
          if (v == Verdict::kFull) {
            r.uniform = Impl::kUniformFull;
            continue;
          }
          if (c.size == 1) {  // blocks of one voxel: cannot happen with kBlock > 1
            r.states.assign(Impl::kBlockVoxels, static_cast<uint8_t>(State::kSurface));
            continue;
          }
          r.states.assign(Impl::kBlockVoxels, static_cast<uint8_t>(State::kEmpty));
          carver.Descend(c, block_level, c, &r.states);
          // A split block whose voxels all agree is stored as uniform.
          const uint8_t first = r.states[0];
          if (first != static_cast<uint8_t>(State::kSurface) &&
              std::all_of(r.states.begin(), r.states.end(),
                          [&](uint8_t s) { return s == first; })) {
            r.uniform = first == static_cast<uint8_t>(State::kFull) ? Impl::kUniformFull
                                                                    : Impl::kUniformEmpty;
            r.states.clear();
          }
        }
      },
      threads);
  for (const auto& tc : task_counts) counts.Merge(tc);
  std::vector<uint8_t> has_surface;  // per mixed block
  for (size_t i = 0; i < frontier.size(); ++i) {
    const Cell& c = frontier[i];
    const size_t bi = g.BlockIndex(c.x / B, c.y / B, c.z / B);
    if (results[i].states.empty()) {
      g.block_state[bi] = results[i].uniform;
    } else {
      g.block_state[bi] = static_cast<int32_t>(g.mixed.size());
      const auto& st = results[i].states;
      has_surface.push_back(std::any_of(st.begin(), st.end(), [](uint8_t s) {
        return s == static_cast<uint8_t>(State::kSurface);
      }));
      g.mixed.push_back(std::move(results[i].states));
    }
  }
  report.levels = counts.levels;
  report.time_carve_s = timer.ElapsedSeconds();

  // --- signed field near the surface ---------------------------------------------------------
  timer.Restart();
  const Eigen::Vector3i nb = g.num_blocks;
  std::vector<uint8_t> block_has_surface(num_blocks_total, 0);
  for (size_t b = 0; b < num_blocks_total; ++b) {
    const int32_t s = g.block_state[b];
    if (s >= 0 && has_surface[s]) block_has_surface[b] = 1;
  }
  std::vector<Eigen::Vector3i> field_blocks;
  g.block_field.assign(num_blocks_total, -1);
  for (int bz = 0; bz < nb.z(); ++bz) {
    for (int by = 0; by < nb.y(); ++by) {
      for (int bx = 0; bx < nb.x(); ++bx) {
        bool near = false;
        for (int dz = -1; dz <= 1 && !near; ++dz)
          for (int dy = -1; dy <= 1 && !near; ++dy)
            for (int dx = -1; dx <= 1 && !near; ++dx)
              near = g.BlockInRange(bx + dx, by + dy, bz + dz) &&
                     block_has_surface[g.BlockIndex(bx + dx, by + dy, bz + dz)];
        if (!near) continue;
        g.block_field[g.BlockIndex(bx, by, bz)] = static_cast<int32_t>(field_blocks.size());
        field_blocks.emplace_back(bx, by, bz);
      }
    }
  }
  g.fields.assign(field_blocks.size(), {});
  std::atomic<size_t> num_samples{0};
  const float trunc = g.truncation;
  const float eps = static_cast<float>(1e-6 * h);
  ParallelForRange(
      0, static_cast<int64_t>(field_blocks.size()), 4,
      [&](int64_t b0, int64_t b1) {
        int hint = 0;
        size_t samples = 0;
        constexpr int E = B + 2;  // block with a one-voxel halo
        std::vector<uint8_t> surf(E * E * E), near(B * B * B);
        for (int64_t fb = b0; fb < b1; ++fb) {
          const Eigen::Vector3i blk = field_blocks[fb];
          const Eigen::Vector3i base = blk * B;
          // Surface voxels in the halo-extended block, then their 3x3x3 dilation.
          for (int z = 0; z < E; ++z)
            for (int y = 0; y < E; ++y)
              for (int x = 0; x < E; ++x)
                surf[(z * E + y) * E + x] = g.StateAt(base.x() + x - 1, base.y() + y - 1,
                                                      base.z() + z - 1) == State::kSurface;
          for (int z = 0; z < B; ++z)
            for (int y = 0; y < B; ++y)
              for (int x = 0; x < B; ++x) {
                bool any = false;
                for (int dz = 0; dz < 3 && !any; ++dz)
                  for (int dy = 0; dy < 3 && !any; ++dy)
                    for (int dx = 0; dx < 3 && !any; ++dx)
                      any = surf[((z + dz) * E + (y + dy)) * E + (x + dx)];
                near[Impl::LocalIndex(x, y, z)] = any;
              }
          std::vector<float> values(Impl::kBlockVoxels);
          for (int z = 0; z < B; ++z) {
            for (int y = 0; y < B; ++y) {
              for (int x = 0; x < B; ++x) {
                const int li = Impl::LocalIndex(x, y, z);
                const int i = base.x() + x, j = base.y() + y, k = base.z() + z;
                const State s = g.StateAt(i, j, k);
                float f;
                if (near[li] && i < g.dims.x() && j < g.dims.y() && k < g.dims.z()) {
                  f = EvaluateField(cviews,
                                    g.origin + h * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5),
                                    trunc, &hint);
                  ++samples;
                } else {
                  f = s == State::kEmpty ? -trunc : trunc;
                }
                // The carving's proof wins over the field's estimate.
                if (s == State::kEmpty) f = std::min(f, -eps);
                if (s == State::kFull) f = std::max(f, eps);
                if (s == State::kSurface && std::abs(f) < eps) f = eps;
                values[li] = f;
              }
            }
          }
          g.fields[fb] = std::move(values);
        }
        num_samples += samples;
      },
      threads);
  report.num_field_samples = num_samples.load();
  report.time_field_s = timer.ElapsedSeconds();

  // --- summary -------------------------------------------------------------------------------
  size_t positive = 0, full = 0, surface = 0;
  for (size_t b = 0; b < num_blocks_total; ++b) {
    const int32_t s = g.block_state[b];
    if (s == Impl::kUniformFull) full += Impl::kBlockVoxels;
    if (s >= 0) {
      for (uint8_t v : g.mixed[s]) {
        full += v == static_cast<uint8_t>(State::kFull);
        surface += v == static_cast<uint8_t>(State::kSurface);
      }
    }
    if (g.block_field[b] >= 0) {
      for (float f : g.fields[g.block_field[b]]) positive += f > 0;
    } else if (s == Impl::kUniformFull) {
      positive += Impl::kBlockVoxels;
    } else if (s >= 0) {
      for (uint8_t v : g.mixed[s]) positive += v == static_cast<uint8_t>(State::kFull);
    }
  }
  report.num_full_voxels = full;
  report.num_surface_voxels = surface;
  report.volume = positive * h * h * h;
  g.empty = positive == 0;
  report.empty = g.empty;
  if (g.empty) warn("no voxel survived the carving: the hull is empty");
  return hull;
}

bool ComputeSilhouetteBoundingBox(const std::vector<HullView>& views, OutsideImage outside_image,
                                  Eigen::AlignedBox3d* box, bool* bounded) {
  std::vector<CarvingView> cviews;
  for (const HullView& v : views)
    cviews.push_back(hull_internal::PrepareCarvingView(v, outside_image));
  return hull_internal::SilhouetteBoundingBox(cviews, box, bounded);
}

}  // namespace mvr
