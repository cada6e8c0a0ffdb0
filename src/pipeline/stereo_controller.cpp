#include "mvr/pipeline/stereo_controller.h"

#include <filesystem>
#include <map>
#include <optional>

#include <fmt/format.h>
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
#include "mvr/pipeline/stage.h"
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
  if (s.has_depth) {
    j["calibration"] = CalibrationJson(s.calibration);
    const Eigen::Quaterniond& q = s.left_from_world.rotation;
    const Eigen::Vector3d& t = s.left_from_world.translation;
    j["left_from_world"] = {{"qw", q.w()}, {"qx", q.x()}, {"qy", q.y()}, {"qz", q.z()},
                            {"tx", t.x()}, {"ty", t.y()}, {"tz", t.z()}};
  }
  if (s.scored) {
    j["truth"] = {{"bad1", s.truth.bad1},
                  {"bad2", s.truth.bad2},
                  {"epe_px", s.truth.epe},
                  {"epe_median_px", s.truth.epe_median},
                  {"coverage", s.truth.coverage},
                  {"num_pixels", s.truth.num_pixels},
                  {"num_valid", s.truth.num_valid},
                  {"bad2_all", s.truth.bad2_all},
                  {"coverage_all", s.truth.coverage_all}};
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

// The kernels' names as SgmStats holds them (static strings).
const char* SimdName(const std::string& name) {
  for (const char* n : {"scalar", "avx2", "avx512"}) {
    if (name == n) return n;
  }
  return "scalar";
}

StereoPairSummary PairFromJson(const nlohmann::json& j) {
  StereoPairSummary s;
  s.name = j.at("name").get<std::string>();
  s.left_path = j.at("left").get<std::string>();
  s.right_path = j.at("right").get<std::string>();
  s.success = j.at("success").get<bool>();
  s.width = j.at("width").get<int>();
  s.height = j.at("height").get<int>();
  StereoMatchStats& st = s.stats;
  if (!StereoMethodFromName(j.at("method").get<std::string>(), &st.method)) {
    throw Error("unknown method \"" + j.at("method").get<std::string>() + "\"");
  }
  st.min_disparity = j.at("min_disparity").get<int>();
  st.num_disparities = j.at("num_disparities").get<int>();
  st.num_threads = j.at("num_threads").get<int>();
  st.compute_ms = j.at("compute_ms").get<double>();
  st.valid_fraction = j.at("valid_fraction").get<double>();
  s.rectified = j.at("rectified_here").get<bool>();
  s.range_from_scene = j.at("range_from_scene").get<bool>();
  s.range_points = j.at("range_points").get<size_t>();
  s.has_depth = j.at("has_depth").get<bool>();
  s.num_points = j.at("num_points").get<size_t>();
  s.error = j.value("error", std::string());
  if (s.has_depth) {
    const nlohmann::json& c = j.at("calibration");
    s.calibration = {c.at("focal").get<double>(), c.at("cx").get<double>(),
                     c.at("cy").get<double>(), c.at("baseline").get<double>(),
                     c.at("doffs").get<double>()};
    const nlohmann::json& p = j.at("left_from_world");
    s.left_from_world =
        Rigid3d(Eigen::Quaterniond(p.at("qw").get<double>(), p.at("qx").get<double>(),
                                   p.at("qy").get<double>(), p.at("qz").get<double>()),
                Eigen::Vector3d(p.at("tx").get<double>(), p.at("ty").get<double>(),
                                p.at("tz").get<double>()));
  }
  if (j.contains("truth")) {
    const nlohmann::json& t = j.at("truth");
    s.scored = true;
    s.truth.bad1 = t.at("bad1").get<double>();
    s.truth.bad2 = t.at("bad2").get<double>();
    s.truth.epe = t.at("epe_px").get<double>();
    s.truth.epe_median = t.at("epe_median_px").get<double>();
    s.truth.coverage = t.at("coverage").get<double>();
    s.truth.num_pixels = t.at("num_pixels").get<size_t>();
    s.truth.num_valid = t.at("num_valid").get<size_t>();
    s.truth.bad2_all = t.at("bad2_all").get<double>();
    s.truth.coverage_all = t.at("coverage_all").get<double>();
  }
  s.truth_error = j.value("truth_error", std::string());
  if (st.method == StereoMethod::kSgm && j.contains("sgm")) {
    const nlohmann::json& g = j.at("sgm");
    SgmStats& sg = st.sgm;
    sg.simd = SimdName(g.at("simd").get<std::string>());
    sg.census_ms = g.at("census_ms").get<double>();
    sg.cost_ms = g.at("cost_ms").get<double>();
    sg.aggregation_ms = g.at("aggregation_ms").get<double>();
    sg.postprocess_ms = g.at("postprocess_ms").get<double>();
    sg.total_ms = g.at("total_ms").get<double>();
    sg.buffer_bytes = g.at("buffer_bytes").get<size_t>();
  }
  return s;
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

StereoPairSummary StereoPairSummaryFromJson(const std::string& text, const std::string& path,
                                            std::string* key) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (key) *key = j.value("key", std::string());
    return PairFromJson(j);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, "", std::string("not a pair summary: ") + e.what());
  } catch (const Error& e) {
    throw InputError(path, 0, "", std::string("not a pair summary: ") + e.what());
  }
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
  return RunStereoWorkspace(ws, options, use_given_pairs, DistributedRun());
}

