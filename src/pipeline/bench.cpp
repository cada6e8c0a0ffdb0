#include "mvr/pipeline/bench.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/cpu.h"
#include "mvr/io/colmap_features.h"

#include "bench_scaling.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/pipeline/colmap_compare.h"
#include "mvr/pipeline/colmap_matcher.h"
#include "mvr/pipeline/colmap_runner.h"
#include "mvr/pipeline/feature_evaluation.h"
#include "mvr/pipeline/hull_controller.h"
#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/report.h"
#include "mvr/pipeline/stereo_dataset.h"
#include "mvr/pipeline/workspace.h"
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
          row.ok &= s.status == StageStatus::kRan;
        }
        const auto* sparse = std::get_if<SparseResult>(&s.result);
        if (sparse && sparse->truth) {
          const SparseResult::Truth& t = *sparse->truth;
          row.error = t.rotation_error_deg_median;
          row.ok &= t.registered_share >= 1.0;
          row.notes =
              fmt::format("registered {:.0f}%, AUC@3deg {:.3f}, centre error {:.4f}%",
                          100 * t.registered_share, t.auc_3deg, 100 * t.center_error_rel_median);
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

// One table cell: no line breaks, no column separators.
std::string Cell(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r' || c == '|') c = ' ';
  }
  if (s.size() > 160) s = s.substr(0, 157) + "...";
  return s;
}

// The first camera line of DIR/gt/cameras.txt: the known intrinsics of a real-photo dataset.
Camera FirstGroundTruthCamera(const std::string& gt_dir) {
  const std::string path = (fs::path(gt_dir) / "cameras.txt").string();
  std::istringstream in(ReadFileToString(path));
  std::string line;
  for (int line_number = 1; std::getline(in, line); ++line_number) {
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    std::istringstream fields(line);
    camera_t id = 0;
    if (!(fields >> id)) throw InputError(path, line_number, "CAMERA_ID", "not a camera id");
    const Reconstruction gt = ReadColmapTextPoses(gt_dir);  // parses and checks every line
    MVR_CHECK(gt.Cameras().count(id) == 1);
    return gt.GetCamera(id);
  }
  throw InputError(path, 0, "", "no camera line");
}

