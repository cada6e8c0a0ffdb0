#include "mvr/pipeline/colmap_compare.h"

#include <filesystem>
#include <functional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "mvr/pipeline/workspace.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr {
nlohmann::json internal::ComparedRunToJson(const ComparedRun& r) {
  return {{"name", r.name},
          {"ran", r.ran},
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
          {"rotation_error_deg_max", r.rotation_error_deg_max},
          {"center_error_rel_median", r.center_error_rel_median},
          {"auc_1deg", r.auc_1deg},
          {"auc_3deg", r.auc_3deg},
          {"auc_5deg", r.auc_5deg},
          {"model_dir", r.model_dir}};
}

void ScoreComparedRun(const Workspace& ws, const Reconstruction& model, ComparedRun* run) {
  run->num_registered = model.NumRegImages();
  run->num_points = model.NumPoints3D();
  run->mean_track_length = model.ComputeMeanTrackLength();
  run->mean_reprojection_error = model.ComputeMeanReprojectionError();
  if (!internal::HasGroundTruthModel(ws)) return;
  ModelComparisonOptions co;
  co.auc_thresholds_deg = {1.0, 3.0, 5.0};
  const ModelComparison c = CompareModels(ReadColmapModel(ws.GtDir()), model, co);
  run->scored = c.aligned;
  run->rotation_error_deg_median = c.rotation_error_deg.median;
  run->rotation_error_deg_max = c.rotation_error_deg.max;
  run->center_error_rel_median = c.center_error_rel.median;
  run->auc_1deg = c.auc[0];
  run->auc_3deg = c.auc[1];
  run->auc_5deg = c.auc[2];
}

ComparedRun RunOursToSparse(const ReconstructOptions& options, Workspace* ws_out,
                            ReconstructResult* result) {
  ReconstructOptions ro = options;
  ro.pipeline.only.clear();
  ro.pipeline.from.clear();
  ro.pipeline.skip = {"features"};  // first the input: a scene is rendered unless up to date
  Reconstruct(ro);
  ro.pipeline.skip = {"stereo", "hull"};
  ro.pipeline.from = "features";  // then timed afresh
  const ReconstructResult rr = Reconstruct(ro);
  const Workspace ws = Workspace::Open(ro.workspace);
  ComparedRun ours = SummarizeOurSparseRun("mvrecon", rr, ws);
  if (ws_out != nullptr) *ws_out = ws;
  if (result != nullptr) *result = rr;
  return ours;
}

ComparedRun SummarizeOurSparseRun(const std::string& name, const ReconstructResult& rr,
                                  const Workspace& ws) {
  ComparedRun ours;
  ours.name = name;
  for (const StageReport& s : rr.reports) {
    if (s.status == StageStatus::kFailed) ours.error += s.name + ": " + s.reason + "; ";
    if (s.status != StageStatus::kRan) continue;
    if (s.name == "features") ours.feature_seconds = s.seconds;
    if (s.name == "matching") ours.matching_seconds = s.seconds;
    if (s.name == "sparse") ours.mapping_seconds = s.seconds;
  }
  ours.total_seconds = ours.feature_seconds + ours.matching_seconds + ours.mapping_seconds;
  ours.num_images = ListImageFiles(ws.ImagesDir()).size();
  const fs::path our_model = fs::path(ws.SparseDir()) / "0";
  if (fs::exists(our_model / "images.txt")) {
    ours.success = true;
    ours.model_dir = our_model.string();
    for (const auto& e : fs::directory_iterator(ws.SparseDir())) {
      ours.num_models += e.is_directory() && IsColmapModelDir(e.path().string());
    }
    ScoreComparedRun(ws, ReadColmapModel(our_model.string()), &ours);
  }
  return ours;
}

