#include "mvr/pipeline/bench.h"

#include <algorithm>
#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/hull/run_hull.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "mvr/pipeline/colmap_compare.h"
#include "mvr/pipeline/colmap_runner.h"
#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/report.h"
#include "mvr/stereo/stereo_evaluation.h"
#include "mvr/synth/renderer.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

struct SfmSetting {
  std::string label;
  std::string config;  // JSON of stage sections
};

std::vector<SfmSetting> SfmSettings(bool quick) {
  std::vector<SfmSetting> s = {
      {"sift 8192, auto matcher, auto pairs", "{}"},
      {"sift 2000", R"({"features": {"max_features": 2000}})"},
      {"opencv-sift 8192", R"({"features": {"detector": "opencv-sift"}})"},
      {"sift 2000, flann",
       R"({"features": {"max_features": 2000}, "matching": {"matcher": "flann"}})"},
      {"sift 4000, sequential pairs",
       R"({"features": {"max_features": 4000}, "matching": {"pairs": "sequential"}})"},
      {"sift 4000, COLMAP-style local BA",
       R"({"features": {"max_features": 4000}, "sparse": {"local_ba": "local_images"}})"},
      {"harris 4000", R"({"features": {"detector": "harris", "max_features": 4000}})"},
  };
  if (quick) s.resize(2);
  return s;
}

nlohmann::json ReadJsonFile(const std::string& path) {
  return nlohmann::json::parse(ReadFileToString(path), nullptr, true, true);
}

void RunSfmSweep(const std::string& scene, const std::string& dataset, const BenchOptions& o,
                 std::vector<BenchRow>* rows) {
  const fs::path runs = fs::path(o.out_dir) / "runs" / scene;
  const std::vector<SfmSetting> settings = SfmSettings(o.quick);
  for (size_t i = 0; i < settings.size(); ++i) {
    BenchRow row;
    row.scene = scene;
    row.task = "sfm";
    row.setting = settings[i].label;
    row.method = settings[i].label.rfind("opencv", 0) == 0 ? "mvrecon + opencv-sift" : "mvrecon";
    row.error_name = "rotation error median [deg]";
    const std::string config = (runs / fmt::format("config-{}.json", i)).string();
    fs::create_directories(runs);
    WriteStringAtomic(config, settings[i].config + "\n");
    ReconstructOptions ro;
    ro.input = dataset;
    ro.workspace = (runs / fmt::format("run-{}", i)).string();
    ro.config_file = config;
    ro.num_threads = o.num_threads;
    ro.seed = o.seed;
    ro.pipeline.skip = {"stereo", "hull"};
    ro.pipeline.force = true;
    LogInfo("bench {} sfm: {}", scene, row.setting);
    try {
      const ReconstructResult r = Reconstruct(ro);
      row.ok = true;
      for (const StageReport& s : r.reports) {
        if (s.name == "features" || s.name == "matching" || s.name == "sparse") {
          row.seconds += s.seconds;
          row.ok &= s.status == "ran";
        }
        if (s.name == "sparse" && s.errors.count("rotation_error_deg_median")) {
          row.error = s.errors.at("rotation_error_deg_median");
          const double share = s.errors.at("registered_share");
          row.ok &= share >= 1.0;
          row.notes =
              fmt::format("registered {:.0f}%, AUC@3deg {:.3f}, centre error {:.4f}%", 100 * share,
                          s.errors.at("auc_3deg"), 100 * s.errors.at("center_error_rel_median"));
        }
      }
    } catch (const std::exception& e) {
      row.notes = e.what();
    }
    rows->push_back(row);
  }
  if (!o.colmap) return;
  BenchRow row;
  row.scene = scene;
  row.task = "sfm";
  row.method = "colmap";
  row.error_name = "rotation error median [deg]";
  const nlohmann::json manifest = ReadJsonFile(dataset + "/manifest.json");
  const size_t n = manifest.value("num_images", 0);
  ReconstructOptions ro;
  ro.num_threads = o.num_threads;
  const Workspace ws(runs.string(), WorkspaceInput::Below(dataset));
  const ColmapOptions co = MatchedColmapOptions(ws, ro, n, 40, o.colmap_path);
  row.setting = fmt::format("CPU SIFT 8192, {} matching", co.matcher);
  LogInfo("bench {} sfm: colmap ({})", scene, row.setting);
  const ColmapRun run = RunColmap(dataset + "/images", (runs / "colmap").string(), co);
  row.seconds = run.total_seconds();
  if (run.success) {
    ComparedRun scored;
    ScoreComparedRun(ws, ReadColmapModel(run.model_dir), &scored);
    row.error = scored.rotation_error_deg_median;
    row.ok = scored.scored && scored.num_registered == n;
    row.notes = fmt::format("registered {:.0f}%, AUC@3deg {:.3f}, centre error {:.4f}%",
                            100.0 * scored.num_registered / std::max<size_t>(n, 1), scored.auc_3deg,
                            100 * scored.center_error_rel_median);
  } else {
    row.notes = run.error.substr(0, 200);
  }
  rows->push_back(row);
}

