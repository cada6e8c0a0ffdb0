#include "bench_scaling.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/io/atomic_file.h"
#include "mvr/pipeline/colmap_compare.h"
#include "mvr/pipeline/colmap_runner.h"
#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/report.h"
#include "mvr/pipeline/workspace.h"
#include "mvr/synth/renderer.h"
#include "stage_results_json.h"

namespace fs = std::filesystem;

namespace mvr {
namespace internal {
namespace {

const std::vector<std::string> kStages = {"features", "matching", "sparse"};

// datasets-synthetic/street.json with this size and order, written beside the renders: the render
// cache keys on the file's bytes, so every member gets its own folder.
std::string WriteFamilyMember(const std::string& family_file, int views, bool shuffled,
                              const fs::path& dir) {
  nlohmann::json j = nlohmann::json::parse(ReadFileToString(family_file), nullptr, true, true);
  j["num_views"] = views;
  j["order"] = shuffled ? "shuffled" : "sequential";
  fs::create_directories(dir);
  const fs::path file = dir / fmt::format("street-{}{}.json", views, shuffled ? "-shuffled" : "");
  WriteStringAtomic(file.string(), j.dump(1) + "\n");
  return file.string();
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The same reconstruct as in-process, as a child process of o.mvrecon_path; its stage reports
// come back through WS/report.json.
std::vector<StageReport> ReconstructInChild(const ReconstructOptions& ro, const BenchOptions& o) {
  fs::create_directories(ro.workspace);
  const std::string log = ro.workspace + ".log";
  const std::string cmd = fmt::format(
      "{} reconstruct {} --out {} --skip stereo,hull --force --threads {} --seed {} "
      "> {} 2>&1",
      Quote(o.mvrecon_path), Quote(ro.input), Quote(ro.workspace), ro.num_threads, ro.seed,
      Quote(log));
  const int status = std::system(cmd.c_str());
  const std::string report = (fs::path(ro.workspace) / "report.json").string();
  if (!fs::exists(report)) {
    throw Error(
        fmt::format("{} (status {}) wrote no report.json; see {}", o.mvrecon_path, status, log));
  }
  std::vector<StageReport> reports;
  const nlohmann::json parsed = nlohmann::json::parse(ReadFileToString(report));
  for (const nlohmann::json& j : parsed.at("stages")) {
    reports.push_back(internal::StageReportFromJson(j));
  }
  return reports;
}

ScalingRow RunOurs(const std::string& dataset, int views, bool shuffled, const BenchOptions& o) {
  ScalingRow row;
  row.views = views;
  row.order = shuffled ? "unordered" : "ordered";
  ReconstructOptions ro;
  ro.input = dataset;
  ro.workspace =
      (fs::path(o.out_dir) / "runs" / fmt::format("street-{}-{}", views, row.order)).string();
  ro.num_threads = o.num_threads;
  ro.seed = o.seed;
  ro.pipeline.skip = {"stereo", "hull"};
  ro.pipeline.force = true;
  LogInfo("bench scaling: {} views, {}", views, row.order);
  try {
    const std::vector<StageReport> reports =
        o.mvrecon_path.empty() ? Reconstruct(ro).reports : ReconstructInChild(ro, o);
    row.ok = true;
    for (const StageReport& s : reports) {
      if (std::find(kStages.begin(), kStages.end(), s.name) == kStages.end()) continue;
      row.ok &= s.status == StageStatus::kRan;
      row.seconds[s.name] = s.seconds;
      row.peak_memory_mb[s.name] = s.peak_memory_mb;
      if (const auto* m = std::get_if<MatchingResult>(&s.result)) {
        row.pairs_tested = static_cast<double>(m->pairs_tested);
      }
      if (const auto* sparse = std::get_if<SparseResult>(&s.result)) {
        if (sparse->model) row.registered = static_cast<size_t>(sparse->model->registered);
        if (sparse->truth) {
          row.rotation_error_deg_median = sparse->truth->rotation_error_deg_median;
          // The drift follows the image names: a sequence only for ordered input.
          if (!shuffled) row.final_drift_rel = sparse->truth->final_drift_rel;
        }
      }
    }
  } catch (const std::exception& e) {
    row.notes = e.what();
  }
  return row;
}

ScalingRow RunColmap42Size(const std::string& dataset, int views, const std::string& python,
                           const BenchOptions& o) {
  ScalingRow row;
  row.views = views;
  row.order = "ordered";
  row.method = "colmap42-incremental";
  const fs::path runs = fs::path(o.out_dir) / "runs" / fmt::format("street-{}-colmap42", views);
  ReconstructOptions ro;
  ro.num_threads = o.num_threads;
  const Workspace ws(runs.string(), WorkspaceInput::Below(dataset));
  Colmap42Options c42;
  // scripts/colmap42.py matches exhaustively only.
  c42.settings = MatchedColmapOptions(ws, ro, views, views, o.colmap_path);
  c42.python_path = python;
  c42.mapper = "incremental";
  c42.seed = o.seed;
  LogInfo("bench scaling: {} views, COLMAP 4.2 incremental (exhaustive)", views);
  const ColmapRun run = RunColmap42(dataset + "/images", (runs / "colmap42").string(), c42);
  const ComparedRun r = ScoreColmapRun(ws, row.method, run, views);
  row.ok = r.success;
  row.seconds = {{"features", r.feature_seconds},
                 {"matching", r.matching_seconds},
                 {"sparse", r.mapping_seconds}};
  row.pairs_tested = views * (views - 1) / 2.0;
  row.registered = r.num_registered;
  row.rotation_error_deg_median = r.rotation_error_deg_median;
  if (!r.error.empty()) row.notes = r.error.substr(0, 200);
  return row;
}

double Total(const ScalingRow& r) {
  double t = 0;
  for (const auto& [stage, s] : r.seconds) t += s;
  return t;
}

double PeakMemory(const ScalingRow& r) {
  double m = 0;
  for (const auto& [stage, mb] : r.peak_memory_mb) m = std::max(m, mb);
  return m;
}

// The series' curves: one per (method, order, stage), with the measured points of the runs that
// finished.
struct Curve {
  std::string method, order, stage;
  std::vector<double> views, values;
};

std::vector<Curve> Curves(const std::vector<ScalingRow>& rows, bool memory) {
  std::vector<Curve> curves;
  for (const ScalingRow& r : rows) {
    if (!r.ok) continue;
    std::vector<std::pair<std::string, double>> values;
    if (memory) {
      if (r.peak_memory_mb.empty()) continue;
      values.emplace_back("peak", PeakMemory(r));
    } else {
      for (const std::string& stage : kStages)
        if (r.seconds.count(stage)) values.emplace_back(stage, r.seconds.at(stage));
      values.emplace_back("total", Total(r));
    }
    for (const auto& [stage, v] : values) {
      auto it = std::find_if(curves.begin(), curves.end(), [&](const Curve& c) {
        return c.method == r.method && c.order == r.order && c.stage == stage;
      });
      if (it == curves.end()) {
        curves.push_back({r.method, r.order, stage, {}, {}});
        it = curves.end() - 1;
      }
      it->views.push_back(r.views);
      it->values.push_back(v);
    }
  }
  return curves;
}

std::string FitText(const Curve& c) {
  const PowerLawFit f = FitPowerLaw(c.views, c.values);
  return f.valid ? fmt::format("n^{:.2f}", f.exponent) : "-";
}

std::string ScalingHtml(const std::vector<ScalingRow>& rows) {
  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
                          "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f"};
  std::string body = "<h1>mvrecon bench --scaling: cost curves of the street family</h1>\n";
  for (const bool memory : {false, true}) {
    std::vector<ChartSeries> series;
    int k = 0;
    for (const Curve& c : Curves(rows, memory)) {
      ChartSeries s;
      s.label = fmt::format("{} {} {} ({})", c.method, c.order, c.stage, FitText(c));
      s.color = colors[k++ % 8];
      for (size_t i = 0; i < c.views.size(); ++i)
        s.points.emplace_back(c.views[i], std::max(c.values[i], 1e-3));
      series.push_back(s);
    }
    ChartOptions o;
    o.title = memory ? "peak memory against views" : "wall time per stage against views";
    o.x_label = "views (log)";
    o.y_label = memory ? "peak RSS of the stages, MB (log)" : "seconds (log)";
    o.log_x = o.log_y = true;
    body += "<h2>" + HtmlEscape(o.title) + "</h2>\n";
    if (!series.empty()) body += SvgChart(series, o);
  }
  body += "<h2>Table</h2>\n<pre>" + HtmlEscape(FormatScalingBench(rows)) + "</pre>\n";
  return "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>mvrecon bench "
         "--scaling</title><style>body{font-family:sans-serif;margin:2em}</style></head><body>\n" +
         body + "</body></html>\n";
}

nlohmann::json RowToJson(const ScalingRow& r) {
  return {{"views", r.views},
          {"order", r.order},
          {"method", r.method},
          {"ok", r.ok},
          {"seconds", r.seconds},
          {"total_seconds", Total(r)},
          {"peak_memory_mb", r.peak_memory_mb},
          {"pairs_tested", r.pairs_tested},
          {"registered", r.registered},
          {"rotation_error_deg_median", r.rotation_error_deg_median},
          {"final_drift_rel", r.final_drift_rel},
          {"notes", r.notes}};
}

void WriteScalingBench(const BenchOptions& o, const std::string& colmap42, BenchResult* result) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ScalingRow& r : result->scaling) rows.push_back(RowToJson(r));
  nlohmann::json fits = nlohmann::json::array();
  for (const bool memory : {false, true}) {
    for (const Curve& c : Curves(result->scaling, memory)) {
      const PowerLawFit f = FitPowerLaw(c.views, c.values);
      fits.push_back({{"method", c.method},
                      {"order", c.order},
                      {"stage", memory ? "peak_memory" : c.stage},
                      {"valid", f.valid},
                      {"exponent", f.exponent},
                      {"scale", f.scale},
                      {"num_points", f.num_points}});
    }
  }
  const nlohmann::json j = {{"mode", "scaling"},
                            {"cpu", CpuIsaSummary()},
                            {"isa", IsaName(IsaInUse())},
                            {"num_threads", o.num_threads},
                            {"seed", o.seed},
                            {"colmap42", colmap42},
                            {"rows", rows},
                            {"fits", fits}};
  result->json_path = (fs::path(o.out_dir) / "bench.json").string();
  result->markdown_path = (fs::path(o.out_dir) / "bench.md").string();
  result->html_path = (fs::path(o.out_dir) / "bench.html").string();
  WriteStringAtomic(result->json_path, j.dump(2) + "\n");
  WriteStringAtomic(result->markdown_path, FormatScalingBench(result->scaling));
  WriteStringAtomic(result->html_path, ScalingHtml(result->scaling));
}

}  // namespace

