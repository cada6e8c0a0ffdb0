// report.html: the run for people, one self-contained file. Pictures are inlined as data: URIs
// (scaled to their display width, a few of each kind), charts are inline SVG, the 3-D view is
// three.js inlined with its data (report_view3d.h); no network, no file beside it.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/ply.h"
#include "mvr/matching/debug_image.h"
#include "mvr/pipeline/report.h"
#include "report_view3d.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr::internal {
namespace {

// How many pictures of each kind the page inlines (each a few tens of kB).
constexpr size_t kMaxKeypointPictures = 2, kMaxMatchPictures = 4, kMaxDepthPictures = 4;

// A figure with the picture inlined, at most `width` pixels wide. caption_html is markup.
std::string Img(const BitmapU8& image, const std::string& caption_html, int width = 480) {
  int w = 0, h = 0;
  const std::string uri = ImageDataUri(image, width, &w, &h);
  return fmt::format(
      "<figure><img src=\"{}\" width=\"{}\" height=\"{}\"><figcaption>{}</figcaption></figure>\n",
      uri, w, h, caption_html);
}

std::vector<fs::path> PngsBelow(const fs::path& dir, const std::string& file_name,
                                size_t max_count) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".png") continue;
    if (!file_name.empty() && e.path().filename() != file_name) continue;
    out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  if (out.size() > max_count) out.resize(max_count);
  return out;
}

// What the stage wrote beside a debug picture (Workspace::DebugPictureInfoPath); empty if absent
// or unreadable (a workspace of an older version).
nlohmann::json DebugPictureInfo(const fs::path& picture) {
  const std::string path = Workspace::DebugPictureInfoPath(picture.string());
  if (!fs::exists(path)) return nlohmann::json::object();
  try {
    return nlohmann::json::parse(ReadFileToString(path));
  } catch (const std::exception&) {
    return nlohmann::json::object();
  }
}

std::string Swatch(const uint8_t rgb[3]) {
  return fmt::format("<span style=\"color:rgb({},{},{})\">&#9632;</span>", rgb[0], rgb[1], rgb[2]);
}

std::string KeypointCaption(const fs::path& picture) {
  const nlohmann::json info = DebugPictureInfo(picture);
  std::string s = "keypoints of " + HtmlEscape(info.value("image", picture.stem().string()));
  if (info.contains("keypoints")) {
    s += fmt::format(": {} of {} drawn", ReadableNumber(info.value("drawn_keypoints", 0.0), 0),
                     ReadableNumber(info.value("keypoints", 0.0), 0));
  }
  return s;
}

std::string MatchCaption(const fs::path& picture) {
  const nlohmann::json info = DebugPictureInfo(picture);
  if (!info.contains("inliers"))
    return "verified matches of " + HtmlEscape(picture.stem().string());
  return fmt::format(
      "matches of {} and {} ({}): {} {} of {} inliers and {} {} of {} outliers drawn",
      HtmlEscape(info.value("image1", "")), HtmlEscape(info.value("image2", "")),
      HtmlEscape(info.value("config", "")), Swatch(kInlierLineColor),
      ReadableNumber(info.value("drawn_inliers", 0.0), 0),
      ReadableNumber(info.value("inliers", 0.0), 0), Swatch(kOutlierLineColor),
      ReadableNumber(info.value("drawn_outliers", 0.0), 0),
      ReadableNumber(info.value("outliers", 0.0), 0));
}

// A camera for pictures of clouds: 640x480, 60 degrees field of view.
Camera PictureCamera() {
  Camera c;
  c.camera_id = 1;
  c.model_id = CameraModelId::kPinhole;
  c.width = 640;
  c.height = 480;
  c.params = {554.0, 554.0, 320.0, 240.0};
  return c;
}

// Renders points (with colours, grey when absent) from a new viewpoint; empty with fewer than 4.
BitmapU8 RenderCloudPicture(const std::vector<Eigen::Vector3d>& points,
                            std::vector<Eigen::Matrix<uint8_t, 3, 1>> colors, int splat) {
  if (points.size() < 4) return BitmapU8();
  if (colors.size() != points.size()) colors.assign(points.size(), {200, 200, 200});
  const Camera camera = PictureCamera();
  // The up direction: the SfM frame has no known up, so take the mean of the cameras' -y axes
  // where known (passed as a hint by the caller through the point layout); default +z.
  const Rigid3d view = ViewpointForPoints(points, camera, Eigen::Vector3d::UnitZ());
  return RenderPointCloud(points, colors, camera, view, splat);
}

