#include "mvr/hull/run_hull.h"

#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/ply.h"

namespace fs = std::filesystem;

namespace mvr {

void HullRunOptions::Check() const {
  MVR_CHECK_OPTION(!model_dir.empty(), "model_dir", "is required");
  MVR_CHECK_OPTION(!out_dir.empty(), "out_dir", "is required");
  silhouettes.Check();
  carving.Check();
  surface.Check();
  evaluation.Check();
  MVR_CHECK_OPTION(color_depth_tolerance_voxels > 0, "color_depth_tolerance_voxels", "must be > 0");
  MVR_CHECK_OPTION(color_splat_voxels >= 0, "color_splat_voxels", "must be >= 0");
  MVR_CHECK_OPTION(max_views >= 0, "max_views", "must be >= 0");
}

HullRunSummary RunHull(const HullRunOptions& options) {
  options.Check();
  Timer total;
  HullRunSummary s;
  Timer timer;
  const Reconstruction model = ReadColmapModel(options.model_dir);
  s.num_images = model.NumRegImages();
  std::vector<HullView> views =
      LoadHullViews(model, options.masks_dir, options.images_dir, options.silhouettes, &s.warnings,
                    options.carving.num_threads);
  if (options.max_views > 0 && static_cast<int>(views.size()) > options.max_views) {
    std::vector<HullView> subset;
    for (int i = 0; i < options.max_views; ++i)
      subset.push_back(std::move(views[i * views.size() / options.max_views]));
    views = std::move(subset);
  }
  s.num_views = views.size();
  s.time_load_s = timer.ElapsedSeconds();
  LogInfo("hull: {} of {} registered images have a silhouette", s.num_views, s.num_images);

  timer.Restart();
  const VisualHull hull = CarveVisualHull(views, options.carving, &s.carving);
  s.time_hull_s = timer.ElapsedSeconds();
  s.warnings.insert(s.warnings.end(), s.carving.warnings.begin(), s.carving.warnings.end());

  timer.Restart();
  SurfaceOptions surface = options.surface;
  if (surface.num_threads <= 0) surface.num_threads = options.carving.num_threads;
  surface.compute_normals = true;
  PlyData mesh = ExtractHullSurface(hull, surface);
  s.time_surface_s = timer.ElapsedSeconds();
  s.topology = AnalyzeMeshTopology(mesh);
  LogInfo("hull: {} vertices, {} triangles, volume {:.6g} ({:.2f} s carving, {:.2f} s surface)",
          mesh.vertices.size(), mesh.faces.size(), s.topology.signed_volume, s.time_hull_s,
          s.time_surface_s);

  if (options.color && !options.images_dir.empty() && !mesh.vertices.empty()) {
    timer.Restart();
    std::vector<BitmapU8> images(views.size());
    ParallelFor(
        0, static_cast<int64_t>(views.size()),
        [&](int64_t i) {
          const std::string path = (fs::path(options.images_dir) / views[i].name).string();
          std::error_code ec;
          if (!fs::is_regular_file(path, ec)) return;
          BitmapU8 img = ReadBitmap(path, 3);
          if (img.width == views[i].camera.width && img.height == views[i].camera.height)
            images[i] = std::move(img);
        },
        options.carving.num_threads);
    MeshColorOptions colors;
    colors.depth_tolerance = options.color_depth_tolerance_voxels * hull.voxel_size();
    colors.splat_size = options.color_splat_voxels * hull.voxel_size();
    colors.num_threads = options.carving.num_threads;
    s.num_unseen_vertices = ColorMeshFromViews(views, images, colors, &mesh);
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
      WriteBitmap((fs::path(options.out_dir) / "projections" / (views[i].name + ".png")).string(),
                  overlay);
    }
    s.time_check_s = timer.ElapsedSeconds();
  }

  s.ply_path = (fs::path(options.out_dir) / "hull.ply").string();
  s.json_path = (fs::path(options.out_dir) / "hull.json").string();
  fs::create_directories(options.out_dir);
  WritePly(s.ply_path, mesh);