void RunStereoSweep(const std::string& scene, const std::string& dataset, const BenchOptions& o,
                    std::vector<BenchRow>* rows) {
  StereoEvaluationOptions so;
  so.match.num_threads = o.num_threads > 0 ? o.num_threads : 2;
  so.repetitions = o.quick ? 1 : 3;
  LogInfo("bench {} stereo ({} threads)", scene, so.match.num_threads);
  const StereoEvaluation e = EvaluateStereoDataset(dataset, so);
  for (const StereoVariantResult& r : e.mean) {
    BenchRow row;
    row.scene = scene;
    row.task = "stereo";
    row.setting = r.label + fmt::format(", {} threads", e.num_threads);
    row.method = r.label.rfind("opencv", 0) == 0 ? r.label : "mvrecon sgm";
    row.ok = true;
    row.seconds = r.compute_ms / 1000.0;
    row.error_name = "bad-2 (non-occluded)";
    row.error = r.metrics.bad2;
    row.notes =
        fmt::format("EPE {:.3f} px, coverage {:.3f}, per pair", r.metrics.epe, r.metrics.coverage);
    rows->push_back(row);
  }
}

void RunHullSweep(const std::string& scene, const std::string& dataset, const BenchOptions& o,
                  std::vector<BenchRow>* rows) {
  const std::vector<int> resolutions =
      o.quick ? std::vector<int>{128} : std::vector<int>{64, 128, 256};
  const std::vector<int> views = o.quick ? std::vector<int>{0} : std::vector<int>{6, 12, 0};
  for (int res : resolutions) {
    for (int v : views) {
      HullRunOptions h;
      h.model_dir = dataset + "/gt";
      h.masks_dir = dataset + "/masks";
      h.images_dir = dataset + "/images";
      h.truth_mesh = dataset + "/gt/object_mesh.ply";
      h.out_dir =
          (fs::path(o.out_dir) / "runs" / scene / fmt::format("hull-{}-{}", res, v)).string();
      h.color = false;
      h.check_silhouettes = false;
      h.max_views = v;
      h.carving.resolution = res;
      h.carving.num_threads = o.num_threads;
      BenchRow row;
      row.scene = scene;
      row.task = "hull";
      row.method = "mvrecon hull";
      row.error_name = "1 - IoU";
      try {
        const HullRunSummary s = RunHull(h);
        row.setting = fmt::format("{}^3, {} views", res, s.num_views);
        row.ok = s.evaluated;
        row.seconds = s.time_hull_s + s.time_surface_s;
        row.error = 1.0 - s.evaluation.iou;
        row.notes = fmt::format("containment {:.4f}, Chamfer {:.4f} of the size",
                                s.evaluation.containment, s.evaluation.chamfer_mean_rel);
      } catch (const std::exception& e) {
        row.setting = fmt::format("{}^3, {} views", res, v);
        row.notes = e.what();
      }
      rows->push_back(row);
    }
  }
}

nlohmann::json RowToJson(const BenchRow& r) {
  return {{"scene", r.scene},           {"task", r.task},   {"setting", r.setting},
          {"method", r.method},         {"ok", r.ok},       {"seconds", r.seconds},
          {"error_name", r.error_name}, {"error", r.error}, {"notes", r.notes}};
}

// Points not dominated by another (faster and at most as wrong), sorted by time.
std::vector<Eigen::Vector2d> ParetoFront(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Eigen::Vector2d> front;
  for (const Eigen::Vector2d& q : p) {
    if (front.empty() || q.y() < front.back().y()) front.push_back(q);
  }
  return front;
}

