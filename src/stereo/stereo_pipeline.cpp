#include "mvr/stereo/stereo_pipeline.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <set>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/core/string_util.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/line_reader.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
#include "mvr/stereo/stereo_output.h"

namespace fs = std::filesystem;

namespace mvr {

void StereoPairOptions::Check() const {
  match.Check();
  MVR_CHECK_OPTION(point_stride >= 1, "point_stride", "must be >= 1");
}

void StereoWorkspaceOptions::Check() const {
  match.Check();
  range.Check();
  rectification.Check();
  fusion.Check();
  MVR_CHECK_OPTION(max_pairs >= 0, "max_pairs", "must be >= 0");
  MVR_CHECK_OPTION(min_shared_points >= 1, "min_shared_points", "must be >= 1");
  MVR_CHECK_OPTION(
      min_triangulation_angle_deg >= 0 && max_triangulation_angle_deg > min_triangulation_angle_deg,
      "max_triangulation_angle_deg", "must exceed min_triangulation_angle_deg");
  MVR_CHECK_OPTION(max_view_angle_deg > 0 && max_view_angle_deg < 90, "max_view_angle_deg",
                   "must be in (0, 90)");
  MVR_CHECK_OPTION(point_stride >= 1, "point_stride", "must be >= 1");
}

namespace {

std::string Stem(const std::string& name) {
  return fs::path(name).stem().string();
}

nlohmann::json CalibrationJson(const StereoCalibration& c) {
  return {
      {"focal", c.focal}, {"cx", c.cx}, {"cy", c.cy}, {"baseline", c.baseline}, {"doffs", c.doffs}};
}

nlohmann::json PairJson(const StereoPairSummary& s) {
  const StereoMatchStats& st = s.stats;
  nlohmann::json j = {
      {"name", s.name},
      {"left", s.left_path},
      {"right", s.right_path},
      {"success", s.success},
      {"width", s.width},
      {"height", s.height},
      {"method", StereoMethodName(st.method)},
      {"min_disparity", st.min_disparity},
      {"max_disparity", st.min_disparity + st.num_disparities},  // exclusive
      {"num_disparities", st.num_disparities},
      {"num_threads", st.num_threads},
      {"compute_ms", st.compute_ms},
      {"valid_fraction", st.valid_fraction},
      {"rectified_here", s.rectified},
      {"range_from_scene", s.range_from_scene},
      {"range_points", s.range_points},
      {"has_depth", s.has_depth},
      {"num_points", s.num_points},
  };
  if (!s.error.empty()) j["error"] = s.error;
  if (s.has_depth) j["calibration"] = CalibrationJson(s.calibration);
  if (st.method == StereoMethod::kSgm) {
    const SgmStats& g = st.sgm;
    j["sgm"] = {{"simd", g.simd},
                {"census_ms", g.census_ms},
                {"cost_ms", g.cost_ms},
                {"aggregation_ms", g.aggregation_ms},
                {"postprocess_ms", g.postprocess_ms},
                {"total_ms", g.total_ms},
                {"buffer_bytes", g.buffer_bytes}};
  }
  return j;
}

}  // namespace

std::string StereoPairSummaryToJson(const StereoPairSummary& summary) {
  return PairJson(summary).dump(2) + "\n";
}

std::string StereoWorkspaceSummaryToJson(const StereoWorkspaceSummary& s) {
  nlohmann::json pairs = nlohmann::json::array();
  for (const StereoPairSummary& p : s.pairs) pairs.push_back(PairJson(p));
  const nlohmann::json j = {
      {"model", s.model_dir},
      {"given_pairs", s.given_pairs},
      {"num_pairs", s.pairs.size()},
      {"num_failed", s.num_failed},
      {"total_ms", s.total_ms},
      {"fused",
       {{"path", s.fused_path},
        {"input_points", s.fusion.num_input_points},
        {"consistent_points", s.fusion.num_consistent_points},
        {"output_points", s.fusion.num_output_points},
        {"voxel_size", s.fusion.voxel_size}}},
      {"pairs", pairs},
  };
  return j.dump(2) + "\n";
}

void WriteStereoPairOutputs(const std::string& out_dir, const BitmapF& disparity,
                            const BitmapU8& colour, const StereoPairOptions& options,
                            const Rigid3d& left_from_world, StereoPairSummary* summary,
                            BitmapF* depth_out) {
  fs::create_directories(out_dir);
  const fs::path dir(out_dir);
  WritePfm((dir / "disparity.pfm").string(), disparity);
  const int lo = summary->stats.min_disparity;
  const int hi = lo + std::max(1, summary->stats.num_disparities - 1);
  WriteBitmap((dir / "disparity.png").string(), ColorizeMap(disparity, lo, hi));
  summary->calibration = options.calibration;
  summary->has_depth = options.calibration.Valid();
  if (summary->has_depth) {
    const BitmapF depth = DepthFromDisparity(disparity, options.calibration);
    WritePfm((dir / "depth.pfm").string(), depth);
    double zlo, zhi;
    FiniteRange(depth, 0.01, &zlo, &zhi);
    WriteBitmap((dir / "depth.png").string(), ColorizeMap(depth, zlo, zhi, /*inverse=*/true));
    if (options.write_point_cloud) {
      const PlyData ply = PointCloudFromDepth(depth, colour, options.calibration, left_from_world,
                                              options.point_stride);
      summary->num_points = ply.vertices.size();
      WritePly((dir / "points.ply").string(), ply);
    }
    if (depth_out) *depth_out = depth;
  }
  summary->output_dir = out_dir;
}

void WriteStereoPairSummary(const StereoPairSummary& summary) {
  fs::create_directories(summary.output_dir);
  WriteStringAtomic((fs::path(summary.output_dir) / "stereo.json").string(),
                    StereoPairSummaryToJson(summary));
}

StereoPairSummary RunStereoPair(const std::string& left_path, const std::string& right_path,
                                const std::string& out_dir, const StereoPairOptions& options_in) {
  options_in.Check();
  StereoPairSummary summary;
  summary.name = Stem(left_path) + "_" + Stem(right_path);
  summary.left_path = left_path;
  summary.right_path = right_path;
  const BitmapU8 left = ReadBitmap(left_path);
  const BitmapU8 right = ReadBitmap(right_path);
  if (left.width != right.width || left.height != right.height) {
    throw InputError(right_path, 0, "size",
                     std::to_string(right.width) + "x" + std::to_string(right.height) +
                         " differs from the left image " + left_path + " (" +
                         std::to_string(left.width) + "x" + std::to_string(left.height) +
                         "): the pair must be rectified to one size");
  }
  summary.width = left.width;
  summary.height = left.height;
  StereoPairOptions options = options_in;
  if (options.calibration.Valid()) {
    if (!std::isfinite(options.calibration.cx)) options.calibration.cx = 0.5 * left.width;
    if (!std::isfinite(options.calibration.cy)) options.calibration.cy = 0.5 * left.height;
  }
  StereoMatcher matcher(options.match);
  const BitmapF disparity = matcher.Compute(left, right, &summary.stats);
  WriteStereoPairOutputs(out_dir, disparity, left, options, Rigid3d(), &summary);
  summary.success = true;
  WriteStereoPairSummary(summary);  // once final: it records the success
  return summary;
}

std::vector<StereoPairEntry> ReadStereoPairs(const std::string& path) {
  LineReader reader(path);
  std::vector<StereoPairEntry> pairs;
  std::string line;
  while (reader.NextData(&line)) {
    const std::vector<std::string> t = Split(line, " \t");
    if (t.size() < 2 || t.size() > 3)
      reader.Fail("line", "expected LEFT_NAME RIGHT_NAME [BASELINE]");
    StereoPairEntry e;
    e.left = t[0];
    e.right = t[1];
    if (t.size() == 3) {
      e.baseline = reader.ParseDouble(t[2], "BASELINE");
      if (!(e.baseline >= 0)) reader.Fail("BASELINE", "must be >= 0");
    }
    pairs.push_back(e);
  }
  return pairs;
}

namespace {

std::string FindModelDir(const StereoWorkspaceLayout& layout, bool prefer_gt) {
  std::vector<std::string> candidates;
  if (prefer_gt) candidates.push_back(layout.gt_dir);
  candidates.push_back(layout.sparse_dir);
  candidates.push_back((fs::path(layout.sparse_dir) / "0").string());
  for (const std::string& c : candidates) {
    if (fs::is_directory(c) && IsColmapModelDir(c)) return c;
  }
  return "";
}

// Points of the model observed by both images.
std::vector<Eigen::Vector3d> SharedPoints(const Reconstruction& rec, image_t a, image_t b) {
  std::vector<Eigen::Vector3d> points;
  for (const Point2D& p : rec.GetImage(a).points2D) {
    if (!p.HasPoint3D() || !rec.HasPoint3D(p.point3D_id)) continue;
    const Point3D& pt = rec.GetPoint3D(p.point3D_id);
    for (const TrackElement& e : pt.track) {
      if (e.image_id == b) {
        points.push_back(pt.xyz);
        break;
      }
    }
  }
  return points;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

struct PairChoice {
  image_t a, b;
  double score;
};

// Each registered image with its best partner: most shared points among those with a usable
// triangulation angle and a similar viewing direction.
std::vector<PairChoice> SelectPairs(const Reconstruction& rec, const StereoWorkspaceOptions& o) {
  std::map<std::pair<image_t, image_t>, double> chosen;
  for (image_t i : rec.RegImageIds()) {
    const Image& im = rec.GetImage(i);
    std::map<image_t, std::vector<point3D_t>> shared;
    for (const Point2D& p : im.points2D) {
      if (!p.HasPoint3D() || !rec.HasPoint3D(p.point3D_id)) continue;
      for (const TrackElement& e : rec.GetPoint3D(p.point3D_id).track) {
        if (e.image_id != i && rec.HasImage(e.image_id) && rec.GetImage(e.image_id).registered) {
          shared[e.image_id].push_back(p.point3D_id);
        }
      }
    }
    double best_score = 0;
    image_t best = kInvalidImageId;
    const Eigen::Vector3d ci = im.ProjectionCenter();
    for (auto& [j, ids] : shared) {
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      if (static_cast<int>(ids.size()) < o.min_shared_points) continue;
      const Image& jm = rec.GetImage(j);
      if (AngleDeg(im.ViewingDirection(), jm.ViewingDirection()) > o.max_view_angle_deg) continue;
      const Eigen::Vector3d cj = jm.ProjectionCenter();
      std::vector<double> angles;
      for (point3D_t id : ids) {
        const Eigen::Vector3d& x = rec.GetPoint3D(id).xyz;
        angles.push_back(AngleDeg(x - ci, x - cj));
      }
      std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
      const double angle = angles[angles.size() / 2];
      if (angle < o.min_triangulation_angle_deg || angle > o.max_triangulation_angle_deg) continue;
      const double score = static_cast<double>(ids.size());
      if (score > best_score) {
        best_score = score;
        best = j;
      }
    }
    if (best == kInvalidImageId) continue;
    const auto key = std::make_pair(std::min(i, best), std::max(i, best));
    chosen[key] = std::max(chosen[key], best_score);
  }
  std::vector<PairChoice> pairs;
  for (const auto& [key, score] : chosen) pairs.push_back({key.first, key.second, score});
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const PairChoice& x, const PairChoice& y) { return x.score > y.score; });
  if (o.max_pairs > 0 && static_cast<int>(pairs.size()) > o.max_pairs) pairs.resize(o.max_pairs);
  return pairs;
}

struct PairResult {
  BitmapF depth;
  BitmapU8 colour;
  StereoCalibration calibration;
  Rigid3d left_from_world;
};

}  // namespace

