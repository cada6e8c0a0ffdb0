#include "mvr/pipeline/colmap_compare.h"

#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/features/batch.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

nlohmann::json RunToJson(const ComparedRun& r) {
  return {{"name", r.name},
          {"success", r.success},
          {"error", r.error},
          {"seconds",
           {{"features", r.feature_seconds},
            {"matching", r.matching_seconds},
            {"mapping", r.mapping_seconds},
            {"total", r.total_seconds}}},
          {"num_images", r.num_images},
          {"num_registered", r.num_registered},
          {"num_models", r.num_models},
          {"num_points3D", r.num_points},
          {"mean_track_length", r.mean_track_length},
          {"mean_reprojection_error_px", r.mean_reprojection_error},
          {"scored", r.scored},
          {"rotation_error_deg_median", r.rotation_error_deg_median},
          {"center_error_rel_median", r.center_error_rel_median},
          {"auc_3deg", r.auc_3deg},
          {"auc_5deg", r.auc_5deg},
          {"model_dir", r.model_dir}};
}

}  // namespace

void ScoreComparedRun(const Workspace& ws, const Reconstruction& model, ComparedRun* run) {
  run->num_registered = model.NumRegImages();
  run->num_points = model.NumPoints3D();
  run->mean_track_length = model.ComputeMeanTrackLength();
  run->mean_reprojection_error = model.ComputeMeanReprojectionError();
  if (!internal::HasGroundTruthModel(ws)) return;
  ModelComparisonOptions co;
  co.auc_thresholds_deg = {3.0, 5.0};
  const ModelComparison c = CompareModels(ReadColmapModel(ws.GtDir()), model, co);
  run->scored = c.aligned;
  run->rotation_error_deg_median = c.rotation_error_deg.median;
  run->center_error_rel_median = c.center_error_rel.median;
  run->auc_3deg = c.auc[0];
  run->auc_5deg = c.auc[1];
}

ColmapOptions MatchedColmapOptions(const Workspace& ws, const ReconstructOptions& options,
                                   size_t num_images, int exhaustive_max_images,
                                   const std::string& colmap_path) {
  ColmapOptions co;
  co.colmap_path = colmap_path;
  co.num_threads = options.num_threads > 0 ? options.num_threads : 2;
  Camera camera;
  std::string source;
  if (internal::KnownCamera(ws, options, &camera, &source)) {
    co.camera_model = camera.ModelName();
    co.camera_params = camera.ParamsToString();
    co.refine_intrinsics = false;  // as ours with known intrinsics
  }
  co.matcher = static_cast<int>(num_images) <= exhaustive_max_images ? "exhaustive" : "sequential";
  return co;
}

void ColmapCompareOptions::Check() const {
  MVR_CHECK_OPTION(!out_dir.empty(), "out", "give the output folder");
  MVR_CHECK_OPTION(exhaustive_max_images >= 2, "exhaustive-max-images", "must be >= 2");
}

ColmapComparison CompareWithColmap(const ColmapCompareOptions& options) {
  options.Check();
  if (!ColmapAvailable(options.colmap_path)) {
    throw Error("cannot run COLMAP ('" + options.colmap_path +
                " help' failed): install the colmap package or give --colmap PATH");
  }
  fs::create_directories(options.out_dir);
  ColmapComparison c;

  // mvrecon: features, matching, SfM (no dense stages: COLMAP's side has none either).
  ReconstructOptions ro = options.reconstruct;
  ro.workspace = (fs::path(options.out_dir) / "mvrecon").string();
  ro.pipeline.only.clear();
  ro.pipeline.from.clear();
  ro.pipeline.skip = {"features"};  // first the input: a scene is rendered unless up to date
  Reconstruct(ro);
  ro.pipeline.skip = {"stereo", "hull"};
  ro.pipeline.from = "features";  // then timed afresh
  const ReconstructResult rr = Reconstruct(ro);
  const Workspace ws = Workspace::Open(ro.workspace);
  c.ours.name = "mvrecon";
  for (const StageReport& s : rr.reports) {
    if (s.status == "failed") c.ours.error += s.name + ": " + s.reason + "; ";
    if (s.name == "features") c.ours.feature_seconds = s.seconds;
    if (s.name == "matching") c.ours.matching_seconds = s.seconds;
    if (s.name == "sparse") c.ours.mapping_seconds = s.seconds;
  }
  c.ours.total_seconds = c.ours.feature_seconds + c.ours.matching_seconds + c.ours.mapping_seconds;
  const std::vector<std::string> images = ListImageFiles(ws.ImagesDir());
  c.ours.num_images = c.colmap.num_images = images.size();
  const fs::path our_model = fs::path(ws.SparseDir()) / "0";
  if (fs::exists(our_model / "images.txt")) {
    c.ours.success = true;
    c.ours.model_dir = our_model.string();
    for (const auto& e : fs::directory_iterator(ws.SparseDir())) {
      c.ours.num_models += e.is_directory() && IsColmapModelDir(e.path().string());
    }
    ScoreComparedRun(ws, ReadColmapModel(our_model.string()), &c.ours);
  }

  // COLMAP with matched settings.
  const ColmapOptions co = MatchedColmapOptions(ws, ro, images.size(),
                                                options.exhaustive_max_images, options.colmap_path);
  LogInfo("colmap-compare: running COLMAP ({} matching, {} threads)", co.matcher, co.num_threads);
  const ColmapRun run =
      RunColmap(ws.ImagesDir(), (fs::path(options.out_dir) / "colmap").string(), co);
  c.colmap.name = "colmap";
  c.colmap.success = run.success;
  c.colmap.error = run.error;
  c.colmap.feature_seconds = run.feature_seconds;
  c.colmap.matching_seconds = run.matching_seconds;
  c.colmap.mapping_seconds = run.mapping_seconds;
  c.colmap.total_seconds = run.total_seconds();
  c.colmap.num_models = run.num_models;
  c.colmap.model_dir = run.model_dir;
  if (run.success) ScoreComparedRun(ws, ReadColmapModel(run.model_dir), &c.colmap);
  if (c.ours.total_seconds > 0) c.speedup = c.colmap.total_seconds / c.ours.total_seconds;

  c.markdown_path = (fs::path(options.out_dir) / "comparison.md").string();
  c.json_path = (fs::path(options.out_dir) / "comparison.json").string();
  nlohmann::json j = {{"input", ro.input},
                      {"mvrecon", RunToJson(c.ours)},
                      {"colmap", RunToJson(c.colmap)},
                      {"speedup", c.speedup},
                      {"colmap_settings",
                       {{"camera_model", co.camera_model},
                        {"camera_params", co.camera_params},
                        {"matcher", co.matcher},
                        {"num_threads", co.num_threads},
                        {"max_num_features", co.max_num_features}}}};
  WriteStringAtomic(c.json_path, j.dump(2) + "\n");
  WriteStringAtomic(c.markdown_path, FormatColmapComparison(c));
  // The workspace's report again, now with COLMAP's point in its time-vs-error chart.
  try {
    internal::WriteReportHtml(ws, rr.reports, rr.seconds);
  } catch (const std::exception& e) {
    LogWarning("report.html not rewritten: {}", e.what());
  }
  return c;
}