namespace {

// One pair of the work list.
struct StereoJob {
  std::string left, right;  // image names
  double baseline = 0;
};

// What a pair gives the fusion.
struct FusionInput {
  BitmapF depth;
  BitmapU8 colour;
  StereoCalibration calibration;
  Rigid3d left_from_world;
};

// A pair's fusion input read back from its folder (a pair another rank or an earlier run
// matched): the depth map, and the colour the matcher had (the rectified left view, or the given
// left image).
FusionInput ReadFusionInput(const StereoPairSummary& s) {
  const fs::path dir(s.output_dir);
  FusionInput f;
  f.depth = ReadPfm((dir / "depth.pfm").string());
  f.colour = ReadBitmap(s.rectified ? (dir / "left_rectified.png").string() : s.left_path);
  f.calibration = s.calibration;
  f.left_from_world = s.left_from_world;
  return f;
}

// A pair that a killed run of the same key finished: its summary, with its files touched so that
// this run records them; nullopt when there is none to keep.
std::optional<StereoPairSummary> KeptPair(const DistributedRun& run, const std::string& out_dir,
                                          const std::string& name) {
  const std::string rel = name + "/stereo.json";
  if (run.key.empty() || !run.IsResumable(rel)) return std::nullopt;
  const std::string path = (fs::path(out_dir) / "stereo.json").string();
  try {
    std::string key;
    StereoPairSummary s = StereoPairSummaryFromJson(ReadFileToString(path), path, &key);
    if (key != run.key || !s.success || s.name != name) return std::nullopt;
    for (const auto& e : fs::directory_iterator(out_dir)) {
      if (e.is_regular_file()) TouchFile(e.path().string());
    }
    s.output_dir = out_dir;
    return s;
  } catch (const InputError& e) {
    LogWarning("stereo: {} is not kept: {}", path, e.what());
    return std::nullopt;
  }
}

}  // namespace

