#include "mvr/hull/run_hull.h"

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"

namespace mvr {

void HullOptions::Check() const {
  silhouettes.Check();
  carving.Check();
  surface.Check();
  MVR_CHECK_OPTION(color_depth_tolerance_voxels > 0, "color_depth_tolerance_voxels", "must be > 0");
  MVR_CHECK_OPTION(color_splat_voxels >= 0, "color_splat_voxels", "must be >= 0");
  MVR_CHECK_OPTION(max_views >= 0, "max_views", "must be >= 0");
}

std::vector<HullView> SelectHullViews(std::vector<HullView> views, int max_views) {
  if (max_views <= 0 || static_cast<int>(views.size()) <= max_views) return views;
  std::vector<HullView> subset;
  for (int i = 0; i < max_views; ++i)
    subset.push_back(std::move(views[i * views.size() / max_views]));
  return subset;
}

HullBuildResult BuildHull(const std::vector<HullView>& views,
                          const std::vector<BitmapU8>& colour_images, const HullOptions& options,
                          HullRunSummary* summary) {
  options.Check();
  HullRunSummary& s = *summary;
  s.num_views = views.size();
  HullBuildResult result;
  Timer timer;
  const VisualHull hull = CarveVisualHull(views, options.carving, &s.carving);
  s.time_hull_s = timer.ElapsedSeconds();
  s.warnings.insert(s.warnings.end(), s.carving.warnings.begin(), s.carving.warnings.end());
  result.voxel_size = hull.voxel_size();

  timer.Restart();
  SurfaceOptions surface = options.surface;
  if (surface.num_threads <= 0) surface.num_threads = options.carving.num_threads;
  surface.compute_normals = true;
  PlyData& mesh = result.mesh;
  mesh = ExtractHullSurface(hull, surface);
  s.time_surface_s = timer.ElapsedSeconds();
  s.topology = AnalyzeMeshTopology(mesh);
  LogInfo("hull: {} vertices, {} triangles, volume {:.6g} ({:.2f} s carving, {:.2f} s surface)",
          mesh.vertices.size(), mesh.faces.size(), s.topology.signed_volume, s.time_hull_s,
          s.time_surface_s);

  if (options.color && !colour_images.empty() && !mesh.vertices.empty()) {
    timer.Restart();
    MeshColorOptions colors;
    colors.depth_tolerance = options.color_depth_tolerance_voxels * hull.voxel_size();
    colors.splat_size = options.color_splat_voxels * hull.voxel_size();
    colors.num_threads = options.carving.num_threads;
    s.num_unseen_vertices = ColorMeshFromViews(views, colour_images, colors, &mesh);
    s.colored = true;
    s.time_color_s = timer.ElapsedSeconds();
  }

  if (options.check_silhouettes && !mesh.faces.empty()) {
    timer.Restart();
    std::vector<BitmapU8> projections;
    s.silhouettes = CompareWithSilhouettes(mesh, views, options.carving.num_threads,
                                           options.write_projections ? &projections : nullptr);
    s.silhouette_min_iou = 1.0;
    for (const auto& a : s.silhouettes) {
      s.silhouette_mean_iou += a.iou / s.silhouettes.size();
      s.silhouette_min_iou = std::min(s.silhouette_min_iou, a.iou);
    }
    for (size_t i = 0; i < projections.size(); ++i) {
      BitmapU8 overlay(views[i].camera.width, views[i].camera.height, 3, 0);
      for (size_t p = 0; p < projections[i].data.size(); ++p) {
        overlay.data[3 * p] = views[i].silhouette.data[p] ? 255 : 0;
        overlay.data[3 * p + 1] = projections[i].data[p];
      }
      result.projections.push_back(std::move(overlay));
    }
    s.time_check_s = timer.ElapsedSeconds();
  }
  return result;
}

std::string FormatHullRunSummary(const HullRunSummary& s) {
  const VisualHullReport& c = s.carving;
  std::string out;
  out +=
      fmt::format("views                 {} of {} registered images\n", s.num_views, s.num_images);
  out += fmt::format("grid                  {}x{}x{} voxels of {:.6g}\n", c.dims.x(), c.dims.y(),
                     c.dims.z(), c.voxel_size);
  for (const CarveLevelStats& l : c.levels) {
    if (l.tested == 0) continue;
    out +=
        fmt::format("  cells of {:>4}        tested {:>9}  empty {:>9}  full {:>8}  split {:>8}\n",
                    l.cell_size, l.tested, l.empty, l.full, l.split);
  }
  out +=
      fmt::format("mesh                  {} vertices, {} triangles, watertight {}, manifold {}\n",
                  s.topology.num_vertices, s.topology.num_faces,
                  s.topology.IsWatertight() ? "yes" : "no", s.topology.IsManifold() ? "yes" : "no");
  out += fmt::format("volume                {:.6g} (mesh), {:.6g} (voxels)\n",
                     s.topology.signed_volume, c.volume);
  if (!s.silhouettes.empty()) {
    out += fmt::format(
        "silhouette agreement  IoU of the rasterised hull with the masks: mean {:.4f}, "
        "worst {:.4f}\n",
        s.silhouette_mean_iou, s.silhouette_min_iou);
  }
  out += fmt::format(
      "time                  {:.3f} s hull, {:.3f} s surface, {:.3f} s colour, {:.3f} s check, "
      "{:.3f} s total\n",
      s.time_hull_s, s.time_surface_s, s.time_color_s, s.time_check_s, s.time_total_s);
  if (s.evaluated) out += FormatMeshComparison(s.evaluation);
  for (const auto& w : s.warnings) out += "warning: " + w + "\n";
  return out;
}

}  // namespace mvr