// FormatResultValue with thousands separators where a number is large (12,904, not 1.29e+04).
std::string ReadableResultValue(const ResultValue& v) {
  if (v.kind == ResultValue::Kind::kInteger) return ReadableNumber(v.value, 0);
  if (v.kind == ResultValue::Kind::kReal && std::abs(v.value) >= 1e4) {
    return ReadableNumber(v.value, 1);
  }
  return FormatResultValue(v);
}

std::string StageTable(const std::vector<StageReport>& reports) {
  std::string s =
      "<table><tr><th>stage</th><th>status</th><th>time [s]</th><th>peak memory "
      "[MB]</th><th>counts</th><th>errors against ground truth</th></tr>\n";
  for (const StageReport& r : reports) {
    std::string counts, errors;
    for (const ResultValue& v : ResultValues(r.result)) {
      (v.section == ResultSection::kCounts ? counts : errors) +=
          fmt::format("{}={}<br>", HtmlEscape(v.name), ReadableResultValue(v));
    }
    std::string status = HtmlEscape(StageStatusName(r.status));
    if (r.status != StageStatus::kRan) status += "<br><small>" + HtmlEscape(r.reason) + "</small>";
    if (!r.warnings.empty()) {
      status += fmt::format("<br><small>{} warning(s): {}</small>", r.warnings.size(),
                            HtmlEscape(r.warnings.front()));
    }
    s += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{:.2f}</td><td>{:.0f}</td><td>{}</td><td>{}</td></tr>\n",
        HtmlEscape(r.name), status, r.seconds, r.peak_memory_mb, counts, errors);
  }
  return s + "</table>\n";
}

SparseModelView LoadSparseModelView(const Workspace& ws) {
  SparseModelView v;
  const fs::path model_dir = fs::path(ws.SparseDir()) / "0";
  if (!fs::exists(model_dir / "images.txt")) return v;
  v.est = ReadColmapModel(model_dir.string());
  v.has_model = true;
  if (HasGroundTruthModel(ws)) {
    v.gt = ReadColmapModel(ws.GtDir());
    v.comparison = CompareModels(v.gt, v.est);
    v.has_gt = true;
  }
  return v;
}

// Estimated against true camera centres (top-down) and the cloud from a new viewpoint.
std::string SparseSection(const SparseModelView& view) {
  if (!view.has_model) return "";
  std::string s = "<h2>Sparse model</h2>\n";
  const Reconstruction& est = view.est;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix<uint8_t, 3, 1>> colors;
  for (const auto& [id, p] : est.Points3D()) {
    points.push_back(p.xyz);
    colors.push_back(p.color);
  }
  const Sim3d& gt_from_est = view.comparison.gt_from_est;
  if (view.aligned()) {
    const Reconstruction& gt = view.gt;
    const ModelComparison& c = view.comparison;
    std::vector<Eigen::Vector3d> true_centers, est_centers;
    for (const auto& [id, im] : gt.Images()) {
      if (!im.registered) continue;
      true_centers.push_back(im.cam_from_world.Inverse().translation);
      const Image* e = est.FindImageWithName(im.name);
      if (e && e->registered) {
        est_centers.push_back(gt_from_est * e->cam_from_world.Inverse().translation);
      }
    }
    s += "<h3>Camera paths, top-down: estimated (aligned by a similarity) against true</h3>\n";
    s += SvgCameraPaths(true_centers, est_centers);
    s += fmt::format(
        "<p>{} of {} images registered; median rotation error {:.4f}&deg;, median centre "
        "error {:.4f}% of the scene extent.</p>\n",
        c.num_registered, c.num_gt_images, c.rotation_error_deg.median,
        100 * c.center_error_rel.median);
  }
  // The cloud in the true frame when aligned (its up axis is known: +z in the synthetic scenes).
  if (view.aligned()) {
    for (Eigen::Vector3d& p : points) p = gt_from_est * p;
  }
  const BitmapU8 picture = RenderCloudPicture(points, colors, 2);
  if (!picture.empty()) {
    s += Img(picture,
             fmt::format("the sparse cloud ({} points) from a new viewpoint",
                         ReadableNumber(static_cast<double>(points.size()), 0)),
             640);
  }
  return s;
}

