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

// floor() of a value in [-2^62, 2^62], without a libm call.
inline int64_t FloorToInt(double x) {
  const int64_t i = static_cast<int64_t>(x);
  return i - (x < static_cast<double>(i));
}

// What one view says about a footprint with bounding box [xmin, xmax] x [ymin, ymax] (canvas
// pixels), grown by margin_px pixels on every side.
inline ViewVerdict FootprintVerdict(const CarvingView& v, double xmin, double xmax, double ymin,
                                    double ymax, int margin_px) {
  // Pixels touched by the footprint's bounding box (pixel i covers [i, i + 1)).
  constexpr double kLimit = 1e9;
  const int64_t ix0 = FloorToInt(std::max(xmin, -kLimit)) - margin_px;
  const int64_t ix1 = FloorToInt(std::min(xmax, kLimit)) + margin_px;
  const int64_t iy0 = FloorToInt(std::max(ymin, -kLimit)) - margin_px;
  const int64_t iy1 = FloorToInt(std::min(ymax, kLimit)) + margin_px;
  const int64_t area = (ix1 - ix0 + 1) * (iy1 - iy0 + 1);
  const int64_t cx0 = std::max<int64_t>(ix0, 0), cx1 = std::min<int64_t>(ix1, v.width - 1);
  const int64_t cy0 = std::max<int64_t>(iy0, 0), cy1 = std::min<int64_t>(iy1, v.height - 1);
  int64_t area_in = 0, background = 0;
  if (cx0 <= cx1 && cy0 <= cy1) {
    area_in = (cx1 - cx0 + 1) * (cy1 - cy0 + 1);
    background = v.BackgroundCount(static_cast<int>(cx0), static_cast<int>(cy0),
                                   static_cast<int>(cx1), static_cast<int>(cy1));
  }
  const int64_t beyond = v.outside_image == OutsideImage::kBackground ? area - area_in : 0;
  if (background + beyond == area) return ViewVerdict::kOutside;
  int64_t uncertain = background;
  if (!v.uncertain_integral.empty() && area_in > 0) {
    uncertain = v.UncertainCount(static_cast<int>(cx0), static_cast<int>(cy0),
                                 static_cast<int>(cx1), static_cast<int>(cy1));
  }
  if (uncertain + beyond == 0) return ViewVerdict::kInside;
  return ViewVerdict::kAmbiguous;
}