std::string DatasetName(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

// The first line of an error and, when it has more, its last non-empty line (a log's tail ends
// with the reason).
std::string BriefError(const std::string& e) {
  const size_t first_end = e.find('\n');
  if (first_end == std::string::npos) return e;
  size_t last_end = e.find_last_not_of("\n\r \t");
  const size_t last_start = e.rfind('\n', last_end);
  if (last_end == std::string::npos || last_start < first_end) return e.substr(0, first_end);
  return e.substr(0, first_end) + " ... " + e.substr(last_start + 1, last_end - last_start);
}

ComparedRun NotRun(const std::string& name, const std::string& why, size_t num_images) {
  ComparedRun r;
  r.name = name;
  r.ran = false;
  r.error = why;
  r.num_images = num_images;
  return r;
}

void WriteDatasetBench(const BenchOptions& o, const std::string& colmap42,
                       const std::vector<DatasetBench>& datasets, BenchResult* result) {
  nlohmann::json list = nlohmann::json::array();
  for (const DatasetBench& d : datasets) {
    nlohmann::json runs = nlohmann::json::array();
    nlohmann::json ratio = nlohmann::json::object();
    const ComparedRun& ours = d.runs.front();
    for (const ComparedRun& r : d.runs) {
      runs.push_back(internal::ComparedRunToJson(r));
      if (&r != &ours && ours.success && r.success && ours.total_seconds > 0) {
        ratio[r.name] = r.total_seconds / ours.total_seconds;
      }
    }
    list.push_back({{"name", d.name},
                    {"path", d.path},
                    {"num_images", d.num_images},
                    {"camera", d.camera},
                    {"runs", runs},
                    {"speed_ratio_mvrecon_over_peer", ratio},
                    {"notes", d.notes}});
  }
  const nlohmann::json j = {
      {"mode", "datasets"},           {"cpu", CpuIsaSummary()},
      {"isa", IsaName(IsaInUse())},   {"intrinsics", o.unknown_intrinsics ? "unknown" : "known"},
      {"num_threads", o.num_threads}, {"seed", o.seed},
      {"colmap42", colmap42},         {"datasets", list}};
  result->json_path = (fs::path(o.out_dir) / "bench.json").string();
  result->markdown_path = (fs::path(o.out_dir) / "bench.md").string();
  WriteStringAtomic(result->json_path, j.dump(2) + "\n");
  WriteStringAtomic(result->markdown_path, FormatDatasetBench(o, colmap42, datasets));
}

// mvrecon's matching (features only given) or mapper alone on another program's features and
// verified matches, written into a fresh workspace beside ours: the input stage first, then the
// imported files in place of the stages they stand for, then the stages after them. The image
// sizes come from our own feature files (the same images).
ComparedRun RunOursOnImported(const ReconstructOptions& base, const Workspace& ours,
                              const std::string& workspace, const std::string& name,
                              const std::map<std::string, FeatureSet>& features,
                              const MatchSet* matches) {
  ReconstructOptions ro = base;
  ro.workspace = workspace;
  ro.pipeline = PipelineOptions();
  ro.pipeline.skip = {"features"};
  Reconstruct(ro);
  const Workspace ws = Workspace::Open(workspace);
  const std::vector<std::string> names = ReadMatchFile(ours.MatchFilePath()).image_names;
  fs::create_directories(ws.FeaturesDir());
  for (const std::string& image : names) {
    const auto it = features.find(image);
    if (it == features.end()) throw InputError(name, "no imported features of " + image);
    FeatureSet f = it->second;
    const FeatureSet mine = ReadFeatureFile(ours.FeaturePath(image));
    f.image_width = mine.image_width;
    f.image_height = mine.image_height;
    WriteFeatureFile(ws.FeaturePath(image), f);
  }
  if (matches != nullptr) {
    fs::create_directories(ws.MatchesDir());
    WriteMatchFile(ws.MatchFilePath(), *matches);
  }
  ro.pipeline = PipelineOptions();
  ro.pipeline.skip = {"stereo", "hull"};
  ro.pipeline.only = matches != nullptr ? std::vector<std::string>{"sparse"}
                                        : std::vector<std::string>{"matching", "sparse"};
  return SummarizeOurSparseRun(name, Reconstruct(ro), ws);
}

// The stage swaps with COLMAP 4.2 (BenchOptions::ablation), after the normal sides: which
// program's features, matches and mapper make the difference. The imported stages' times are
// those of the program that made them.
void AddAblationSides(const Workspace& ws, const ReconstructOptions& ro, const ColmapOptions& co,
                      const std::string& python42, uint64_t seed, const fs::path& runs,
                      DatasetBench* d, Progress* progress) {
  const fs::path dir = runs / "ablation";
  fs::create_directories(dir);
  const ComparedRun mine = d->runs.front();  // a copy: runs grows below
  // mvrecon's features and verified matches in COLMAP's text formats.
  const fs::path feature_text = dir / "mvrecon-features";
  const fs::path match_list = dir / "mvrecon-matches.txt";
  bool exported = false;
  if (mine.success) {
    fs::create_directories(feature_text);
    const MatchSet matches = ReadMatchFile(ws.MatchFilePath());
    for (const std::string& image : matches.image_names) {
      WriteColmapFeatureText((feature_text / (image + ".txt")).string(),
                             ReadFeatureFile(ws.FeaturePath(image)));
    }
    WriteColmapMatchList(match_list.string(), matches, /*verified=*/true);
    exported = true;
  }
  struct Swap {
    std::string name, header, mapper;
    bool matches;
  };
  const std::vector<Swap> into_colmap = {
      {"mvrecon-features+colmap42-incremental", "mvrecon features, COLMAP 4.2 matching + inc.",
       "incremental", false},
      {"mvrecon-matches+colmap42-incremental", "mvrecon matches, COLMAP 4.2 inc.", "incremental",
       true},
      {"mvrecon-matches+colmap42-global", "mvrecon matches, COLMAP 4.2 global", "global", true}};
  for (const Swap& w : into_colmap) {
    d->headers.push_back(w.header);
    if (!exported) {
      d->runs.push_back(
          NotRun(w.name, "mvrecon built no model to take stages from", d->num_images));
      continue;
    }
    LogInfo("bench {}: ablation, {}", d->name, w.header);
    Colmap42Options c42;
    c42.settings = co;
    c42.python_path = python42;
    c42.mapper = w.mapper;
    c42.seed = seed;
    c42.features_from = feature_text.string();
    if (w.matches) c42.matches_from = match_list.string();
    const ColmapRun run = RunColmap42(ws.ImagesDir(), (dir / w.name).string(), c42);
    ComparedRun r = ScoreColmapRun(ws, w.name, run, d->num_images);
    // The imported stages took mvrecon's time.
    r.feature_seconds = mine.feature_seconds;
    if (w.matches) r.matching_seconds = mine.matching_seconds + r.matching_seconds;
    r.total_seconds = r.feature_seconds + r.matching_seconds + r.mapping_seconds;
    d->runs.push_back(r);
    progress->Advance();
  }
  // COLMAP 4.2's features and verified matches (its incremental side's database) into mvrecon.
  const fs::path db = runs / "colmap42-incremental" / "database.db";
  ComparedRun colmap_inc;
  for (const ComparedRun& r : d->runs) {
    if (r.name == "colmap42-incremental") colmap_inc = r;
  }
  const bool have_db = mine.success && colmap_inc.name == "colmap42-incremental" && fs::exists(db);
  std::map<std::string, FeatureSet> colmap_features;
  MatchSet colmap_matches;
  if (have_db) {
    colmap_features = ReadColmapDatabaseFeatures(db.string());
    colmap_matches =
        ReadColmapDatabaseMatches(db.string(), ReadMatchFile(ws.MatchFilePath()).image_names);
  }
  const double colmap_features_s = colmap_inc.feature_seconds;
  const double colmap_matching_s = colmap_inc.matching_seconds;
  for (const bool with_matches : {false, true}) {
    const std::string name =
        with_matches ? "colmap42-matches+mvrecon" : "colmap42-features+mvrecon";
    d->headers.push_back(with_matches ? "COLMAP 4.2 matches, mvrecon mapper"
                                      : "COLMAP 4.2 features, mvrecon matching + mapper");
    if (!have_db) {
      d->runs.push_back(
          NotRun(name, "no COLMAP 4.2 incremental database to take stages from", d->num_images));
      continue;
    }
    LogInfo("bench {}: ablation, {}", d->name, d->headers.back());
    ComparedRun r;
    try {
      r = RunOursOnImported(ro, ws, (dir / name).string(), name, colmap_features,
                            with_matches ? &colmap_matches : nullptr);
    } catch (const std::exception& e) {
      r = NotRun(name, e.what(), d->num_images);
      r.ran = true;
    }
    r.feature_seconds = colmap_features_s;
    if (with_matches) r.matching_seconds = colmap_matching_s;
    r.total_seconds = r.feature_seconds + r.matching_seconds + r.mapping_seconds;
    d->runs.push_back(r);
    progress->Advance();
  }
}

DatasetBench BenchDataset(const std::string& dir, const BenchOptions& o,
                          const std::string& python42, const std::string& why42, bool colmap38,
                          Progress* progress) {
  DatasetBench d;
  d.path = fs::absolute(dir).string();
  d.name = DatasetName(dir);
  const fs::path gt = fs::path(dir) / "gt";
  if (!fs::is_directory(fs::path(dir) / "images") || !fs::exists(gt / "cameras.txt") ||
      !fs::exists(gt / "images.txt")) {
    throw InputError(dir, "a dataset folder needs images/ and gt/ (cameras.txt, images.txt)");
  }
  const fs::path runs = fs::path(o.out_dir) / "runs" / d.name;
  ReconstructOptions ro;
  ro.input = dir;
  ro.workspace = (runs / "mvrecon").string();
  ro.num_threads = o.num_threads;
  ro.seed = o.seed;
  d.camera = "unknown";
  if (!o.unknown_intrinsics) {
    const Camera c = FirstGroundTruthCamera(gt.string());
    ro.camera_model = c.ModelName();
    ro.camera_params = c.ParamsToString();  // every digit
    d.camera =
        fmt::format("{} {}x{} {:g}", ro.camera_model, c.width, c.height, fmt::join(c.params, ","));
  }
  Workspace ws = ResolveWorkspace(ro);
  d.num_images = ListImageFiles(ws.ImagesDir()).size();
  if (o.unknown_intrinsics && internal::ReadManifest(ws).value("known_intrinsics", false)) {
    d.notes.push_back("the manifest declares known intrinsics: mvrecon reads them from it");
  }

  LogInfo("bench {}: mvrecon, features -> sparse ({} images, intrinsics {})", d.name, d.num_images,
          d.camera);
  ComparedRun ours;
  try {
    ours = RunOursToSparse(ro, &ws);
  } catch (const std::exception& e) {
    ours = ComparedRun();
    ours.name = "mvrecon";
    ours.num_images = d.num_images;
    ours.error = e.what();
  }
  d.runs.push_back(ours);
  d.headers.push_back("mvrecon");
  progress->Advance();

  ColmapOptions co = MatchedColmapOptions(ws, ro, d.num_images, 40, o.colmap_path);
  if (o.unknown_intrinsics) {  // COLMAP's own guess, refined (as without a manifest)
    co.camera_model = "SIMPLE_RADIAL";
    co.camera_params.clear();
    co.refine_intrinsics = true;
  }
  for (const std::string mapper : {"incremental", "global"}) {
    const std::string name = "colmap42-" + mapper;
    d.headers.push_back("COLMAP 4.2 " + mapper);
    if (python42.empty()) {
      d.runs.push_back(NotRun(name, why42, d.num_images));
    } else if (co.matcher != "exhaustive") {
      d.runs.push_back(NotRun(name,
                              "more than 40 images: scripts/colmap42.py matches "
                              "exhaustively only",
                              d.num_images));
    } else {
      LogInfo("bench {}: COLMAP 4.2 {} ({} threads)", d.name, mapper, co.num_threads);
      Colmap42Options c42;
      c42.settings = co;
      c42.python_path = python42;
      c42.mapper = mapper;
      c42.seed = o.seed;
      const ColmapRun run = RunColmap42(ws.ImagesDir(), (runs / name).string(), c42);
      d.runs.push_back(ScoreColmapRun(ws, name, run, d.num_images));
    }
    progress->Advance();
  }
  d.headers.push_back("COLMAP 3.8");
  if (colmap38) {
    LogInfo("bench {}: COLMAP 3.8 ({} matching, {} threads)", d.name, co.matcher, co.num_threads);
    const ColmapRun run = RunColmap(ws.ImagesDir(), (runs / "colmap38").string(), co);
    d.runs.push_back(ScoreColmapRun(ws, "colmap38", run, d.num_images));
  } else {
    d.runs.push_back(NotRun(
        "colmap38", o.colmap ? "'" + o.colmap_path + " help' failed" : "left out (--no-colmap)",
        d.num_images));
  }
  progress->Advance();
  if (o.ablation) {
    if (python42.empty() || co.matcher != "exhaustive") {
      d.notes.push_back("ablation left out: it needs COLMAP 4.2 with exhaustive matching");
    } else {
      AddAblationSides(ws, ro, co, python42, o.seed, runs, &d, progress);
    }
  }
  for (const ComparedRun& r : d.runs) {
    if (!r.error.empty()) d.notes.push_back(r.name + ": " + BriefError(r.error));
  }
  return d;
}

BenchResult RunDatasetBench(const BenchOptions& o) {
  std::string why42;
  const std::string python42 = FindColmap42Python(o.colmap42_python, &why42);
  const std::string colmap42 =
      python42.empty() ? "absent: " + why42 : "pycolmap 4.2.1, " + python42;
  if (python42.empty()) LogWarning("bench: COLMAP 4.2 left out: {}", why42);
  const bool colmap38 = o.colmap && ColmapAvailable(o.colmap_path);
  if (o.colmap && !colmap38)
    LogWarning("bench: COLMAP 3.8 ({}) cannot be run; left out", o.colmap_path);
  BenchResult result;
  Progress progress("bench datasets (sides)", (o.ablation ? 9 : 4) * o.datasets.size());
  for (const std::string& dir : o.datasets) {
    result.datasets.push_back(BenchDataset(dir, o, python42, why42, colmap38, &progress));
    // Written after every dataset: a killed run keeps what it measured.
    WriteDatasetBench(o, colmap42, result.datasets, &result);
  }
  return result;
}

}  // namespace

