// The hull stage in memory: from views (cameras with silhouettes) to a closed mesh - carving,
// marching cubes, optional colours from the images, and the rasterised mesh compared with the
// silhouettes. The hull stage's controller (pipeline/hull_controller.h) reads the model, masks,
// images and true mesh and writes hull.ply and hull.json.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/eval/mesh_metrics.h"
#include "mvr/hull/marching_cubes.h"
#include "mvr/hull/mesh_color.h"
#include "mvr/hull/silhouette.h"
#include "mvr/hull/silhouette_check.h"
#include "mvr/hull/visual_hull.h"
#include "mvr/io/ply.h"

namespace mvr {

struct HullOptions {
  bool color = true;  // colour the vertices from the images (when images are given)
  // Use at most this many views (0: all), evenly spread over the images in id order: for
  // studies of how the hull converges with the number of views (SelectHullViews).
  int max_views = 0;
  // Rasterise the mesh into every view and compare with the silhouettes (silhouette_check.h);
  // write_projections also gives each view's overlay (red: mask, green: mesh).
  bool check_silhouettes = true;
  bool write_projections = false;
  SilhouetteOptions silhouettes;
  VisualHullOptions carving;
  SurfaceOptions surface;
  // Colouring: visibility depth tolerance and depth-buffer splat size, in voxels.
  double color_depth_tolerance_voxels = 2.0;
  double color_splat_voxels = 1.0;
  void Check() const;
};

struct HullRunSummary {
  size_t num_images = 0;  // registered images of the model
  size_t num_views = 0;   // of those, with a silhouette (and selected by max_views)
  VisualHullReport carving;
  MeshTopology topology;
  size_t num_unseen_vertices = 0;                // when coloured
  std::vector<SilhouetteAgreement> silhouettes;  // when checked
  double silhouette_mean_iou = 0, silhouette_min_iou = 0;
  bool colored = false;
  bool evaluated = false;
  MeshComparison evaluation;
  std::vector<std::string> warnings;  // loading and carving
  double time_load_s = 0;
  double time_hull_s = 0;  // carving + field (what the benchmark measures, with the surface)
  double time_surface_s = 0;
  double time_color_s = 0;
  double time_check_s = 0;
  double time_evaluation_s = 0;
  double time_total_s = 0;
  std::string ply_path, json_path;
};

// At most max_views of the views (0: all), evenly spread over them in order.
std::vector<HullView> SelectHullViews(std::vector<HullView> views, int max_views);

struct HullBuildResult {
  PlyData mesh;  // with normals; coloured when summary.colored
  double voxel_size = 0;
  // write_projections: per view, the mask (red) against the rasterised mesh (green).
  std::vector<BitmapU8> projections;
};

// Carves the views, extracts the surface, colours it from colour_images (one per view, empty ones
// skipped; no images: no colour) and checks it against the silhouettes. Fills the summary's
// num_views, carving, topology, colouring, silhouette agreement, warnings and times (hull,
// surface, colour, check).
HullBuildResult BuildHull(const std::vector<HullView>& views,
                          const std::vector<BitmapU8>& colour_images, const HullOptions& options,
                          HullRunSummary* summary);

std::string FormatHullRunSummary(const HullRunSummary& summary);

}  // namespace mvr