// What one view says about the cube [c, c + s]^3 (world coordinates). The footprint is the
// bounding box of the projected corners, grown by margin_px pixels on every side.
ViewVerdict TestView(const CarvingView& v, const Eigen::Vector3d& c, double s, int margin_px = 0) {
  const double* P = v.P;
  const double bx = P[0] * c.x() + P[1] * c.y() + P[2] * c.z() + P[3];
  const double by = P[4] * c.x() + P[5] * c.y() + P[6] * c.z() + P[7];
  const double bw = P[8] * c.x() + P[9] * c.y() + P[10] * c.z() + P[11];
  const double sx0 = P[0] * s, sx1 = P[1] * s, sx2 = P[2] * s;
  const double sy0 = P[4] * s, sy1 = P[5] * s, sy2 = P[6] * s;
  const double sw0 = P[8] * s, sw1 = P[9] * s, sw2 = P[10] * s;
  double xmin = std::numeric_limits<double>::max(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (int k = 0; k < 8; ++k) {
    const bool a = k & 1, b = k & 2, d = k & 4;
    const double w = bw + (a ? sw0 : 0.0) + (b ? sw1 : 0.0) + (d ? sw2 : 0.0);
    if (!(w > 1e-12)) return ViewVerdict::kAmbiguous;  // behind or at the camera
    const double iw = 1.0 / w;
    const double x = (bx + (a ? sx0 : 0.0) + (b ? sx1 : 0.0) + (d ? sx2 : 0.0)) * iw;
    const double y = (by + (a ? sy0 : 0.0) + (b ? sy1 : 0.0) + (d ? sy2 : 0.0)) * iw;
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    ymin = std::min(ymin, y);
    ymax = std::max(ymax, y);
  }
  return FootprintVerdict(v, xmin, xmax, ymin, ymax, margin_px);
}

// Tests the cube in the views in[0..n_in) - the views still undecided for its parent: a view in
// which the parent lies inside the silhouette sees every child inside too, since a child's
// footprint lies within its parent's. The views that stay undecided go to out (*n_out of them).
// *start is the position in `in` tried first; it is set to the view that emptied the cell, so
// that its siblings try that view first.
Verdict TestCell(const std::vector<CarvingView>& views, const uint16_t* in, int n_in,
                 const Eigen::Vector3d& c, double s, uint16_t* out, int* n_out, int* start) {
  *n_out = 0;
  const int first = n_in > 0 ? *start % n_in : 0;
  for (int t = 0; t < n_in; ++t) {
    int idx = first + t;
    if (idx >= n_in) idx -= n_in;
    const uint16_t vi = in[idx];
    const ViewVerdict r = TestView(views[vi], c, s);
    if (r == ViewVerdict::kOutside) {
      *start = idx;
      return Verdict::kEmpty;
    }
    if (r == ViewVerdict::kAmbiguous) out[(*n_out)++] = vi;
  }
  return *n_out == 0 ? Verdict::kFull : Verdict::kSplit;
}

// f[i] = min(f[i], the silhouette's signed distance at points[i] scaled to world units at the
// point's depth) for one view. Points behind the camera or outside the image are left alone
// (the view knows nothing there), unless outside_image is kBackground (then -infinity).
void AccumulateView(const CarvingView& v, const Eigen::Vector3d* points, int n, double* f) {
  const double inv_focal = 1.0 / v.focal;
  const double W = v.field_width, H = v.field_height;
  auto accumulate = [&](int i, double x, double y, double w) {
    if (!(x >= 0 && y >= 0 && x < W && y < H)) {
      if (v.outside_image == OutsideImage::kBackground)
        f[i] = -std::numeric_limits<double>::infinity();
      return;
    }
    f[i] = std::min(f[i], v.SignedDistanceAt(x, y) * w * inv_focal);
  };
  if (v.has_distortion) {
    // Through the camera model into the original image.
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d Xc = v.cam_from_world * points[i];
      if (!(Xc.z() > 1e-12)) continue;
      const Eigen::Vector2d p = v.camera.ImgFromCam(Xc);
      accumulate(i, p.x(), p.y(), Xc.z());
    }
    return;
  }
  const double* P = v.P;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& X = points[i];
    const double w = P[8] * X.x() + P[9] * X.y() + P[10] * X.z() + P[11];
    if (!(w > 1e-12)) continue;
    const double iw = 1.0 / w;
    accumulate(i, (P[0] * X.x() + P[1] * X.y() + P[2] * X.z() + P[3]) * iw,
               (P[4] * X.x() + P[5] * X.y() + P[6] * X.z() + P[7]) * iw, w);
  }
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
class BlockCarver {
 public:
  BlockCarver(const std::vector<CarvingView>& views, const Impl& grid, int num_levels,
              LevelCounts* counts)
      : views_(views),
        grid_(grid),
        counts_(counts),
        lists_(num_levels + 1),
        starts_(num_levels + 1, 0) {
    for (auto& l : lists_) l.resize(8 * views.size());
  }

  // Tests a cell at `level` with the views in[0..n); the undecided views are left in the list of
  // level `level` (ListOf(level), *n_out).
  Verdict Test(const Cell& c, int level, const uint16_t* in, int n, int* n_out) {
    CarveLevelStats& st = counts_->levels[level];
    ++st.tested;
    Verdict v = TestCell(views_, in, n, Corner(c), grid_.voxel_size * c.size, lists_[level].data(),
                         n_out, &starts_[level]);
    if (v == Verdict::kFull && !Inside(c)) v = Verdict::kSplit;  // reaches beyond the grid
    if (v == Verdict::kEmpty) ++st.empty;
    if (v == Verdict::kFull) ++st.full;
    if (v == Verdict::kSplit) ++st.split;
    return v;
  }
  const uint16_t* ListOf(int level) const { return lists_[level].data(); }