BenchResult RunScalingBench(const BenchOptions& o) {
  const std::string family = ResolveSceneFile("street");
  std::vector<int> sizes = o.scaling_views;
  std::sort(sizes.begin(), sizes.end());
  std::string python42, colmap42 = "not asked for (--scaling-colmap42-max-views)";
  if (o.scaling_colmap42_max_views > 0) {
    std::string why;
    python42 = FindColmap42Python(o.colmap42_python, &why);
    colmap42 = python42.empty() ? "absent: " + why : "pycolmap 4.2.1, " + python42;
    if (python42.empty()) LogWarning("bench: COLMAP 4.2 left out: {}", why);
  }
  const fs::path scenes = fs::path(o.out_dir) / "scenes";
  BenchResult result;
  Progress progress("bench scaling (sizes)", sizes.size() * (o.scaling_unordered ? 2 : 1));
  // Smallest first, ordered before unordered: a run cut short still has the small end of every
  // curve.
  for (const int views : sizes) {
    for (const bool shuffled : {false, true}) {
      if (shuffled && !o.scaling_unordered) continue;
      const std::string file = WriteFamilyMember(family, views, shuffled, scenes / "files");
      const std::string dataset = EnsureSceneRendered(file, o.seed, scenes.string());
      result.scaling.push_back(RunOurs(dataset, views, shuffled, o));
      if (!shuffled && !python42.empty() && views <= o.scaling_colmap42_max_views)
        result.scaling.push_back(RunColmap42Size(dataset, views, python42, o));
      // Written after every size: a killed run keeps what it measured.
      WriteScalingBench(o, colmap42, &result);
      progress.Advance();
    }
  }
  return result;
}

}  // namespace internal