void BenchOptions::Check() const {
  MVR_CHECK_OPTION(!out_dir.empty(), "out", "give the output folder");
  MVR_CHECK_OPTION(!scenes.empty() || !datasets.empty(), "scenes", "give at least one scene");
  MVR_CHECK_OPTION(!unknown_intrinsics || !datasets.empty(), "unknown-intrinsics",
                   "only with --datasets");
  MVR_CHECK_OPTION(!ablation || !datasets.empty(), "ablation", "only with --datasets");
  MVR_CHECK_OPTION(!scaling || datasets.empty(), "scaling", "either --scaling or --datasets");
  MVR_CHECK_OPTION(!scaling || !scaling_views.empty(), "scaling-views", "give at least one size");
  for (const int v : scaling_views)
    MVR_CHECK_OPTION(v >= 20 && v <= 100000, "scaling-views", "sizes must be in 20..100000");
}

std::string FormatDatasetBench(const BenchOptions& o, const std::string& colmap42,
                               const std::vector<DatasetBench>& datasets) {
  std::string s = "# mvrecon bench: real photographs against COLMAP\n\n";
  s += "Machine: " + CpuIsaSummary() + ".\n";
  s += o.unknown_intrinsics
           ? "Intrinsics: unknown to every side (mvrecon's own guess; COLMAP: SIMPLE_RADIAL from "
             "its focal-length guess, refined).\n"
           : "Intrinsics: known, the first camera of gt/cameras.txt, given to every side and held "
             "fixed.\n";
  s += fmt::format(
      "Threads: {}; seed {}; features: SIFT, up to 8192 per image; exhaustive matching up to 40 "
      "images. Errors after a similarity alignment of the camera centres to gt/ (the same "
      "scoring for every side). COLMAP 4.2: {}.\n",
      o.num_threads > 0 ? std::to_string(o.num_threads) : "all", o.seed, colmap42);
  for (const DatasetBench& d : datasets) {
    s += fmt::format("\n## {} ({} images; camera {})\n\n", d.name, d.num_images, d.camera);
    std::vector<const ComparedRun*> runs;
    for (const ComparedRun& r : d.runs) runs.push_back(&r);
    s += FormatComparedRuns(runs, d.headers);
    if (!d.notes.empty()) {
      s += "\n";
      for (const std::string& n : d.notes) s += "* " + Cell(n) + "\n";
    }
  }
  return s;
}