  // The cell (already split, with the undecided views in[0..n)) tests its 8 children together,
  // view by view, projecting the 27 corners they share once per view, and descends into the
  // undecided ones.
  void Descend(const Cell& c, int level, const uint16_t* in, int n, const Cell& block,
               std::vector<uint8_t>* states) {
    const int h = c.size / 2;
    const int cl = level + 1;
    const size_t V = views_.size();
    uint16_t* lists = lists_[cl].data();  // 8 lists of up to V views
    Cell child[8];
    bool alive[8];
    int n_out[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    int num_alive = 0;
    for (int k = 0; k < 8; ++k) {
      child[k] = {c.x + ((k & 1) ? h : 0), c.y + ((k & 2) ? h : 0), c.z + ((k & 4) ? h : 0), h};
      alive[k] = !Outside(child[k]);  // outside the grid: stays EMPTY, not tested
      num_alive += alive[k];
    }
    CarveLevelStats& st = counts_->levels[cl];
    st.tested += num_alive;
    const Eigen::Vector3d o = Corner(c);
    const double s = grid_.voxel_size * h;
    int& start = starts_[cl];
    const int first = n > 0 ? start % n : 0;
    for (int t = 0; t < n && num_alive > 0; ++t) {
      int idx = first + t;
      if (idx >= n) idx -= n;
      const CarvingView& v = views_[in[idx]];
      const double* P = v.P;
      // Homogeneous projections of the 3x3x3 lattice of the children's corners.
      const double bx = P[0] * o.x() + P[1] * o.y() + P[2] * o.z() + P[3];
      const double by = P[4] * o.x() + P[5] * o.y() + P[6] * o.z() + P[7];
      const double bw = P[8] * o.x() + P[9] * o.y() + P[10] * o.z() + P[11];
      double px[27], py[27];
      bool behind[27];
      for (int l = 0; l < 27; ++l) {
        const double a = s * (l % 3), b = s * ((l / 3) % 3), d = s * (l / 9);
        const double w = bw + P[8] * a + P[9] * b + P[10] * d;
        behind[l] = !(w > 1e-12);
        const double iw = behind[l] ? 0.0 : 1.0 / w;
        px[l] = (bx + P[0] * a + P[1] * b + P[2] * d) * iw;
        py[l] = (by + P[4] * a + P[5] * b + P[6] * d) * iw;
      }
      for (int k = 0; k < 8; ++k) {
        if (!alive[k]) continue;
        const int l0 = (k & 1) + 3 * ((k >> 1) & 1) + 9 * ((k >> 2) & 1);
        double xmin = std::numeric_limits<double>::max(), xmax = -xmin, ymin = xmin, ymax = -xmin;
        bool any_behind = false;
        for (int q = 0; q < 8; ++q) {
          const int l = l0 + (q & 1) + 3 * ((q >> 1) & 1) + 9 * ((q >> 2) & 1);
          any_behind |= behind[l];
          xmin = std::min(xmin, px[l]);
          xmax = std::max(xmax, px[l]);
          ymin = std::min(ymin, py[l]);
          ymax = std::max(ymax, py[l]);
        }
        const ViewVerdict r =
            any_behind ? ViewVerdict::kAmbiguous : FootprintVerdict(v, xmin, xmax, ymin, ymax, 0);
        if (r == ViewVerdict::kOutside) {
          alive[k] = false;
          --num_alive;
          ++st.empty;
          start = idx;
        } else if (r == ViewVerdict::kAmbiguous) {
          lists[k * V + n_out[k]++] = in[idx];
        }
      }
    }
    for (int k = 0; k < 8; ++k) {
      if (!alive[k]) continue;
      const bool full = n_out[k] == 0 && Inside(child[k]);
      if (full) {
        ++st.full;
        Fill(child[k], block, static_cast<uint8_t>(State::kFull), states);
        continue;
      }
      ++st.split;
      if (h == 1) {
        (*states)[Impl::LocalIndex(child[k].x - block.x, child[k].y - block.y,
                                   child[k].z - block.z)] = static_cast<uint8_t>(State::kSurface);
      } else {
        Descend(child[k], cl, lists + k * V, n_out[k], block, states);
      }
    }
  }

 private:
  Eigen::Vector3d Corner(const Cell& c) const {
    return grid_.origin + grid_.voxel_size * Eigen::Vector3d(c.x, c.y, c.z);
  }
  bool Inside(const Cell& c) const {
    return c.x + c.size <= grid_.dims.x() && c.y + c.size <= grid_.dims.y() &&
           c.z + c.size <= grid_.dims.z();
  }
  bool Outside(const Cell& c) const {
    return c.x >= grid_.dims.x() || c.y >= grid_.dims.y() || c.z >= grid_.dims.z();
  }
  void Fill(const Cell& c, const Cell& block, uint8_t value, std::vector<uint8_t>* states) {
    for (int z = c.z; z < c.z + c.size; ++z)
      for (int y = c.y; y < c.y + c.size; ++y)
        for (int x = c.x; x < c.x + c.size; ++x)
          (*states)[Impl::LocalIndex(x - block.x, y - block.y, z - block.z)] = value;
  }

  const std::vector<CarvingView>& views_;
  const Impl& grid_;
  LevelCounts* counts_;
  std::vector<std::vector<uint16_t>>
      lists_;  // undecided views of the cell being visited, per level
  std::vector<int> starts_;
};

// States of the block at `base` (voxel coordinates) and of a one-voxel halo around it, into
// out[(z * E + y) * E + x] with E = kBlock + 2 (x = 0 is base.x() - 1).
void GatherStates(const Impl& g, const Eigen::Vector3i& base, uint8_t* out) {
  constexpr int B = Impl::kBlock, E = B + 2;
  const Eigen::Vector3i b0 = base / B;
  for (int dz = -1; dz <= 1; ++dz) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int bx = b0.x() + dx, by = b0.y() + dy, bz = b0.z() + dz;
        // The part of the extended block [-1, B] covered by this neighbour, in local coordinates.
        const int x0 = dx < 0 ? 0 : (dx == 0 ? 1 : B + 1), x1 = dx < 0 ? 1 : (dx == 0 ? B + 1 : E);
        const int y0 = dy < 0 ? 0 : (dy == 0 ? 1 : B + 1), y1 = dy < 0 ? 1 : (dy == 0 ? B + 1 : E);
        const int z0 = dz < 0 ? 0 : (dz == 0 ? 1 : B + 1), z1 = dz < 0 ? 1 : (dz == 0 ? B + 1 : E);
        int32_t s = Impl::kUniformEmpty;
        if (g.BlockInRange(bx, by, bz)) s = g.block_state[g.BlockIndex(bx, by, bz)];
        for (int z = z0; z < z1; ++z) {
          for (int y = y0; y < y1; ++y) {
            uint8_t* row = out + (z * E + y) * E;
            if (s < 0) {
              const uint8_t u =
                  static_cast<uint8_t>(s == Impl::kUniformFull ? State::kFull : State::kEmpty);
              for (int x = x0; x < x1; ++x) row[x] = u;
            } else {
              // Local coordinates in the neighbour: x - 1 - dx * B (and so on).
              const uint8_t* src =
                  g.mixed[s].data() + Impl::LocalIndex(-1 - dx * B, y - 1 - dy * B, z - 1 - dz * B);
              for (int x = x0; x < x1; ++x) row[x] = src[x];
            }
          }
        }
      }
    }
  }
}