PowerLawFit FitPowerLaw(const std::vector<double>& x, const std::vector<double>& y) {
  MVR_CHECK(x.size() == y.size());
  PowerLawFit f;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!(x[i] > 0) || !(y[i] > 0)) continue;
    const double lx = std::log(x[i]), ly = std::log(y[i]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
    ++f.num_points;
  }
  const double n = f.num_points;
  const double var = n * sxx - sx * sx;
  if (f.num_points < 2 || var <= 1e-12 * std::max(1.0, n * sxx)) return f;
  f.valid = true;
  f.exponent = (n * sxy - sx * sy) / var;
  f.scale = std::exp((sy - f.exponent * sx) / n);
  return f;
}

std::string FormatScalingBench(const std::vector<ScalingRow>& rows) {
  std::string s = "# mvrecon bench --scaling: the street family\n\n";
  s += "Machine: " + CpuIsaSummary() + ".\n\n";
  s += "| views | order | method | ok | features [s] | matching [s] | sparse [s] | total [s] | "
       "peak RSS [MB] (features / matching / sparse) | pairs | registered | rotation error "
       "median [deg] | final drift [% of path] | notes |\n"
       "|---:|---|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---|\n";
  auto sec = [](const ScalingRow& r, const std::string& stage) {
    return r.seconds.count(stage) ? fmt::format("{:.2f}", r.seconds.at(stage)) : "-";
  };
  auto mb = [](const ScalingRow& r, const std::string& stage) {
    return r.peak_memory_mb.count(stage) ? fmt::format("{:.0f}", r.peak_memory_mb.at(stage)) : "-";
  };
  for (const ScalingRow& r : rows) {
    std::string notes = r.notes;
    for (char& c : notes)
      if (c == '\n' || c == '|') c = ' ';
    s += fmt::format(
        "| {} | {} | {} | {} | {} | {} | {} | {:.2f} | {} / {} / {} | {:.0f} | {}/{} | {:.4f} | {} "
        "| {} |\n",
        r.views, r.order, r.method, r.ok ? "yes" : "NO", sec(r, "features"), sec(r, "matching"),
        sec(r, "sparse"), internal::Total(r), mb(r, "features"), mb(r, "matching"), mb(r, "sparse"),
        r.pairs_tested, r.registered, r.views, r.rotation_error_deg_median,
        r.final_drift_rel >= 0 ? fmt::format("{:.4f}", 100 * r.final_drift_rel) : "-", notes);
  }
  s += "\nFitted exponents (least squares on log time against log views; t ~ n^k):\n\n"
       "| method | order | stage | exponent |\n|---|---|---|---:|\n";
  for (const bool memory : {false, true}) {
    for (const internal::Curve& c : internal::Curves(rows, memory)) {
      s += fmt::format("| {} | {} | {} | {} |\n", c.method, c.order,
                       memory ? "peak memory" : c.stage, internal::FitText(c));
    }
  }
  return s;
}

}  // namespace mvr