ComparedRun ScoreColmapRun(const Workspace& ws, const std::string& name, const ColmapRun& run,
                           size_t num_images) {
  ComparedRun r;
  r.name = name;
  r.success = run.success;
  r.error = run.error;
  r.feature_seconds = run.feature_seconds;
  r.matching_seconds = run.matching_seconds;
  r.mapping_seconds = run.mapping_seconds;
  r.total_seconds = run.total_seconds();
  r.num_images = num_images;
  r.num_models = run.num_models;
  r.model_dir = run.model_dir;
  if (run.success) ScoreComparedRun(ws, ReadColmapModel(run.model_dir), &r);
  return r;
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
  Workspace ws(ro.workspace);
  ReconstructResult rr;
  c.ours = RunOursToSparse(ro, &ws, &rr);

  // COLMAP with matched settings.
  const ColmapOptions co = MatchedColmapOptions(ws, ro, c.ours.num_images,
                                                options.exhaustive_max_images, options.colmap_path);
  LogInfo("colmap-compare: running COLMAP ({} matching, {} threads)", co.matcher, co.num_threads);
  const ColmapRun run =
      RunColmap(ws.ImagesDir(), (fs::path(options.out_dir) / "colmap").string(), co);
  c.colmap = ScoreColmapRun(ws, "colmap", run, c.ours.num_images);
  if (c.ours.total_seconds > 0) c.speedup = c.colmap.total_seconds / c.ours.total_seconds;

  c.markdown_path = (fs::path(options.out_dir) / "comparison.md").string();
  c.json_path = (fs::path(options.out_dir) / "comparison.json").string();
  nlohmann::json j = {{"input", ro.input},
                      {"mvrecon", internal::ComparedRunToJson(c.ours)},
                      {"colmap", internal::ComparedRunToJson(c.colmap)},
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

std::string FormatComparedRuns(const std::vector<const ComparedRun*>& runs,
                               const std::vector<std::string>& headers) {
  MVR_CHECK(runs.size() == headers.size() && !runs.empty());
  std::string s = "|";
  std::string rule = "|---|";
  for (const std::string& h : headers) {
    s += " | " + h;
    rule += "---:|";
  }
  s += " |\n" + rule + "\n";
  auto row = [&](const std::string& name, const std::function<std::string(const ComparedRun&)>& f) {
    s += "| " + name;
    for (const ComparedRun* r : runs) s += " | " + f(*r);
    s += " |\n";
  };
  auto f = [](double v, const char* spec) { return fmt::format(fmt::runtime(spec), v); };
  // Scores of a side that has no aligned model are shown as "-", figures of a side that did not
  // run as "-".
  auto scored = [&](double ComparedRun::*field, double scale, const char* spec) {
    return [=](const ComparedRun& r) { return r.scored ? f(scale * (r.*field), spec) : "-"; };
  };
  auto ran = [&](double ComparedRun::*field, const char* spec) {
    return [=](const ComparedRun& r) { return r.ran ? f(r.*field, spec) : "-"; };
  };
  row("status", [](const ComparedRun& r) {
    return std::string(!r.ran ? "not run" : r.success ? "ok" : "failed");
  });
  row("registered images", [](const ComparedRun& r) {
    return r.ran ? fmt::format("{} / {}", r.num_registered, r.num_images) : "-";
  });
  row("models", [](const ComparedRun& r) { return r.ran ? std::to_string(r.num_models) : "-"; });
  bool any_scored = false;
  for (const ComparedRun* r : runs) any_scored |= r->scored;
  if (any_scored) {
    row("rotation error, median [deg]",
        scored(&ComparedRun::rotation_error_deg_median, 1, "{:.4f}"));
    row("rotation error, max [deg]", scored(&ComparedRun::rotation_error_deg_max, 1, "{:.4f}"));
    row("centre error, median [% of extent]",
        scored(&ComparedRun::center_error_rel_median, 100, "{:.4f}"));
    row("relative pose AUC@1deg", scored(&ComparedRun::auc_1deg, 1, "{:.4f}"));
    row("relative pose AUC@3deg", scored(&ComparedRun::auc_3deg, 1, "{:.4f}"));
    row("relative pose AUC@5deg", scored(&ComparedRun::auc_5deg, 1, "{:.4f}"));
  }
  row("3-D points",
      [](const ComparedRun& r) { return r.ran ? std::to_string(r.num_points) : "-"; });
  row("mean track length", ran(&ComparedRun::mean_track_length, "{:.2f}"));
  row("mean reprojection error [px]", ran(&ComparedRun::mean_reprojection_error, "{:.3f}"));
  row("features [s]", ran(&ComparedRun::feature_seconds, "{:.2f}"));
  row("matching + verification [s]", ran(&ComparedRun::matching_seconds, "{:.2f}"));
  row("mapping [s]", ran(&ComparedRun::mapping_seconds, "{:.2f}"));
  row("total [s]", ran(&ComparedRun::total_seconds, "{:.2f}"));
  if (runs.size() > 1) {
    const ComparedRun& first = *runs[0];
    row("speed ratio " + headers[0] + " / this", [&](const ComparedRun& r) -> std::string {
      if (&r == &first) return "1";
      if (!first.success || !r.success || first.total_seconds <= 0) return "-";
      return f(r.total_seconds / first.total_seconds, "{:.1f}x");
    });
  }
  return s;
}

std::string FormatColmapComparison(const ColmapComparison& c) {
  const ComparedRun& a = c.ours;
  const ComparedRun& b = c.colmap;
  std::string s = FormatComparedRuns({&a, &b}, {"mvrecon", "COLMAP 3.8"});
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
