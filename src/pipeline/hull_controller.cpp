#include "mvr/pipeline/hull_controller.h"

#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/pipeline/hull_views.h"
#include "truth_scoring.h"

namespace fs = std::filesystem;

namespace mvr {

void HullRunOptions::Check() const {
  MVR_CHECK_OPTION(!model_dir.empty(), "model_dir", "is required");
  MVR_CHECK_OPTION(!out_dir.empty(), "out_dir", "is required");
  HullOptions::Check();
  evaluation.Check();
}

namespace {

// The images of the views, for colours (empty where there is none of the camera's size).
std::vector<BitmapU8> ReadColourImages(const std::vector<HullView>& views,
                                       const std::string& images_dir, int num_threads) {
  std::vector<BitmapU8> images(views.size());
  ParallelFor(
      0, static_cast<int64_t>(views.size()),
      [&](int64_t i) {
        const std::string path = (fs::path(images_dir) / views[i].name).string();
        std::error_code ec;
        if (!fs::is_regular_file(path, ec)) return;
        BitmapU8 img = ReadBitmap(path, 3);
        if (img.width == views[i].camera.width && img.height == views[i].camera.height)
          images[i] = std::move(img);
      },
      num_threads);
  return images;
}

}  // namespace

HullRunSummary RunHull(const HullRunOptions& options, const TruthMesh* truth) {
  options.Check();
  Timer total;
  HullRunSummary s;
  Timer timer;
  const Reconstruction model = ReadColmapModel(options.model_dir);
  s.num_images = model.NumRegImages();
  const std::vector<HullView> views =
      SelectHullViews(LoadHullViews(model, options.masks_dir, options.images_dir,
                                    options.silhouettes, &s.warnings, options.carving.num_threads),
                      options.max_views);
  s.time_load_s = timer.ElapsedSeconds();
  LogInfo("hull: {} of {} registered images have a silhouette", views.size(), s.num_images);

  std::vector<BitmapU8> colour_images;
  if (options.color && !options.images_dir.empty()) {
    colour_images = ReadColourImages(views, options.images_dir, options.carving.num_threads);
  }
  const HullBuildResult built = BuildHull(views, colour_images, options, &s);
  const PlyData& mesh = built.mesh;
  for (size_t i = 0; i < built.projections.size(); ++i) {
    WriteBitmap((fs::path(options.out_dir) / "projections" / (views[i].name + ".png")).string(),
                built.projections[i]);
  }

  s.ply_path = (fs::path(options.out_dir) / "hull.ply").string();
  s.json_path = (fs::path(options.out_dir) / "hull.json").string();
  fs::create_directories(options.out_dir);
  WritePly(s.ply_path, mesh);

  TruthMesh from_file;
  if (!truth && !options.truth_mesh.empty()) {
    from_file.mesh = ReadPly(options.truth_mesh);
    from_file.source = options.truth_mesh;
    truth = &from_file;
  }
  std::string truth_source;
  if (truth) {
    timer.Restart();
    MeshComparisonOptions eval = options.evaluation;
    if (!(eval.voxel_size > 0)) eval.voxel_size = built.voxel_size;
    if (eval.num_threads <= 0) eval.num_threads = options.carving.num_threads;
    std::string warning;
    s.evaluated = internal::ScoreHull(mesh, *truth, eval, &s.evaluation, &warning);
    if (!warning.empty()) s.warnings.push_back(warning);
    truth_source = truth->source;
    s.time_evaluation_s = timer.ElapsedSeconds();
  }
  s.time_total_s = total.ElapsedSeconds();
  WriteStringAtomic(s.json_path, HullRunSummaryToJson(s, options, truth_source));
  return s;
}

std::string HullRunSummaryToJson(const HullRunSummary& s, const HullRunOptions& options,
                                 const std::string& truth_source) {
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
    j["truth_mesh"] = truth_source;
    j["evaluation"] = nlohmann::json::parse(MeshComparisonToJson(s.evaluation));
  }
  return j.dump(2);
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