void Warn(VisualHullReport* report, const std::string& message) {
  LogWarning("visual hull: {}", message);
  report->warnings.push_back(message);
}

// The carving views, one per input view (in parallel).
std::vector<CarvingView> PrepareCarvingViews(const std::vector<HullView>& views,
                                             OutsideImage outside_image, int threads) {
  std::vector<CarvingView> cviews(views.size());
  ParallelFor(
      0, static_cast<int64_t>(views.size()),
      [&](int64_t i) { cviews[i] = hull_internal::PrepareCarvingView(views[i], outside_image); },
      threads);
  return cviews;
}

// The box to carve: the given one, or the silhouette cones' (padded), clipped by the clip box.
// False (with a warning) when nothing is left to carve.
bool CarvingBox(const std::vector<CarvingView>& cviews, const VisualHullOptions& options,
                Eigen::AlignedBox3d* box_out, VisualHullReport* report) {
  Eigen::AlignedBox3d box = options.bounding_box;
  if (!options.use_bounding_box) {
    bool bounded = false;
    if (!hull_internal::SilhouetteBoundingBox(cviews, &box, &bounded)) {
      Warn(report, "the silhouette cones do not intersect: the hull is empty");
      return false;
    }
    if (!bounded) {
      Warn(report,
           "the silhouette cones do not bound the object (too few or too similar views); carving "
           "a box of 100 times the camera spread");
    }
    box.min().array() -= options.bounding_box_padding * box.sizes().maxCoeff();
    box.max().array() += options.bounding_box_padding * box.sizes().maxCoeff();
    report->bounding_box_from_silhouettes = true;
  }
  if (options.use_clip_box) {
    box = box.intersection(options.clip_box);
    if (box.isEmpty() || !((box.sizes().array() > 0).all())) {
      Warn(report, "the clip box does not meet the bounding box: the hull is empty");
      return false;
    }
  }
  *box_out = box;
  return true;
}

// Cell sizes of the octree levels: S, S/2, ..., 1 with S = B * 2^m the smallest that covers all
// blocks; the block level is the one of size B.
struct OctreeLevels {
  std::vector<int> sizes;
  int block_level = 0;
  int num_levels() const { return static_cast<int>(sizes.size()); }
};

