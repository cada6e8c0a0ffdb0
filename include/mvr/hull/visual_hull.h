// Shape from silhouette: the visual hull of an object seen in calibrated views, carved in an
// octree and kept as a sparse voxel grid with a signed field for the surface extraction
// (marching_cubes.h).
//
// Carving. The grid covers a bounding box (given, or the intersection of the silhouettes' viewing
// frusta, see ComputeSilhouetteBoundingBox) with cubic voxels, `resolution` of them along its
// longest side. Cells are tested top-down: a cell is projected into every view (its 8 corners,
// through a pinhole camera; views with lens distortion are first resampled onto an undistorted
// canvas) and the bounding box of the projected corners - which contains the whole projected cube
// - is counted against an integral image of the silhouette's background. The cell is
//   * EMPTY if its footprint is all background in one view,
//   * FULL if its footprint holds no background pixel in any view,
//   * split into 8 otherwise, down to single voxels, which are KEPT when still undecided.
// Children are only tested in the views that left their parent undecided (a view that sees the
// parent inside the silhouette sees every child inside), and the 8 children of a cell share the
// projections of their 27 corners, so that the work per level follows the surface, not the volume.
// Every test is conservative: a cell is removed only when one view proves it lies outside the
// silhouette cone, so the hull contains every object point whose projections fall inside all
// silhouettes (pixels are counted whole: the hull may be up to a pixel fatter, never thinner).
//
// Surface field. At the voxels next to undecided ones the hull stores a signed distance estimate
// f = min over views of (signed pixel distance to the silhouette outline) * depth / focal, positive
// inside, truncated to +-1.5 voxels and forced to the sign the carving proved (negative in EMPTY
// voxels, positive in FULL ones). Marching cubes on f gives a surface that follows the
// silhouettes to sub-voxel precision.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/core/bitmap.h"
#include "mvr/core/camera.h"
#include "mvr/core/rigid3.h"

namespace mvr {

// One calibrated view and its silhouette (1 channel, camera.width x camera.height, non-zero =
// object).
struct HullView {
  std::string name;
  Camera camera;
  Rigid3d cam_from_world;
  BitmapU8 silhouette;
};

// What a view says about the parts of space that project outside its image.
enum class OutsideImage {
  kUnknown,     // nothing: the view does not carve there (conservative; the default)
  kBackground,  // background: the object is known to lie entirely inside every image
};

struct VisualHullOptions {
  // Voxels along the longest side of the bounding box (the effective resolution, e.g. 256).
  int resolution = 256;
  // When set, carve inside this box instead of the one derived from the silhouettes.
  bool use_bounding_box = false;
  Eigen::AlignedBox3d bounding_box;
  // Margin added on every side of the derived box, as a fraction of its longest side (so that the
  // hull never touches the grid's border).
  double bounding_box_padding = 0.02;
  // When set, the (derived or given) box is intersected with this one, e.g. the half-space above
  // a known ground plane: z_min = ground height, all other bounds infinite.
  bool use_clip_box = false;
  Eigen::AlignedBox3d clip_box;
  OutsideImage outside_image = OutsideImage::kUnknown;
  // Threads for the carving and the field (<= 0: all).
  int num_threads = -1;
  void Check() const;
};

// Cells tested at one octree level (cell_size in voxels: the top level first, 1 last).
struct CarveLevelStats {
  int cell_size = 0;
  size_t tested = 0;
  size_t empty = 0;  // outside one silhouette
  size_t full = 0;   // inside all silhouettes
  size_t split = 0;  // undecided, split into 8 (for cell_size 1: kept as surface voxels)
};

struct VisualHullReport {
  bool empty = true;  // no voxel survived (or the input could not give a hull)
  size_t num_views = 0;
  Eigen::AlignedBox3d bounding_box;  // the carved box (derived or given, clipped)
  bool bounding_box_from_silhouettes = false;
  double voxel_size = 0;
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();  // voxels per axis
  std::vector<CarveLevelStats> levels;
  size_t num_full_voxels = 0;     // voxels inside FULL cells
  size_t num_surface_voxels = 0;  // voxels still undecided at the finest level
  size_t num_field_samples = 0;   // voxels where the signed field was evaluated
  // Volume of the voxels whose field is positive (the volume the surface encloses, to within a
  // voxel layer).
  double volume = 0;
  double time_prepare_s = 0;  // views: undistortion, integral images, distance transforms
  double time_bounding_box_s = 0;
  double time_carve_s = 0;
  double time_field_s = 0;
  std::vector<std::string> warnings;  // also logged
};

// The carved grid. Voxel (i, j, k) is the cube origin + voxel_size * [i, i+1] x [j, j+1] x [k,
// k+1]; field samples sit at voxel centres.
class VisualHull {
 public:
  enum class State : uint8_t { kEmpty = 0, kFull = 1, kSurface = 2 };

  VisualHull();
  ~VisualHull();
  VisualHull(VisualHull&&) noexcept;
  VisualHull& operator=(VisualHull&&) noexcept;

  bool IsEmpty() const;
  const Eigen::Vector3d& origin() const;
  double voxel_size() const;
  const Eigen::Vector3i& dims() const;
  // kEmpty outside the grid.
  State VoxelState(int i, int j, int k) const;
  // The signed field at the voxel's centre (world units, > 0 inside, never 0), clamped to
  // +-truncation(); voxels far from the surface return +-truncation() by their state.
  float Field(int i, int j, int k) const;
  float truncation() const;
  Eigen::Vector3d VoxelCenter(int i, int j, int k) const {
    return origin() + voxel_size() * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
  }
  // True if the point lies in a voxel whose field is positive.
  bool Contains(const Eigen::Vector3d& point) const;

  struct Impl;
  const Impl& impl() const { return *impl_; }
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Carves the visual hull of the views. Views with an empty silhouette make the hull empty (with a
// warning); a silhouette whose size differs from its camera's is an InternalError (the loaders
// report it as an InputError naming the file). Fewer than one view: empty hull with a warning.
VisualHull CarveVisualHull(const std::vector<HullView>& views, const VisualHullOptions& options,
                           VisualHullReport* report = nullptr);

// The axis-aligned box of the intersection of the views' silhouette frusta (the cone through each
// silhouette's bounding rectangle; a side is dropped where the silhouette touches the image border
// and outside_image is kUnknown), clipped to the half-spaces in front of the cameras. Returns false
// if the intersection is empty (some silhouette empty, or the cones miss each other); an unbounded
// intersection is cut at 100 times the camera spread and reported through *bounded = false.
bool ComputeSilhouetteBoundingBox(const std::vector<HullView>& views, OutsideImage outside_image,
                                  Eigen::AlignedBox3d* box, bool* bounded = nullptr);

}  // namespace mvr
