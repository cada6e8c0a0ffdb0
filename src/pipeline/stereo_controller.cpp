#include "mvr/pipeline/stereo_controller.h"

#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
#include "mvr/io/stereo_pairs.h"
#include "mvr/stereo/stereo_output.h"

namespace fs = std::filesystem;

namespace mvr {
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
  if (s.scored) {
    j["truth"] = {{"bad1", s.truth.bad1},
                  {"bad2", s.truth.bad2},
                  {"epe_px", s.truth.epe},
                  {"coverage", s.truth.coverage},
                  {"num_pixels", s.truth.num_pixels}};
  }
  if (!s.truth_error.empty()) j["truth_error"] = s.truth_error;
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

std::string FindModelDir(const Workspace& ws, bool prefer_gt) {
  std::vector<std::string> candidates;
  if (prefer_gt) candidates.push_back(ws.GtDir());
  candidates.push_back(ws.SparseDir());
  candidates.push_back((fs::path(ws.SparseDir()) / "0").string());
  for (const std::string& c : candidates) {
    if (fs::is_directory(c) && IsColmapModelDir(c)) return c;
  }
  return "";
}

// Scores a given (rectified) pair's disparity, still in memory, against the input's truth of
// its left view where there is one; a truth that cannot be read is a note, not a failed pair.
void ScoreAgainstTruth(const Workspace& ws, bool given_pairs, const BitmapF& disparity,
                       StereoPairSummary* s) {
  const fs::path gt =
      fs::path(ws.GtDir()) / "disparity" / (fs::path(s->left_path).stem().string() + ".pfm");
  if (!given_pairs || s->rectified || !fs::exists(gt)) return;
  try {
    s->truth = EvaluateDisparity(disparity, ReadTrueDisparity(gt.string()));
    s->scored = true;
  } catch (const Error& e) {
    s->truth_error = e.what();
  }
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

void WriteStereoPairOutputs(const std::string& out_dir, const StereoPairProducts& p,
                            StereoPairSummary* summary) {
  fs::create_directories(out_dir);
  const fs::path dir(out_dir);
  if (summary->rectified) {
    WriteBitmap((dir / "left_rectified.png").string(), p.left_rectified);
    WriteBitmap((dir / "right_rectified.png").string(), p.right_rectified);
  }
  WritePfm((dir / "disparity.pfm").string(), p.disparity);
  const int lo = summary->stats.min_disparity;
  const int hi = lo + std::max(1, summary->stats.num_disparities - 1);
  WriteBitmap((dir / "disparity.png").string(), ColorizeMap(p.disparity, lo, hi));
  if (summary->has_depth) {
    WritePfm((dir / "depth.pfm").string(), p.depth);
    double zlo, zhi;
    FiniteRange(p.depth, 0.01, &zlo, &zhi);
    WriteBitmap((dir / "depth.png").string(), ColorizeMap(p.depth, zlo, zhi, /*inverse=*/true));
    if (p.has_points) WritePly((dir / "points.ply").string(), p.points);
  }
  summary->output_dir = out_dir;
}

void WriteStereoPairSummary(const StereoPairSummary& summary) {
  fs::create_directories(summary.output_dir);
  WriteStringAtomic((fs::path(summary.output_dir) / "stereo.json").string(),
                    StereoPairSummaryToJson(summary));
}

StereoPairSummary RunStereoPair(const std::string& left_path, const std::string& right_path,
                                const std::string& out_dir, const StereoPairOptions& options) {
  options.Check();
  StereoPairSummary summary;
  summary.name = Stem(left_path) + "_" + Stem(right_path);
  summary.left_path = left_path;
  summary.right_path = right_path;
  const BitmapU8 left = ReadBitmap(left_path);
  const BitmapU8 right = ReadBitmap(right_path);
  const StereoPairProducts p = ComputeStereoPair(left, right, options, &summary);
  WriteStereoPairOutputs(out_dir, p, &summary);
  summary.success = true;
  WriteStereoPairSummary(summary);  // once final: it records the success
  return summary;
}

StereoWorkspaceSummary RunStereoWorkspace(const Workspace& ws,
                                          const StereoWorkspaceOptions& options,
                                          bool use_given_pairs) {
  options.Check();
  Timer timer;
  StereoWorkspaceSummary summary;
  const fs::path out_root(ws.StereoDir());
  const std::string pairs_path = use_given_pairs ? ws.StereoPairsPath() : std::string();
  summary.given_pairs = !pairs_path.empty() && fs::exists(pairs_path);
  summary.model_dir = FindModelDir(ws, summary.given_pairs);
  if (!summary.given_pairs && summary.model_dir.empty()) {
    throw InputError(ws.SparseDir(), 0, "",
                     "no stereo_pairs.txt and no SfM model in sparse/ (nothing to match)");
  }
  Reconstruction rec;
  if (!summary.model_dir.empty()) rec = ReadColmapModel(summary.model_dir);
  // One matcher for all pairs: its buffers are kept when the range changes.
  StereoMatcher matcher(options.match);
  std::vector<StereoPairProducts> results;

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
    for (const StereoPairChoice& p : SelectStereoPairs(rec, options)) {
      jobs.push_back({rec.GetImage(p.image_id1).name, rec.GetImage(p.image_id2).name, 0});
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
    s.left_path = (fs::path(ws.ImagesDir()) / job.left).string();
    s.right_path = (fs::path(ws.ImagesDir()) / job.right).string();
    const std::string out_dir = (out_root / s.name).string();
    try {
      StereoPairProducts p = ComputeModelStereoPair(
          rec, job.left, job.right, ReadBitmap(s.left_path), ReadBitmap(s.right_path),
          summary.given_pairs, job.baseline, options, &matcher, &s);
      WriteStereoPairOutputs(out_dir, p, &s);
      ScoreAgainstTruth(ws, summary.given_pairs, p.disparity, &s);
      s.success = true;
      WriteStereoPairSummary(s);
      if (s.has_depth && options.fuse) {
        p.disparity = BitmapF();  // only depth, colour and pose are fused
        p.points = PlyData();
        results.push_back(std::move(p));
      }
    } catch (const WriteError&) {
      throw;  // an output that cannot be written is not a bad pair: the stage has failed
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
    for (const StereoPairProducts& r : results) {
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