// Lays the grid over the box (voxel size, dimensions, blocks, truncation; every block EMPTY).
OctreeLevels SetUpGrid(const Eigen::AlignedBox3d& box, int resolution, Impl* grid) {
  Impl& g = *grid;
  constexpr int B = Impl::kBlock;
  const double h = box.sizes().maxCoeff() / resolution;
  g.origin = box.min();
  g.voxel_size = h;
  for (int a = 0; a < 3; ++a) {
    g.dims[a] = std::max(1, static_cast<int>(std::ceil(box.sizes()[a] / h - 1e-9)));
    g.num_blocks[a] = g.dims[a] / B + 1;
  }
  // On a marching-cubes edge with a crossing both samples lie within about one voxel of the
  // surface (the field is close to 1-Lipschitz), so values beyond 1.5 voxels are never needed.
  g.truncation = static_cast<float>(1.5 * h);
  const size_t num_blocks_total =
      static_cast<size_t>(g.num_blocks.x()) * g.num_blocks.y() * g.num_blocks.z();
  g.block_state.assign(num_blocks_total, Impl::kUniformEmpty);

  OctreeLevels levels;
  int S = B;
  while (S < g.num_blocks.maxCoeff() * B) S *= 2;
  for (int s = S; s >= 1; s /= 2) levels.sizes.push_back(s);
  levels.block_level = static_cast<int>(std::find(levels.sizes.begin(), levels.sizes.end(), B) -
                                        levels.sizes.begin());
  return levels;
}

// Cells still to carve at one level, each with the views that have not decided it.
struct Frontier {
  std::vector<Cell> cells;
  std::vector<std::vector<uint16_t>> views;
};

// Breadth-first carving from the root down to the block level. FULL cells mark their blocks
// FULL; returns the undecided cells of block size.
Frontier CarveAboveBlockLevel(const std::vector<CarvingView>& cviews, const OctreeLevels& levels,
                              int threads, Impl* grid, LevelCounts* counts) {
  Impl& g = *grid;
  constexpr int B = Impl::kBlock;
  const double h = g.voxel_size;
  auto outside_grid = [&](const Cell& c) {
    return c.x >= g.dims.x() || c.y >= g.dims.y() || c.z >= g.dims.z();
  };
  auto inside_grid = [&](const Cell& c) {
    return c.x + c.size <= g.dims.x() && c.y + c.size <= g.dims.y() && c.z + c.size <= g.dims.z();
  };
  std::vector<uint16_t> all_views(cviews.size());
  for (size_t i = 0; i < cviews.size(); ++i) all_views[i] = static_cast<uint16_t>(i);
  Frontier frontier;
  frontier.cells = {{0, 0, 0, levels.sizes[0]}};
  frontier.views = {all_views};
  for (int level = 0; level < levels.block_level; ++level) {
    std::vector<Verdict> verdicts(frontier.cells.size());
    std::vector<std::vector<uint16_t>> undecided(frontier.cells.size());
    ParallelForRange(
        0, static_cast<int64_t>(frontier.cells.size()), 16,
        [&](int64_t b, int64_t e) {
          int start = 0;
          std::vector<uint16_t> out(cviews.size());
          for (int64_t i = b; i < e; ++i) {
            const Cell& c = frontier.cells[i];
            int n_out = 0;
            verdicts[i] = TestCell(cviews, frontier.views[i].data(),
                                   static_cast<int>(frontier.views[i].size()),
                                   g.origin + h * Eigen::Vector3d(c.x, c.y, c.z), h * c.size,
                                   out.data(), &n_out, &start);
            if (verdicts[i] == Verdict::kFull && !inside_grid(c)) {
              verdicts[i] = Verdict::kSplit;  // n_out may be 0: children are tested for the grid
            }
            undecided[i].assign(out.begin(), out.begin() + n_out);
          }
        },
        threads);
    Frontier next;
    CarveLevelStats& st = counts->levels[level];
    for (size_t i = 0; i < frontier.cells.size(); ++i) {
      const Cell& c = frontier.cells[i];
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
          if (outside_grid(child)) continue;
          next.cells.push_back(child);
          next.views.push_back(undecided[i]);
        }
      }
    }
    frontier = std::move(next);
  }
  return frontier;
}