std::string FormatColmapComparison(const ColmapComparison& c) {
  const ComparedRun& a = c.ours;
  const ComparedRun& b = c.colmap;
  std::string s = "| | mvrecon | COLMAP 3.8 |\n|---|---:|---:|\n";
  auto row = [&](const std::string& name, const std::string& x, const std::string& y) {
    s += "| " + name + " | " + x + " | " + y + " |\n";
  };
  auto f = [](double v, const char* spec) { return fmt::format(fmt::runtime(spec), v); };
  // Scores of a side that has no aligned model are shown as "-".
  auto g = [&](const ComparedRun& r, double v, const char* spec) {
    return r.scored ? f(v, spec) : std::string("-");
  };
  row("registered images", fmt::format("{} / {}", a.num_registered, a.num_images),
      fmt::format("{} / {}", b.num_registered, b.num_images));
  row("models", std::to_string(a.num_models), std::to_string(b.num_models));
  if (a.scored || b.scored) {
    row("rotation error, median [deg]", g(a, a.rotation_error_deg_median, "{:.4f}"),
        g(b, b.rotation_error_deg_median, "{:.4f}"));
    row("centre error, median [% of extent]", g(a, 100 * a.center_error_rel_median, "{:.4f}"),
        g(b, 100 * b.center_error_rel_median, "{:.4f}"));
    row("relative pose AUC@3deg", g(a, a.auc_3deg, "{:.4f}"), g(b, b.auc_3deg, "{:.4f}"));
    row("relative pose AUC@5deg", g(a, a.auc_5deg, "{:.4f}"), g(b, b.auc_5deg, "{:.4f}"));
  }
  row("3-D points", std::to_string(a.num_points), std::to_string(b.num_points));
  row("mean track length", f(a.mean_track_length, "{:.2f}"), f(b.mean_track_length, "{:.2f}"));
  row("mean reprojection error [px]", f(a.mean_reprojection_error, "{:.3f}"),
      f(b.mean_reprojection_error, "{:.3f}"));
  row("features [s]", f(a.feature_seconds, "{:.2f}"), f(b.feature_seconds, "{:.2f}"));
  row("matching + verification [s]", f(a.matching_seconds, "{:.2f}"),
      f(b.matching_seconds, "{:.2f}"));
  row("mapping [s]", f(a.mapping_seconds, "{:.2f}"), f(b.mapping_seconds, "{:.2f}"));
  row("total [s]", f(a.total_seconds, "{:.2f}"), f(b.total_seconds, "{:.2f}"));
  if (a.success && b.success) {
    s += fmt::format("\nmvrecon is {:.1f}x as fast as COLMAP on this run.\n", c.speedup);
  } else {
    s += "\nNo speed ratio: a side did not produce a model.\n";
  }
  if (!a.error.empty()) s += "\nmvrecon: " + a.error + "\n";
  if (!b.error.empty()) s += "\nCOLMAP: " + b.error + "\n";
  return s;
}

}  // namespace mvr