std::string HullSection(const Workspace& ws, const SparseModelView& view) {
  const fs::path ply = fs::path(ws.HullDir()) / "hull.ply";
  if (!fs::exists(ply)) return "";
  const PlyData mesh = ReadPly(ply.string());
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3f& v : mesh.vertices) points.push_back(v.cast<double>());
  // Frame of the SfM model: aligned to the truth for the picture when possible.
  if (view.aligned()) {
    for (Eigen::Vector3d& p : points) p = view.comparison.gt_from_est * p;
  }
  std::string s = "<h2>Visual hull</h2>\n";
  const BitmapU8 picture = RenderCloudPicture(points, mesh.colors, 1);
  if (!picture.empty()) {
    s += Img(picture,
             fmt::format("hull mesh vertices ({} triangles), coloured from the views",
                         ReadableNumber(static_cast<double>(mesh.faces.size()), 0)),
             640);
  }
  return s;
}

// The time of each stage that ran (cached ones took none this run).
std::string TimeChart(const std::vector<StageReport>& reports) {
  std::vector<std::string> labels;
  std::vector<double> seconds;
  for (const StageReport& r : reports) {
    if (r.status != StageStatus::kRan) continue;
    labels.push_back(r.name);
    seconds.push_back(r.seconds);
  }
  if (labels.empty()) return "";
  return SvgBarChart(labels, seconds, "Time of the stages that ran", "s");
}

// Time against error: the scored result of each stage as a point (its time up to and including
// the stage's own inputs, log-log), COLMAP's beside ours when `mvrecon colmap-compare` wrote
// comparison.json next to the workspace.
std::string TimeErrorCharts(const Workspace& ws, const std::vector<StageReport>& reports) {
  std::map<std::string, const StageReport*> by_name;
  for (const StageReport& r : reports) by_name[r.name] = &r;
  const auto seconds = [&](std::initializer_list<const char*> names) {
    double t = 0;
    for (const char* n : names) {
      if (by_name.count(n)) t += by_name.at(n)->seconds;
    }
    return t;
  };
  // The error each chart plots, from the stage's typed result (none when it was not scored).
  using ErrorOf = std::optional<double> (*)(const StageResult&);
  struct Spec {
    const char* stage;
    ErrorOf error;
    const char* label;
    std::initializer_list<const char*> timed;
  };
  const Spec specs[] = {
      {"sparse",
       [](const StageResult& r) -> std::optional<double> {
         const auto* s = std::get_if<SparseResult>(&r);
         if (!s || !s->truth) return std::nullopt;
         return s->truth->rotation_error_deg_median;
       },
       "median rotation error [deg]",
       {"features", "matching", "sparse"}},
      {"stereo",
       [](const StageResult& r) -> std::optional<double> {
         const auto* s = std::get_if<StereoResult>(&r);
         if (!s || !s->truth) return std::nullopt;
         return s->truth->bad2;
       },
       "bad-2 (non-occluded)",
       {"stereo"}},
      {"hull",
       [](const StageResult& r) -> std::optional<double> {
         const auto* s = std::get_if<HullResult>(&r);
         if (!s || !s->truth) return std::nullopt;
         return 1.0 - s->truth->iou;
       },
       "1 - IoU",
       {"hull"}},
  };
  nlohmann::json colmap;
  const fs::path cmp = fs::path(ws.root()).parent_path() / "comparison.json";
  if (fs::exists(cmp)) {
    try {
      colmap = nlohmann::json::parse(ReadFileToString(cmp.string())).at("colmap");
    } catch (const std::exception&) {
      colmap = nlohmann::json();
    }
  }
  std::string s;
  for (const Spec& spec : specs) {
    if (!by_name.count(spec.stage)) continue;
    const StageReport& r = *by_name.at(spec.stage);
    const std::optional<double> error = spec.error(r.result);
    if (r.status != StageStatus::kRan || !error) continue;
    const double e = *error;
    std::vector<ChartSeries> series(1);
    series[0].label = "mvrecon";
    series[0].color = "#1f77b4";
    series[0].connect = false;
    series[0].points.emplace_back(std::max(seconds(spec.timed), 1e-3), std::max(e, 1e-6));
    if (std::string(spec.stage) == "sparse" && colmap.is_object() &&
        colmap.value("success", false) && colmap.value("scored", false)) {
      ChartSeries c;
      c.label = "COLMAP 3.8";
      c.color = "#d62728";
      c.connect = false;
      c.points.emplace_back(colmap.at("seconds").at("total").get<double>(),
                            std::max(colmap.at("rotation_error_deg_median").get<double>(), 1e-6));
      series.push_back(c);
    }
    ChartOptions o;
    o.title = std::string("Time against error: ") + spec.stage;
    o.x_label = "seconds (log)";
    o.y_label = std::string(spec.label) + " (log)";
    o.log_x = o.log_y = true;
    o.width = 420;
    o.height = 300;
    s += SvgChart(series, o);
  }
  if (s.empty()) return s;
  return "<h2>Time against error</h2>\n<p>Each scored stage of this run (SfM timed from features "
         "on); <code>mvrecon colmap-compare</code> adds COLMAP's point, <code>mvrecon "
         "bench</code> sweeps the settings into Pareto fronts.</p>\n" +
         s;
}

}  // namespace