StereoWorkspaceSummary RunStereoWorkspace(const Workspace& ws,
                                          const StereoWorkspaceOptions& options,
                                          bool use_given_pairs, const DistributedRun& run) {
  options.Check();
  Timer timer;
  StereoWorkspaceSummary summary;
  const fs::path out_root(ws.StereoDir());
  std::vector<StereoJob> jobs;
  // This process's pairs: their summaries by job, and the fusion inputs of those matched here.
  std::map<size_t, StereoPairSummary> mine;
  std::map<size_t, FusionInput> fused_here;
  size_t kept = 0;
  RunOnEveryRank(run, "stereo", "", [&] {
    const std::string pairs_path = use_given_pairs ? ws.StereoPairsPath() : std::string();
    summary.given_pairs = !pairs_path.empty() && fs::exists(pairs_path);
    summary.model_dir = FindModelDir(ws, summary.given_pairs);
    if (!summary.given_pairs && summary.model_dir.empty()) {
      throw InputError(ws.SparseDir(), 0, "",
                       "no stereo_pairs.txt and no SfM model in sparse/ (nothing to match)");
    }
    Reconstruction rec;
    if (!summary.model_dir.empty()) rec = ReadColmapModel(summary.model_dir);
    // The work list: given (rectified) pairs, or pairs of the model to rectify here.
    if (summary.given_pairs) {
      for (const StereoPairEntry& e : ReadStereoPairs(pairs_path))
        jobs.push_back({e.left, e.right, e.baseline});
    } else {
      for (const StereoPairChoice& p : SelectStereoPairs(rec, options)) {
        jobs.push_back({rec.GetImage(p.image_id1).name, rec.GetImage(p.image_id2).name, 0});
      }
      if (jobs.empty() && run.is_root())
        LogWarning("stereo: the model in {} has no pair fit for stereo", summary.model_dir);
    }
    if (run.is_root()) {
      LogInfo("stereo: {} pairs ({}), cameras from {}{}", jobs.size(),
              summary.given_pairs ? "stereo_pairs.txt" : "chosen from the SfM model",
              summary.model_dir.empty() ? "nowhere (no depth)" : summary.model_dir,
              run.distributed() ? fmt::format(", on {} ranks", run.size()) : std::string());
    }
    const size_t step = static_cast<size_t>(run.size());
    // One matcher for this process's pairs: its buffers are kept when the range changes.
    StereoMatcher matcher(options.match);
    Progress progress("stereo", (jobs.size() + step - 1 - run.rank()) / step);
    for (size_t j = run.rank(); j < jobs.size(); j += step) {
      const StereoJob& job = jobs[j];
      StereoPairSummary s;
      s.name = Stem(job.left) + "_" + Stem(job.right);
      s.left_path = (fs::path(ws.ImagesDir()) / job.left).string();
      s.right_path = (fs::path(ws.ImagesDir()) / job.right).string();
      const std::string out_dir = (out_root / s.name).string();
      if (std::optional<StereoPairSummary> k = KeptPair(run, out_dir, s.name)) {
        mine[j] = std::move(*k);
        ++kept;
        progress.Advance();
        continue;
      }
      try {
        StereoPairProducts p = ComputeModelStereoPair(
            rec, job.left, job.right, ReadBitmap(s.left_path), ReadBitmap(s.right_path),
            summary.given_pairs, job.baseline, options, &matcher, &s);
        s.left_from_world = p.left_from_world;
        WriteStereoPairOutputs(out_dir, p, &s);
        ScoreAgainstTruth(ws, summary.given_pairs, p.disparity, &s);
        s.success = true;
        // Last: a folder with a stereo.json of this key is a finished pair (KeptPair).
        nlohmann::json j_summary = PairJson(s);
        if (!run.key.empty()) j_summary["key"] = run.key;
        WriteStringAtomic((fs::path(out_dir) / "stereo.json").string(), j_summary.dump(2) + "\n");
        if (s.has_depth && options.fuse) {
          fused_here[j] = {std::move(p.depth), std::move(p.colour), p.calibration,
                           p.left_from_world};
        }
      } catch (const WriteError&) {
        throw;  // an output that cannot be written is not a bad pair: the stage has failed
      } catch (const std::exception& e) {  // one bad pair must not take the run down
        s.success = false;
        s.error = e.what();
        LogWarning("stereo: pair {} failed: {}", s.name, e.what());
      }
      mine[j] = std::move(s);
      progress.Advance();
    }
    progress.Done();
  });
  if (kept > 0) LogInfo("stereo: kept {} pairs from an unfinished run", kept);

  // Every pair's summary, in the order of the work list, on rank 0.
  std::vector<StereoPairSummary> pairs(jobs.size());
  if (run.distributed()) {
    nlohmann::json texts = nlohmann::json::array();
    for (const auto& [j, s] : mine) {
      nlohmann::json e = PairJson(s);
      e["index"] = j;
      e["output_dir"] = s.output_dir;
      texts.push_back(std::move(e));
    }
    const std::vector<std::string> gathered = run.communicator->Gather(texts.dump());
    if (!run.is_root()) {
      for (auto& [j, s] : mine) summary.pairs.push_back(std::move(s));
      return summary;
    }
    for (const std::string& text : gathered) {
      for (const nlohmann::json& e : nlohmann::json::parse(text)) {
        const size_t j = e.at("index").get<size_t>();
        MVR_CHECK(j < pairs.size());
        pairs[j] = PairFromJson(e);
        pairs[j].output_dir = e.at("output_dir").get<std::string>();
      }
    }
  } else {
    for (auto& [j, s] : mine) pairs[j] = std::move(s);
  }
  for (StereoPairSummary& s : pairs) summary.num_failed += !s.success;
  summary.pairs = std::move(pairs);

  if (options.fuse) {
    // The pairs in work-list order; those matched elsewhere read back from their folders.
    std::vector<FusionInput> inputs;
    for (size_t j = 0; j < summary.pairs.size(); ++j) {
      const StereoPairSummary& s = summary.pairs[j];
      if (!s.success || !s.has_depth) continue;
      auto here = fused_here.find(j);
      inputs.push_back(here != fused_here.end() ? std::move(here->second) : ReadFusionInput(s));
    }
    if (!inputs.empty()) {
      std::vector<FusionView> views;
      for (const FusionInput& r : inputs) {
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
  }
  summary.total_ms = timer.ElapsedMs();
  fs::create_directories(out_root);
  WriteStringAtomic((out_root / "stereo.json").string(), StereoWorkspaceSummaryToJson(summary));
  return summary;
}

}  // namespace mvr