BenchResult RunBench(const BenchOptions& o) {
  o.Check();
  fs::create_directories(o.out_dir);
  if (!o.datasets.empty()) return RunDatasetBench(o);
  if (o.scaling) return internal::RunScalingBench(o);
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
    nlohmann::json rows = nlohmann::json::array();
    for (const BenchRow& r : result.rows) rows.push_back(RowToJson(r));
    const nlohmann::json j = {{"mode", "scenes"},
                              {"cpu", CpuIsaSummary()},
                              {"isa", IsaName(IsaInUse())},
                              {"num_threads", o.num_threads},
                              {"seed", o.seed},
                              {"rows", rows}};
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

std::string FormatBenchTable(const std::vector<BenchRow>& rows) {
  std::string s = "Machine: " + CpuIsaSummary() + ".\n\n";
  s += "| scene | task | method | setting | ok | time [s] | error | value | notes |\n"
       "|---|---|---|---|---|---:|---|---:|---|\n";
  for (const BenchRow& r : rows) {
    s += fmt::format("| {} | {} | {} | {} | {} | {:.3f} | {} | {:.4g} | {} |\n", r.scene, r.task,
                     r.method, r.setting, r.ok ? "yes" : "NO", r.seconds, r.error_name, r.error,
                     Cell(r.notes));
  }
  return s;
}

}  // namespace mvr