void WriteReportHtml(const Workspace& ws, const std::vector<StageReport>& reports, double seconds) {
  std::string body;
  body += fmt::format("<h1>mvrecon report</h1>\n<p>input: {} ({}); total {:.2f} s</p>\n",
                      HtmlEscape(ws.input().source), HtmlEscape(InputKindName(ws.input().kind)),
                      seconds);
  const std::string head = body + StageTable(reports);
  body = TimeChart(reports);
  try {
    body += TimeErrorCharts(ws, reports);
  } catch (const std::exception& e) {
    LogWarning("report.html: time-vs-error charts left out: {}", e.what());
  }
  // Each section on its own: one that cannot be drawn (missing or unreadable output) is left out.
  const auto section = [&](const char* what, auto&& fn) {
    try {
      body += fn();
    } catch (const std::exception& e) {
      LogWarning("report.html: {} left out: {}", what, e.what());
    }
  };
  section("keypoints and matches", [&] {
    std::string s;
    for (const fs::path& p :
         PngsBelow(fs::path(ws.FeaturesDir()) / "debug", "", kMaxKeypointPictures)) {
      s += Img(ReadBitmap(p.string(), 3), KeypointCaption(p), 640);
    }
    for (const fs::path& p :
         PngsBelow(fs::path(ws.MatchesDir()) / "debug", "", kMaxMatchPictures)) {
      s += Img(ReadBitmap(p.string(), 3), MatchCaption(p), 1000);
    }
    return s.empty() ? s : "<h2>Keypoints and matches</h2>\n" + s;
  });
  SparseModelView view;
  section("sparse model", [&] {
    view = LoadSparseModelView(ws);
    return SparseSection(view);
  });
  section("depth maps", [&] {
    std::string s;
    for (const fs::path& p : PngsBelow(ws.StereoDir(), "depth.png", kMaxDepthPictures)) {
      s += Img(ReadBitmap(p.string(), 3),
               "depth of pair " + HtmlEscape(p.parent_path().filename().string()), 320);
    }
    if (s.empty()) {
      for (const fs::path& p : PngsBelow(ws.StereoDir(), "disparity.png", kMaxDepthPictures)) {
        s += Img(ReadBitmap(p.string(), 3),
                 "disparity of pair " + HtmlEscape(p.parent_path().filename().string()), 320);
      }
    }
    return s.empty() ? s : "<h2>Depth maps</h2>\n" + s;
  });
  section("hull", [&] { return HullSection(ws, view); });
  // After the pictures were drawn: the 3-D view and the image table come first on the page.
  std::string interactive;
  try {
    const std::vector<ImageStats> stats = ComputeImageStats(view);
    const View3dScene scene =
        BuildView3dScene(view, stats, (fs::path(ws.StereoDir()) / "fused.ply").string(),
                         (fs::path(ws.HullDir()) / "hull.ply").string());
    interactive = View3dSection(scene) + ImageTable(stats) + ModelHistograms(view);
  } catch (const std::exception& e) {
    LogWarning("report.html: 3-D view and image table left out: {}", e.what());
  }
  const std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>mvrecon report</title>\n"
      "<style>body{font-family:sans-serif;margin:2em;max-width:1100px}table{border-collapse:"
      "collapse}td,th{border:1px solid #ccc;padding:4px 8px;vertical-align:top;font-size:90%}"
      "figure{display:inline-block;margin:0.5em}.mvr-note{color:#a33}</style>\n" +
      ErrorCollectorScript() + "</head><body>\n" + head + interactive + body + "</body></html>\n";
  WriteStringAtomic(ws.ReportHtmlPath(), html);
}

}  // namespace mvr::internal
