// The hull stage end to end: cameras from a COLMAP model, silhouettes, carving, marching cubes,
// optional colours, DIR/hull.ply and DIR/hull.json, and - when a true mesh is given - the scores
// against it (eval/mesh_metrics.h).
#pragma once

#include <string>
#include <vector>

#include "mvr/eval/mesh_metrics.h"
#include "mvr/hull/marching_cubes.h"
#include "mvr/hull/mesh_color.h"
#include "mvr/hull/silhouette.h"
#include "mvr/hull/silhouette_check.h"
#include "mvr/hull/visual_hull.h"

namespace mvr {

struct HullRunOptions {
  std::string model_dir;   // COLMAP model (text or binary): cameras and registered images
  std::string masks_dir;   // masks/NAME or masks/NAME.png (SilhouetteSource::kMasks)
  std::string images_dir;  // images: for colours, and for extracted silhouettes
  std::string out_dir;     // receives hull.ply and hull.json
  std::string truth_mesh;  // optional closed true mesh: scores go into hull.json
  bool color = true;       // colour the vertices from the images (when images_dir is set)
  // Use at most this many views (0: all), evenly spread over the images in id order: for
  // studies of how the hull converges with the number of views.
  int max_views = 0;
  // Rasterise the mesh into every view and compare with the silhouettes (silhouette_check.h);
  // write_projections also writes out_dir/projections/NAME.png (red: mask, green: mesh).
  bool check_silhouettes = true;
  bool write_projections = false;
  SilhouetteOptions silhouettes;
  VisualHullOptions carving;
  SurfaceOptions surface;
  // Colouring: visibility depth tolerance and depth-buffer splat size, in voxels.
  double color_depth_tolerance_voxels = 2.0;
  double color_splat_voxels = 1.0;
  MeshComparisonOptions evaluation;  // voxel_size 0: the carving's voxel
  void Check() const;
};

struct HullRunSummary {
  size_t num_images = 0;  // registered images of the model
  size_t num_views = 0;   // of those, with a silhouette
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

// Runs the stage and writes out_dir/hull.ply (binary) and out_dir/hull.json atomically.
HullRunSummary RunHull(const HullRunOptions& options);
std::string HullRunSummaryToJson(const HullRunSummary& summary, const HullRunOptions& options);
std::string FormatHullRunSummary(const HullRunSummary& summary);

// Scores a hull mesh file against a true mesh file. If hull_json (a hull.json) is given, the IoU
// grid spacing and the containment tolerance use its voxel size (unless options.voxel_size > 0).
MeshComparison EvaluateHullFiles(const std::string& hull_ply, const std::string& truth_ply,
                                 const std::string& hull_json, MeshComparisonOptions options);

}  // namespace mvr