// Carves the blocks of the frontier, one task per group of blocks, and stores them in the grid
// (uniform or mixed). Returns, per mixed block, whether it holds surface voxels.
std::vector<uint8_t> CarveBlocks(const std::vector<CarvingView>& cviews, const OctreeLevels& levels,
                                 const Frontier& frontier, int threads, Impl* grid,
                                 LevelCounts* counts) {
  Impl& g = *grid;
  constexpr int B = Impl::kBlock;
  struct BlockResult {
    int32_t uniform = Impl::kUniformEmpty;  // when states is empty
    std::vector<uint8_t> states;
  };
  const std::vector<Cell>& cells = frontier.cells;
  std::vector<BlockResult> results(cells.size());
  const int num_tasks = std::max<int>(1, std::min<int>(static_cast<int>(cells.size()), 256));
  std::vector<LevelCounts> task_counts(num_tasks, *counts);
  for (auto& tc : task_counts)
    for (auto& l : tc.levels) l.tested = l.empty = l.full = l.split = 0;
  ParallelFor(
      0, num_tasks,
      [&](int64_t task) {
        BlockCarver carver(cviews, g, levels.num_levels(), &task_counts[task]);
        const int64_t b0 = cells.size() * task / num_tasks;
        const int64_t b1 = cells.size() * (task + 1) / num_tasks;
        for (int64_t i = b0; i < b1; ++i) {
          const Cell& c = cells[i];
          BlockResult& r = results[i];
          int n = 0;
          const Verdict v = carver.Test(c, levels.block_level, frontier.views[i].data(),
                                        static_cast<int>(frontier.views[i].size()), &n);
          if (v == Verdict::kEmpty) continue;
          if (v == Verdict::kFull) {
            r.uniform = Impl::kUniformFull;
            continue;
          }
          r.states.assign(Impl::kBlockVoxels, static_cast<uint8_t>(State::kEmpty));
          carver.Descend(c, levels.block_level, carver.ListOf(levels.block_level), n, c, &r.states);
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
  for (const auto& tc : task_counts) counts->Merge(tc);
  std::vector<uint8_t> has_surface;  // per mixed block
  for (size_t i = 0; i < cells.size(); ++i) {
    const Cell& c = cells[i];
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
  return has_surface;
}

// Distance maps, exact as far as the field can need them: trunc + one voxel (the relevance
// margin of the field) projected at the grid's nearest depth in each view, plus 3 pixels.
void ComputeDistanceMaps(const Impl& g, int threads, std::vector<CarvingView>* cviews) {
  const double h = g.voxel_size;
  ParallelFor(
      0, static_cast<int64_t>(cviews->size()),
      [&](int64_t vi) {
        CarvingView& v = (*cviews)[vi];
        const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> P(v.P);
        double z_min = std::numeric_limits<double>::infinity();
        const Eigen::Vector3d lo = g.origin, hi = g.origin + h * g.dims.cast<double>();
        for (int k = 0; k < 8; ++k) {
          const Eigen::Vector4d X((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(),
                                  (k & 4) ? hi.z() : lo.z(), 1.0);
          z_min = std::min(z_min, P.row(2).dot(X));
        }
        // (Distortion changes the local scale of the original image: 50% more margin there.)
        const double scale = v.has_distortion ? 1.5 : 1.0;
        const double max_px = z_min > 0 ? scale * (2.5 * h) * v.focal / z_min + 3.0
                                        : std::numeric_limits<double>::infinity();
        hull_internal::ComputeSignedDistance(max_px, &v);
      },
      threads);
}

// The blocks that store a field: those with a surface voxel in their 3x3x3 block neighbourhood.
// Sets g.block_field and returns their block coordinates.
std::vector<Eigen::Vector3i> SelectFieldBlocks(const std::vector<uint8_t>& has_surface,
                                               Impl* grid) {
  Impl& g = *grid;
  const Eigen::Vector3i nb = g.num_blocks;
  const size_t num_blocks_total = g.block_state.size();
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
  return field_blocks;
}

// The signed field of one block at a time, with scratch buffers kept from block to block.
class FieldBlockSampler {
 public:
  static constexpr int B = Impl::kBlock;
  static constexpr int E = B + 2;   // block with a one-voxel halo
  static constexpr int HB = B / 2;  // octant size
  static constexpr int kOctantVoxels = HB * HB * HB;

  FieldBlockSampler(const std::vector<CarvingView>& cviews, const Impl& grid)
      : cviews_(cviews),
        g_(grid),
        h_(grid.voxel_size),
        trunc_(grid.truncation),
        eps_(static_cast<float>(1e-6 * grid.voxel_size)),
        ext_(E * E * E),
        surf_(E * E * E),
        surf_x_(E * E * E),
        surf_xy_(E * E * E),
        relevant_(cviews.size()),
        near_index_(Impl::kBlockVoxels),
        near_point_(Impl::kBlockVoxels),
        near_value_(Impl::kBlockVoxels) {}

  // The field of the block at block coordinates `block`; adds the samples taken to *samples.
  std::vector<float> Sample(const Eigen::Vector3i& block, size_t* samples) {
    const Eigen::Vector3i base = block * B;
    const double grow = trunc_ + h_;
    const Eigen::Vector3d corner =
        g_.origin + h_ * base.cast<double>() - Eigen::Vector3d::Constant(grow);
    SelectRelevantViews(corner, grow);
    MarkNearSurface(base);
    BucketNearSamples(base);
    *samples += AccumulateNearSamples(corner, grow);
    return Values();
  }

 private:
  // The views that can bring a sample of the block below `trunc`: those in which the block grown
  // by trunc + one voxel (and its footprint by 2 pixels) is not entirely inside the silhouette. A
  // view in which it is entirely outside sets all samples to -trunc.
  void SelectRelevantViews(const Eigen::Vector3d& corner, double grow) {
    n_relevant_ = 0;
    all_outside_ = false;
    for (size_t vi = 0; vi < cviews_.size() && !all_outside_; ++vi) {
      const ViewVerdict r =
          TestView(cviews_[vi], corner, B * h_ + 2 * grow, cviews_[vi].has_distortion ? 3 : 2);
      if (r == ViewVerdict::kOutside) all_outside_ = true;
      if (r == ViewVerdict::kAmbiguous) relevant_[n_relevant_++] = static_cast<uint16_t>(vi);
    }
  }

  // The states of the block with its halo, and which voxels have a surface voxel within one
  // voxel in x and y (surf_xy_; the z direction is taken when the samples are bucketed).
  void MarkNearSurface(const Eigen::Vector3i& base) {
    GatherStates(g_, base, ext_.data());
    for (size_t i = 0; i < ext_.size(); ++i)
      surf_[i] = ext_[i] == static_cast<uint8_t>(State::kSurface);
    for (int z = 0; z < E; ++z)
      for (int y = 0; y < E; ++y)
        for (int x = 1; x < E - 1; ++x) {
          const int i = (z * E + y) * E + x;
          surf_x_[i] = surf_[i - 1] | surf_[i] | surf_[i + 1];
        }
    for (int z = 0; z < E; ++z)
      for (int y = 1; y < E - 1; ++y)
        for (int x = 1; x < E - 1; ++x) {
          const int i = (z * E + y) * E + x;
          surf_xy_[i] = surf_x_[i - E] | surf_x_[i] | surf_x_[i + E];
        }
  }

  // Samples near the surface (a surface voxel within one voxel, 3x3x3), bucketed by octant
  // (sub-block of (B/2)^3 voxels).
  void BucketNearSamples(const Eigen::Vector3i& base) {
    std::fill(n_oct_, n_oct_ + 8, 0);
    for (int z = 0; z < B; ++z)
      for (int y = 0; y < B; ++y)
        for (int x = 0; x < B; ++x) {
          const int ei = ((z + 1) * E + (y + 1)) * E + (x + 1);
          const int i = base.x() + x, j = base.y() + y, k = base.z() + z;
          if (!all_outside_ && (surf_xy_[ei - E * E] | surf_xy_[ei] | surf_xy_[ei + E * E]) &&
              i < g_.dims.x() && j < g_.dims.y() && k < g_.dims.z()) {
            const int oct = (x >= HB) + 2 * (y >= HB) + 4 * (z >= HB);
            const int n = oct * kOctantVoxels + n_oct_[oct]++;
            near_index_[n] = Impl::LocalIndex(x, y, z);
            near_point_[n] = g_.origin + h_ * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
            near_value_[n] = std::numeric_limits<double>::infinity();
          }
        }
  }

  // Each octant keeps the block's relevant views that are still relevant for it, and the field
  // is accumulated view by view (one view's distance map at a time stays in cache). Returns the
  // number of samples.
  size_t AccumulateNearSamples(const Eigen::Vector3d& corner, double grow) {
    size_t samples = 0;
    for (int oct = 0; oct < 8; ++oct) {
      if (n_oct_[oct] == 0) continue;
      const Eigen::Vector3d oct_corner =
          corner + h_ * HB * Eigen::Vector3d(oct & 1, (oct >> 1) & 1, (oct >> 2) & 1);
      const int off = oct * kOctantVoxels;
      for (int r = 0; r < n_relevant_; ++r) {
        const CarvingView& v = cviews_[relevant_[r]];
        if (TestView(v, oct_corner, HB * h_ + 2 * grow, v.has_distortion ? 3 : 2) ==
            ViewVerdict::kInside)
          continue;
        AccumulateView(v, near_point_.data() + off, n_oct_[oct], near_value_.data() + off);
      }
      samples += n_oct_[oct];
    }
    return samples;
  }

  // The block's values: +-trunc by the carving's states, the clamped samples near the surface,
  // and the carving's proof over the field's estimate.
  std::vector<float> Values() const {
    std::vector<float> values(Impl::kBlockVoxels);
    for (int z = 0; z < B; ++z)
      for (int y = 0; y < B; ++y)
        for (int x = 0; x < B; ++x) {
          const int ei = ((z + 1) * E + (y + 1)) * E + (x + 1);
          const State s = static_cast<State>(ext_[ei]);
          values[Impl::LocalIndex(x, y, z)] =
              all_outside_ ? -trunc_ : (s == State::kEmpty ? -trunc_ : trunc_);
        }
    for (int oct = 0; oct < 8; ++oct) {
      for (int n = oct * kOctantVoxels; n < oct * kOctantVoxels + n_oct_[oct]; ++n) {
        const double f = near_value_[n];
        values[near_index_[n]] =
            f >= trunc_ ? trunc_ : (f <= -trunc_ ? -trunc_ : static_cast<float>(f));
      }
    }
    for (int z = 0; z < B; ++z)
      for (int y = 0; y < B; ++y)
        for (int x = 0; x < B; ++x) {
          const int ei = ((z + 1) * E + (y + 1)) * E + (x + 1);
          const State s = static_cast<State>(ext_[ei]);
          float& f = values[Impl::LocalIndex(x, y, z)];
          if (s == State::kEmpty) f = std::min(f, -eps_);
          if (s == State::kFull) f = std::max(f, eps_);
          if (s == State::kSurface && std::abs(f) < eps_) f = eps_;
        }
    return values;
  }

  const std::vector<CarvingView>& cviews_;
  const Impl& g_;
  const double h_;
  const float trunc_, eps_;
  std::vector<uint8_t> ext_, surf_, surf_x_, surf_xy_;
  std::vector<uint16_t> relevant_;
  int n_relevant_ = 0;
  bool all_outside_ = false;
  int n_oct_[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<int> near_index_;
  std::vector<Eigen::Vector3d> near_point_;
  std::vector<double> near_value_;
};

// The signed field of the field blocks (in parallel); returns the number of samples taken.
size_t ComputeField(const std::vector<CarvingView>& cviews,
                    const std::vector<Eigen::Vector3i>& field_blocks, int threads, Impl* grid) {
  Impl& g = *grid;
  g.fields.assign(field_blocks.size(), {});
  std::atomic<size_t> num_samples{0};
  ParallelForRange(
      0, static_cast<int64_t>(field_blocks.size()), 4,
      [&](int64_t b0, int64_t b1) {
        size_t samples = 0;
        FieldBlockSampler sampler(cviews, g);
        for (int64_t fb = b0; fb < b1; ++fb)
          g.fields[fb] = sampler.Sample(field_blocks[fb], &samples);
        num_samples += samples;
      },
      threads);
  return num_samples.load();
}

// Voxel counts and volume of the finished grid.
void Summarize(Impl* grid, VisualHullReport* report) {
  Impl& g = *grid;
  const double h = g.voxel_size;
  size_t positive = 0, full = 0, surface = 0;
  for (size_t b = 0; b < g.block_state.size(); ++b) {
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
  report->num_full_voxels = full;
  report->num_surface_voxels = surface;
  report->volume = positive * h * h * h;
  g.empty = positive == 0;
  report->empty = g.empty;
}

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
  if (views.empty()) {
    Warn(&report, "no views: the hull is empty");
    return hull;
  }
  MVR_CHECK_MSG(views.size() <= 65535, "visual hull: at most 65535 views");
  const int threads = options.num_threads;

  Timer timer;
  std::vector<CarvingView> cviews = PrepareCarvingViews(views, options.outside_image, threads);
  report.time_prepare_s = timer.ElapsedSeconds();
  for (const CarvingView& v : cviews) {
    if (v.num_object_pixels == 0) {
      Warn(&report, "the silhouette of " + v.name + " is empty: the hull is empty");
      return hull;
    }
  }

  timer.Restart();
  Eigen::AlignedBox3d box;
  if (!CarvingBox(cviews, options, &box, &report)) return hull;
  report.time_bounding_box_s = timer.ElapsedSeconds();
  report.bounding_box = box;

  const OctreeLevels levels = SetUpGrid(box, options.resolution, &g);
  report.voxel_size = g.voxel_size;
  report.dims = g.dims;
  LevelCounts counts;
  for (int s : levels.sizes) {
    CarveLevelStats st;
    st.cell_size = s;
    counts.levels.push_back(st);
  }

  // Carving: breadth first above the block level, then one task per group of blocks.
  timer.Restart();
  const Frontier blocks = CarveAboveBlockLevel(cviews, levels, threads, &g, &counts);
  const std::vector<uint8_t> has_surface =
      CarveBlocks(cviews, levels, blocks, threads, &g, &counts);
  report.levels = counts.levels;
  report.time_carve_s = timer.ElapsedSeconds();

  // Signed field near the surface.
  timer.Restart();
  ComputeDistanceMaps(g, threads, &cviews);
  const std::vector<Eigen::Vector3i> field_blocks = SelectFieldBlocks(has_surface, &g);
  report.num_field_samples = ComputeField(cviews, field_blocks, threads, &g);
  report.time_field_s = timer.ElapsedSeconds();

  Summarize(&g, &report);
  if (g.empty) Warn(&report, "no voxel survived the carving: the hull is empty");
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