std::string BenchHtml(const std::vector<BenchRow>& rows) {
  std::map<std::pair<std::string, std::string>, std::vector<const BenchRow*>> groups;
  for (const BenchRow& r : rows) groups[{r.scene, r.task}].push_back(&r);
  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::string body = "<h1>mvrecon bench: time against error</h1>\n";
  for (const auto& [key, group] : groups) {
    std::map<std::string, ChartSeries> by_method;
    std::vector<Eigen::Vector2d> all;
    for (const BenchRow* r : group) {
      if (!r->ok) continue;
      ChartSeries& s = by_method[r->method];
      s.label = r->method;
      s.connect = false;
      s.points.emplace_back(std::max(r->seconds, 1e-4), std::max(r->error, 1e-6));
      s.point_labels.push_back(r->setting);
      all.push_back(s.points.back());
    }
    std::vector<ChartSeries> series;
    int c = 0;
    for (auto& [m, s] : by_method) {
      s.color = colors[c++ % 6];
      series.push_back(s);
    }
    ChartSeries front;
    front.label = "Pareto front";
    front.color = "#888888";
    front.markers = false;
    front.points = ParetoFront(all);
    if (front.points.size() > 1) series.push_back(front);
    ChartOptions o;
    o.title = key.first + " / " + key.second;
    o.x_label = "seconds (log)";
    o.y_label = group.front()->error_name + " (log)";
    o.log_x = o.log_y = true;
    body += "<h2>" + HtmlEscape(o.title) + "</h2>\n";
    if (!series.empty()) body += SvgChart(series, o);
  }
  body += "<h2>Table</h2>\n<pre>" + HtmlEscape(FormatBenchTable(rows)) + "</pre>\n";
  return "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>mvrecon bench</title>"
         "<style>body{font-family:sans-serif;margin:2em}</style></head><body>\n" +
         body + "</body></html>\n";
}

}  // namespace

void BenchOptions::Check() const {
  MVR_CHECK_OPTION(!out_dir.empty(), "out", "give the output folder");
  MVR_CHECK_OPTION(!scenes.empty(), "scenes", "give at least one scene");
}

BenchResult RunBench(const BenchOptions& o) {
  o.Check();
  fs::create_directories(o.out_dir);
  const bool colmap = o.colmap && ColmapAvailable(o.colmap_path);
  if (o.colmap && !colmap) LogWarning("bench: COLMAP ({}) cannot be run; left out", o.colmap_path);
  BenchOptions opts = o;
  opts.colmap = colmap;
  BenchResult result;
  Progress progress("bench", o.scenes.size());
  for (const std::string& scene : o.scenes) {
    // A scene name or a scene file: rows and run folders are labelled by the file's stem.
    const std::string name = fs::path(scene).stem().string();
    const std::string dataset = EnsureSceneRendered(ResolveSceneFile(scene), o.seed,
                                                    (fs::path(o.out_dir) / "scenes").string());
    const nlohmann::json manifest = ReadJsonFile(dataset + "/manifest.json");
    if (manifest.value("has_stereo_pairs", false)) {
      RunStereoSweep(name, dataset, opts, &result.rows);
    } else {
      RunSfmSweep(name, dataset, opts, &result.rows);
    }
    if (manifest.value("has_masks", false) && fs::exists(dataset + "/gt/object_mesh.ply")) {
      RunHullSweep(name, dataset, opts, &result.rows);
    }
    // Written after every scene: a killed run keeps what it measured.
    nlohmann::json j = nlohmann::json::array();
    for (const BenchRow& r : result.rows) j.push_back(RowToJson(r));
    result.json_path = (fs::path(o.out_dir) / "bench.json").string();
    result.markdown_path = (fs::path(o.out_dir) / "bench.md").string();
    result.html_path = (fs::path(o.out_dir) / "bench.html").string();
    WriteStringAtomic(result.json_path, j.dump(2) + "\n");
    WriteStringAtomic(result.markdown_path, FormatBenchTable(result.rows));
    WriteStringAtomic(result.html_path, BenchHtml(result.rows));
    progress.Advance();
  }
  return result;
}

namespace {
// One table cell: no line breaks, no column separators.
std::string Cell(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r' || c == '|') c = ' ';
  }
  if (s.size() > 160) s = s.substr(0, 157) + "...";
  return s;
}
}  // namespace

std::string FormatBenchTable(const std::vector<BenchRow>& rows) {
  std::string s =
      "| scene | task | method | setting | ok | time [s] | error | value | notes |\n"
      "|---|---|---|---|---|---:|---|---:|---|\n";
  for (const BenchRow& r : rows) {
    s += fmt::format("| {} | {} | {} | {} | {} | {:.3f} | {} | {:.4g} | {} |\n", r.scene, r.task,
                     r.method, r.setting, r.ok ? "yes" : "NO", r.seconds, r.error_name, r.error,
                     Cell(r.notes));
  }
  return s;
}

}  // namespace mvr