StereoWorkspaceLayout StereoWorkspaceLayout::Below(const std::string& workspace) {
  const fs::path ws(workspace);
  StereoWorkspaceLayout l;
  l.images_dir = (ws / "images").string();
  l.stereo_pairs_path = (ws / "stereo_pairs.txt").string();
  l.gt_dir = (ws / "gt").string();
  l.sparse_dir = (ws / "sparse").string();
  l.output_dir = (ws / "stereo").string();
  return l;
}

StereoWorkspaceSummary RunStereoWorkspace(const std::string& workspace,
                                          const StereoWorkspaceOptions& options) {
  return RunStereoWorkspace(StereoWorkspaceLayout::Below(workspace), options);
}

StereoWorkspaceSummary RunStereoWorkspace(const StereoWorkspaceLayout& layout,
                                          const StereoWorkspaceOptions& options) {
  options.Check();
  Timer timer;
  StereoWorkspaceSummary summary;
  const fs::path out_root(layout.output_dir);
  const std::string pairs_path = layout.stereo_pairs_path;
  summary.given_pairs = fs::exists(pairs_path);
  summary.model_dir = FindModelDir(layout, summary.given_pairs);
  if (!summary.given_pairs && summary.model_dir.empty()) {
    throw InputError(layout.sparse_dir, 0, "",
                     "no stereo_pairs.txt and no SfM model in sparse/ (nothing to match)");
  }
  Reconstruction rec;
  if (!summary.model_dir.empty()) rec = ReadColmapModel(summary.model_dir);
  // One matcher for all pairs: its buffers are kept when the range changes.
  StereoMatcher matcher(options.match);
  StereoPairOptions pair_options;
  pair_options.match = options.match;
  pair_options.point_stride = options.point_stride;
  std::vector<PairResult> results;

  // The work list: given (rectified) pairs, or pairs of the model to rectify here.
  struct Job {
    std::string left, right;  // image names
    double baseline = 0;
  };
  std::vector<Job> jobs;
  if (summary.given_pairs) {
    for (const StereoPairEntry& e : ReadStereoPairs(pairs_path))
      jobs.push_back({e.left, e.right, e.baseline});
  } else {
    for (const PairChoice& p : SelectPairs(rec, options)) {
      jobs.push_back({rec.GetImage(p.a).name, rec.GetImage(p.b).name, 0});
    }
    if (jobs.empty())
      LogWarning("stereo: the model in {} has no pair fit for stereo", summary.model_dir);
  }
  LogInfo("stereo: {} pairs ({}), cameras from {}", jobs.size(),
          summary.given_pairs ? "stereo_pairs.txt" : "chosen from the SfM model",
          summary.model_dir.empty() ? "nowhere (no depth)" : summary.model_dir);
  Progress progress("stereo", jobs.size());
  for (const Job& job : jobs) {
    StereoPairSummary s;
    s.name = Stem(job.left) + "_" + Stem(job.right);
    s.left_path = (fs::path(layout.images_dir) / job.left).string();
    s.right_path = (fs::path(layout.images_dir) / job.right).string();
    const std::string out_dir = (out_root / s.name).string();
    try {
      const Image* li = rec.FindImageWithName(job.left);
      const Image* ri = rec.FindImageWithName(job.right);
      const bool posed = li && ri && li->registered && ri->registered;
      BitmapU8 left = ReadBitmap(s.left_path), right = ReadBitmap(s.right_path);
      StereoPairOptions po = pair_options;
      Rigid3d left_from_world;
      Camera lc, rc;
      Rigid3d lp, rp;
      if (summary.given_pairs) {
        if (left.width != right.width || left.height != right.height) {
          throw InputError(s.right_path, 0, "size",
                           "differs from the left image " + s.left_path + " in size");
        }
        if (posed) {
          lc = rec.GetCamera(li->camera_id);
          rc = rec.GetCamera(ri->camera_id);
          lp = li->cam_from_world;
          rp = ri->cam_from_world;
          po.calibration = CalibrationOfRectifiedPair(lc, lp, rc, rp, job.baseline);
          left_from_world = lp;
        }
      } else {
        const RectifiedStereoPair rect = RectifyStereoPair(
            rec.GetCamera(li->camera_id), li->cam_from_world, left, rec.GetCamera(ri->camera_id),
            ri->cam_from_world, right, options.rectification);
        if (!rect.success) throw Error("cannot rectify " + s.name + ": " + rect.message);
        s.rectified = true;
        left = rect.left;
        right = rect.right;
        lc = rect.left_camera;
        rc = rect.right_camera;
        lp = rect.left_from_world;
        rp = rect.right_from_world;
        po.calibration = rect.calibration;
        left_from_world = rect.left_from_world;
        fs::create_directories(out_dir);
        WriteBitmap((fs::path(out_dir) / "left_rectified.png").string(), rect.left);
        WriteBitmap((fs::path(out_dir) / "right_rectified.png").string(), rect.right);
        if (rect.swapped) LogDebug("stereo: {}: the second image is the left view", s.name);
      }
      int min_d = options.match.min_disparity, num_d = options.match.num_disparities;
      if (posed && options.range_from_scene) {
        const std::vector<Eigen::Vector3d> points = SharedPoints(rec, li->image_id, ri->image_id);
        const DisparityRange range =
            DisparityRangeFromPoints(points, lc, lp, rc, rp, options.range);
        s.range_points = range.num_points;
        if (range.valid) {
          min_d = range.min_disparity;
          num_d = std::min(range.num_disparities, 4096);
          s.range_from_scene = true;
        }
      }
      s.width = left.width;
      s.height = left.height;
      matcher.SetDisparityRange(min_d, num_d);
      const BitmapF disparity = matcher.Compute(left, right, &s.stats);
      PairResult result;
      WriteStereoPairOutputs(out_dir, disparity, left, po, left_from_world, &s, &result.depth);
      s.success = true;
      WriteStereoPairSummary(s);
      if (s.has_depth && options.fuse) {
        result.colour = left;
        result.calibration = po.calibration;
        result.left_from_world = left_from_world;
        results.push_back(std::move(result));
      }
    } catch (const std::exception& e) {  // one bad pair must not take the run down
      s.success = false;
      s.error = e.what();
      ++summary.num_failed;
      LogWarning("stereo: pair {} failed: {}", s.name, e.what());
    }
    summary.pairs.push_back(s);
    progress.Advance();
  }
  progress.Done();
  if (options.fuse && !results.empty()) {
    std::vector<FusionView> views;
    for (const PairResult& r : results) {
      FusionView v;
      v.depth = &r.depth;
      v.colour = &r.colour;
      v.calibration = r.calibration;
      v.cam_from_world = r.left_from_world;
      views.push_back(v);
    }
    FusionOptions fo = options.fusion;
    const PlyData fused = FuseDepthMaps(views, fo, &summary.fusion);
    summary.fused_path = (out_root / "fused.ply").string();
    WritePly(summary.fused_path, fused);
    LogInfo("stereo: fused {} pairs into {} points ({})", views.size(),
            summary.fusion.num_output_points, summary.fused_path);
  }
  summary.total_ms = timer.ElapsedMs();
  fs::create_directories(out_root);
  WriteStringAtomic((out_root / "stereo.json").string(), StereoWorkspaceSummaryToJson(summary));
  return summary;
}

}  // namespace mvr