  if (!options.truth_mesh.empty()) {
    timer.Restart();
    const PlyData truth = ReadPly(options.truth_mesh);
    if (mesh.faces.empty() || truth.faces.empty()) {
      const std::string w = mesh.faces.empty()
                                ? "the hull is empty: not evaluated"
                                : options.truth_mesh + " has no faces: not evaluated";
      LogWarning("hull: {}", w);
      s.warnings.push_back(w);
    } else {
      MeshComparisonOptions eval = options.evaluation;
      if (!(eval.voxel_size > 0)) eval.voxel_size = hull.voxel_size();
      if (eval.num_threads <= 0) eval.num_threads = options.carving.num_threads;
      s.evaluation = CompareMeshes(mesh, truth, eval);
      s.evaluated = true;
    }
    s.time_evaluation_s = timer.ElapsedSeconds();
  }
  s.time_total_s = total.ElapsedSeconds();
  WriteStringAtomic(s.json_path, HullRunSummaryToJson(s, options));
  return s;
}

std::string HullRunSummaryToJson(const HullRunSummary& s, const HullRunOptions& options) {
  nlohmann::json j;
  const VisualHullReport& c = s.carving;
  j["model"] = options.model_dir;
  j["num_images"] = s.num_images;
  j["num_views"] = s.num_views;
  if (options.max_views > 0) j["max_views"] = options.max_views;
  j["resolution"] = options.carving.resolution;
  j["empty"] = c.empty;
  j["voxel_size"] = c.voxel_size;
  j["dims"] = {c.dims.x(), c.dims.y(), c.dims.z()};
  if (!c.bounding_box.isEmpty()) {
    j["bounding_box"] = {
        {"min", {c.bounding_box.min().x(), c.bounding_box.min().y(), c.bounding_box.min().z()}},
        {"max", {c.bounding_box.max().x(), c.bounding_box.max().y(), c.bounding_box.max().z()}},
        {"from_silhouettes", c.bounding_box_from_silhouettes}};
  }
  nlohmann::json levels = nlohmann::json::array();
  for (const CarveLevelStats& l : c.levels) {
    levels.push_back({{"cell_size", l.cell_size},
                      {"tested", l.tested},
                      {"empty", l.empty},
                      {"full", l.full},
                      {"split", l.split}});
  }
  j["levels"] = levels;
  j["full_voxels"] = c.num_full_voxels;
  j["surface_voxels"] = c.num_surface_voxels;
  j["field_samples"] = c.num_field_samples;
  j["voxel_volume"] = c.volume;
  j["mesh_volume"] = s.topology.signed_volume;
  j["mesh"] = nlohmann::json::parse(MeshTopologyToJson(s.topology));
  if (s.colored) j["unseen_vertices"] = s.num_unseen_vertices;
  if (!s.silhouettes.empty()) {
    nlohmann::json per_view = nlohmann::json::array();
    for (const auto& a : s.silhouettes) {
      per_view.push_back({{"name", a.name},
                          {"iou", a.iou},
                          {"projection_outside", a.projection_outside},
                          {"mask_uncovered", a.mask_uncovered}});
    }
    j["silhouettes"] = {{"mean_iou", s.silhouette_mean_iou},
                        {"min_iou", s.silhouette_min_iou},
                        {"per_view", per_view}};
  }
  j["time_s"] = {{"load", s.time_load_s},
                 {"prepare_views", c.time_prepare_s},
                 {"bounding_box", c.time_bounding_box_s},
                 {"carve", c.time_carve_s},
                 {"field", c.time_field_s},
                 {"hull", s.time_hull_s},
                 {"surface", s.time_surface_s},
                 {"color", s.time_color_s},
                 {"silhouette_check", s.time_check_s},
                 {"evaluation", s.time_evaluation_s},
                 {"total", s.time_total_s}};
  j["warnings"] = s.warnings;
  if (s.evaluated) {
    j["truth_mesh"] = options.truth_mesh;
    j["evaluation"] = nlohmann::json::parse(MeshComparisonToJson(s.evaluation));
  }
  return j.dump(2);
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

MeshComparison EvaluateHullFiles(const std::string& hull_ply, const std::string& truth_ply,
                                 const std::string& hull_json, MeshComparisonOptions options) {
  if (!(options.voxel_size > 0) && !hull_json.empty()) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(ReadFileToString(hull_json));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(hull_json, 0, "", std::string("not valid JSON: ") + e.what());
    }
    if (!j.contains("voxel_size") || !j["voxel_size"].is_number())
      throw InputError(hull_json, 0, "voxel_size", "missing or not a number");
    options.voxel_size = j["voxel_size"].get<double>();
  }
  const PlyData hull = ReadPly(hull_ply);
  const PlyData truth = ReadPly(truth_ply);
  if (hull.faces.empty()) throw InputError(hull_ply, "has no faces");
  if (truth.faces.empty()) throw InputError(truth_ply, "has no faces");
  return CompareMeshes(hull, truth, options);
}

}  // namespace mvr
