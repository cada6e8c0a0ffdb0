// The matching, sparse (SfM), stereo and hull stages.
#include <filesystem>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/eval/stereo_metrics.h"
#include "mvr/features/batch.h"
#include "mvr/hull/run_hull.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
#include "mvr/matching/matching.h"
#include "mvr/sfm/mapping.h"
#include "mvr/stereo/stereo_pipeline.h"
#include "mvr/synth/scene.h"
#include "option_table.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr::internal {

nlohmann::json ReadManifest(const Workspace& ws) {
  if (!fs::exists(ws.ManifestPath())) return nlohmann::json::object();
  try {
    nlohmann::json j = nlohmann::json::parse(ReadFileToString(ws.ManifestPath()));
    return j.is_object() ? j : nlohmann::json::object();
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(ws.ManifestPath(), 0, "", std::string("malformed JSON: ") + e.what());
  }
}

bool KnownCamera(const Workspace& ws, const ReconstructOptions& options, Camera* camera,
                 std::string* source) {
  std::string model = options.camera_model, params = options.camera_params;
  *source = "--camera-model";
  if (model.empty()) {
    const nlohmann::json m = ReadManifest(ws);
    if (!m.value("known_intrinsics", false) || !m.contains("camera_model")) return false;
    model = m.at("camera_model").get<std::string>();
    params.clear();
    for (const auto& v : m.at("camera_params")) params += fmt::format("{:.17g},", v.get<double>());
    if (!params.empty()) params.pop_back();
    *source = ws.ManifestPath();
  }
  Camera c;
  c.camera_id = 1;
  c.model_id = CameraModelIdFromName(model);
  if (c.model_id == CameraModelId::kInvalid) {
    throw InputError(*source, 0, "camera_model", "unknown camera model \"" + model + "\"");
  }
  if (!c.SetParamsFromString(params)) {
    throw InputError(*source, 0, "camera_params", "malformed parameter list \"" + params + "\"");
  }
  c.has_prior_focal_length = true;
  *camera = c;
  return true;
}

bool HasGroundTruthModel(const Workspace& ws) {
  return fs::exists(fs::path(ws.GtDir()) / "images.txt") ||
         fs::exists(fs::path(ws.GtDir()) / "images.bin");
}

namespace {

// For a scene input (not necessarily rendered yet): what the scene file declares.
struct SceneFacts {
  bool has_masks = false;
  bool has_stereo_pairs = false;
};
SceneFacts ReadSceneFacts(const Workspace& ws) {
  const SceneDescription scene = LoadScene(ws.input().source);
  return {scene.HasMasks(), !scene.stereo_pairs.empty()};
}

size_t CountImages(const Workspace& ws) {
  return fs::is_directory(ws.ImagesDir()) ? ListImageFiles(ws.ImagesDir()).size() : 0;
}

// ---------------------------------------------------------------------------------------------
class MatchingStage : public Stage {
 public:
  explicit MatchingStage(const StageContext& c) : context_(c) {
    MatchingOptions& m = options_.matching;
    m.num_threads = c.options->num_threads;
    m.verification.random_seed = c.options->seed;
    // Guided matching for large feature sets (on the 36-view orbit at ~5,800 features per image:
    // matching 9.5 -> 2.4 s, median rotation error 0.0128 -> 0.0121 deg).
    m.guided_prescreen_features = 1024;
    table_.Bind("pairs", &pairs_)
        .Bind("exhaustive_max_images", &exhaustive_max_images_)
        .Bind("window", &m.pairs.window)
        .Bind("num_neighbors", &m.pairs.retrieval.num_neighbors)
        .Bind("expand_loops", &m.pairs.expand_loops)
        .Bind("matcher", &matcher_)
        .Bind("max_ratio", &m.matcher.max_ratio)
        .Bind("cross_check", &m.matcher.cross_check)
        .Bind("max_error_px", &m.verification.max_error_px)
        .Bind("min_num_inliers", &m.verification.min_num_inliers)
        .Bind("guided_prescreen_features", &m.guided_prescreen_features)
        .Bind("guided_band_px", &m.guided_band_px)
        .Bind("guided_max_ratio", &m.guided_max_ratio)
        .Bind("guided_min_inliers", &m.guided_min_inliers)
        .Bind("guided_significance_sigmas", &m.guided_significance_sigmas);
    table_.Read(c.Section(Name()), c.config_file, Name());
    if (!ParseMatcherType(matcher_, &m.matcher.type)) {
      throw InputError(c.config_file, 0, "matching.matcher",
                       "unknown matcher \"" + matcher_ + "\" (auto, bruteforce, flann)");
    }
    if (pairs_ != "auto" && pairs_ != "exhaustive" && pairs_ != "sequential" &&
        pairs_ != "retrieval" && !fs::exists(pairs_)) {
      throw InputError(
          c.config_file, 0, "matching.pairs",
          "expected auto, exhaustive, sequential, retrieval or a pair-list file, got \"" + pairs_ +
              "\"");
    }
    m.Check();
  }
  std::string Name() const override { return "matching"; }
  std::vector<std::string> DependsOn() const override { return {"features"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.MatchesDir(); }
  std::string OptionsKey() const override {
    return table_.Key() + "seed=" + std::to_string(context_.options->seed) +
           ";camera=" + context_.options->camera_model + context_.options->camera_params;
  }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    if (fs::exists(ws.ManifestPath())) h->AddFile(ws.ManifestPath());
    if (fs::exists(pairs_)) h->AddFile(pairs_);
  }
  StageDecision Needed(const Workspace& ws) const override {
    if (ws.input().kind != InputKind::kScene && CountImages(ws) < 2)
      return {false, "fewer than 2 images"};
    return {true, ""};
  }
  void Run(const Workspace& ws, StageReport* report) override {
    MatchWorkspaceOptions o = options_;
    MatchingOptions& m = o.matching;
    const std::vector<std::string> names = ListFeatureImages(ws.root());
    const size_t n = names.size();
    const bool ordered = ReadManifest(ws).value("ordered_sequence", false);
    std::string mode = pairs_;
    if (mode == "auto") {
      mode = static_cast<int>(n) <= exhaustive_max_images_ ? "exhaustive"
             : ordered                                     ? "sequential"
                                                           : "retrieval";
      LogInfo("matching: {} pairs ({} images{})", mode, n, ordered ? ", ordered" : "");
    }
    if (mode == "exhaustive") {
      m.pairs.mode = PairSelectionMode::kExhaustive;
    } else if (mode == "sequential") {
      m.pairs.mode = PairSelectionMode::kSequential;  // with retrieval for the loops
    } else if (mode == "retrieval") {
      m.pairs.mode = PairSelectionMode::kRetrieval;
    } else {
      m.pairs.mode = PairSelectionMode::kFile;
      m.pairs.pair_list_path = mode;
    }
    m.pairs.retrieval.random_seed = context_.options->seed;
    Camera camera;
    std::string source;
    if (KnownCamera(ws, *context_.options, &camera, &source)) m.cameras = {camera};
    if (names.size() >= 2) o.debug_pairs = {{names[0], names[1]}};
    o.images_dir = ws.ImagesDir();
    const MatchingSummary s = MatchWorkspace(ws.root(), o);
    report->counts["images"] = static_cast<double>(n);
    report->counts["pairs_tested"] = static_cast<double>(s.pair_selection.num_pairs);
    report->counts["pairs_verified"] = static_cast<double>(s.num_pairs_verified);
    report->counts["inlier_matches"] = static_cast<double>(s.num_inlier_matches);
    report->counts["known_intrinsics"] = m.cameras.empty() ? 0 : 1;
    report->counts["pair_mode_exhaustive"] = mode == "exhaustive";
    if (s.num_pairs_prescreened > 0) {
      report->counts["pairs_prescreened"] = s.num_pairs_prescreened;
      report->counts["pairs_prescreen_rejected"] = s.num_pairs_prescreen_failed;
      report->counts["pairs_guided"] = s.num_pairs_guided;
    }
  }

 private:
  StageContext context_;
  MatchWorkspaceOptions options_;
  std::string pairs_ = "auto";
  std::string matcher_ = "auto";
  int exhaustive_max_images_ = 40;  // auto: exhaustive up to this many images
  OptionTable table_;
};

// ---------------------------------------------------------------------------------------------
class SparseStage : public Stage {
 public:
  explicit SparseStage(const StageContext& c) : context_(c) {
    options_.num_threads = c.options->num_threads;
    IncrementalMapperOptions& m = options_.mapper;
    m.random_seed = c.options->seed;
    options_.random_seed = c.options->seed;
    m.num_threads = c.options->num_threads;
    table_.Bind("known_poses", &known_poses_)
        .Bind("loop_closing", &loop_closing_)
        .Bind("refine_intrinsics", &options_.camera.refine_intrinsics)
        .Bind("single_camera", &options_.camera.single_camera)
        .Bind("camera_model", &options_.camera.model)
        .Bind("local_ba", &local_ba_)
        .Bind("local_ba_num_images", &m.local_ba_num_images)
        .Bind("global_ba_images_ratio", &m.global_ba_images_ratio)
        .Bind("multiple_models", &m.multiple_models);
    table_.Read(c.Section(Name()), c.config_file, Name());
    if (local_ba_ == "new_image") {
      m.local_ba_mode = IncrementalMapperOptions::LocalBAMode::kNewImage;
    } else if (local_ba_ == "local_images") {
      m.local_ba_mode = IncrementalMapperOptions::LocalBAMode::kLocalImages;
    } else {
      throw InputError(c.config_file, 0, "sparse.local_ba",
                       "expected new_image or local_images, got \"" + local_ba_ + "\"");
    }
    m.Check();
    if (loop_closing_ != "auto" && loop_closing_ != "on" && loop_closing_ != "off") {
      throw InputError(c.config_file, 0, "sparse.loop_closing",
                       "expected auto, on or off, got \"" + loop_closing_ + "\"");
    }
  }
  std::string Name() const override { return "sparse"; }
  std::vector<std::string> DependsOn() const override { return {"matching"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.SparseDir(); }
  std::string OptionsKey() const override {
    return table_.Key() + "seed=" + std::to_string(context_.options->seed) +
           ";camera=" + context_.options->camera_model + context_.options->camera_params;
  }
  std::string KnownPosesDir(const Workspace& ws) const {
    if (known_poses_ == "off") return "";
    if (known_poses_ == "gt") return ws.GtDir();
    if (known_poses_ == "auto") {
      // A dataset layout given by the user: FOLDER/images/, FOLDER/known_poses/.
      const fs::path dir = fs::path(ws.input().source) / "known_poses";
      const bool layout = fs::path(ws.ImagesDir()) == fs::path(ws.input().source) / "images";
      return ws.input().kind == InputKind::kFolder && layout && IsColmapModelDir(dir.string())
                 ? dir.string()
                 : "";
    }
    return known_poses_;
  }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    if (fs::exists(ws.ManifestPath())) h->AddFile(ws.ManifestPath());
    const std::string known = KnownPosesDir(ws);
    h->Add("known_poses=" + known);
    for (const char* f : {"cameras.txt", "images.txt"}) {
      const fs::path p = fs::path(known) / f;
      if (!known.empty() && fs::exists(p)) h->AddFile(p.string());
    }
    for (const char* f : {"cameras.txt", "images.txt"}) {
      const fs::path p = fs::path(ws.GtDir()) / f;
      if (fs::exists(p)) h->AddFile(p.string());
    }
  }
  StageDecision Needed(const Workspace& ws) const override {
    if (ws.input().kind != InputKind::kScene && CountImages(ws) < 2)
      return {false, "fewer than 2 images"};
    return {true, ""};
  }
  void Run(const Workspace& ws, StageReport* report) override {
    MappingOptions o = options_;
    const nlohmann::json manifest = ReadManifest(ws);
    // No closed loop (a manifest that says so) -> no loop closing.
    if (loop_closing_ == "off" || (loop_closing_ == "auto" && manifest.contains("closed_loop") &&
                                   !manifest.at("closed_loop").get<bool>())) {
      o.loop_closing = false;
    }
    Camera camera;
    std::string source;
    if (KnownCamera(ws, *context_.options, &camera, &source)) {
      o.camera.model = CameraModelName(camera.model_id);
      o.camera.params = camera.params;
    }
    MapWorkspaceLayout layout = MapWorkspaceLayout::Below(ws.root());
    layout.images_dir = ws.ImagesDir();
    layout.gt_dir = ws.GtDir();
    layout.known_poses_dir = KnownPosesDir(ws);
    if (!layout.known_poses_dir.empty()) {
      LogInfo("sparse: known poses in {}: triangulating instead of mapping",
              layout.known_poses_dir);
    }
    const MappingSummary s = MapWorkspace(layout, o);
    report->counts["known_poses"] = !layout.known_poses_dir.empty();
    report->counts["images"] = static_cast<double>(s.num_images);
    report->counts["models"] = static_cast<double>(s.models.size());
    report->counts["loop_closing"] = o.loop_closing;
    if (!s.models.empty()) {
      const MappingModelSummary& m = s.models[0];
      report->counts["registered"] = static_cast<double>(m.num_registered);
      report->counts["points3D"] = static_cast<double>(m.num_points);
      report->counts["mean_track_length"] = m.mean_track_length;
      report->counts["mean_reprojection_error_px"] = m.mean_reprojection_error;
    }
    size_t loops = 0;
    for (const LoopClosureReport& l : s.mapper.loop_closures) loops += l.closed;
    report->counts["loops_closed"] = static_cast<double>(loops);
    for (const std::string& u : s.unregistered) report->warnings.push_back("not registered: " + u);
    if (s.ground_truth.available) {
      const MappingGroundTruthScores& g = s.ground_truth;
      report->errors["registered_share"] =
          g.num_gt_images ? static_cast<double>(g.num_registered) / g.num_gt_images : 0.0;
      report->errors["rotation_error_deg_median"] = g.rotation_error_deg_median;
      report->errors["center_error_rel_median"] = g.center_error_rel_median;
      report->errors["auc_3deg"] = g.auc_3deg;
      report->errors["final_drift_rel"] = g.final_drift_rel;
    }
    if (!s.success) throw Error("no model could be built (see sparse/summary.json)");
  }

 private:
  StageContext context_;
  MappingOptions options_;
  std::string loop_closing_ = "auto";
  // "auto": the input's known_poses/ folder (a COLMAP model) when it has one; "gt": the ground
  // truth's poses (a check of triangulation alone); "off": always map; or a model folder.
  std::string known_poses_ = "auto";
  std::string local_ba_ = "new_image";  // the new image with its young points; or COLMAP-style
  OptionTable table_;
};

// ---------------------------------------------------------------------------------------------
class StereoStage : public Stage {
 public:
  explicit StereoStage(const StageContext& c) : context_(c) {
    options_.match.num_threads = c.options->num_threads;
    options_.max_pairs = 8;
    table_.Bind("pairs", &pairs_)
        .Bind("max_pairs", &options_.max_pairs)
        .Bind("num_disparities", &options_.match.num_disparities)
        .Bind("range_from_scene", &options_.range_from_scene)
        .Bind("num_paths", &options_.match.sgm.num_paths)
        .Bind("point_stride", &options_.point_stride);
    table_.Read(c.Section(Name()), c.config_file, Name());
    if (pairs_ != "auto" && pairs_ != "model" && pairs_ != "off") {
      throw InputError(c.config_file, 0, "stereo.pairs",
                       "expected auto, model or off, got \"" + pairs_ + "\"");
    }
    options_.Check();
  }
  std::string Name() const override { return "stereo"; }
  std::vector<std::string> DependsOn() const override { return {"sparse"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.StereoDir(); }
  std::string OptionsKey() const override { return table_.Key(); }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    if (fs::exists(ws.StereoPairsPath())) h->AddFile(ws.StereoPairsPath());
  }
  StageDecision Needed(const Workspace& ws) const override {
    if (pairs_ == "off") return {false, "stereo.pairs is off"};
    if (pairs_ == "model") return {true, "pairs of the SfM model (stereo.pairs = model)"};
    if (ws.input().kind == InputKind::kScene) {
      if (ReadSceneFacts(ws).has_stereo_pairs) return {true, "the scene has stereo pairs"};
      return {false,
              "the scene has no stereo pairs; set stereo.pairs = model for pairs of the "
              "SfM model"};
    }
    if (!fs::exists(ws.StereoPairsPath())) {
      return {false, "no stereo pairs (" + ws.StereoPairsPath() +
                         "); set stereo.pairs = model for pairs of the SfM model"};
    }
    return {true, "stereo pairs given"};
  }
  void Run(const Workspace& ws, StageReport* report) override {
    StereoWorkspaceLayout layout = StereoWorkspaceLayout::Below(ws.root());
    layout.images_dir = ws.ImagesDir();
    layout.stereo_pairs_path = pairs_ == "model" ? std::string() : ws.StereoPairsPath();
    layout.gt_dir = ws.GtDir();
    const StereoWorkspaceSummary s = RunStereoWorkspace(layout, options_);
    report->counts["pairs"] = static_cast<double>(s.pairs.size());
    report->counts["failed_pairs"] = static_cast<double>(s.num_failed);
    report->counts["fused_points"] = static_cast<double>(s.fusion.num_output_points);
    double valid = 0, compute_ms = 0;
    // Against the true disparity of the left view, for given (rectified) pairs.
    double bad2 = 0, epe = 0;
    int scored = 0;
    for (const StereoPairSummary& p : s.pairs) {
      if (!p.success) {
        report->warnings.push_back(p.name + ": " + p.error);
        continue;
      }
      valid += p.stats.valid_fraction;
      compute_ms += p.stats.compute_ms;
      const fs::path gt =
          fs::path(ws.GtDir()) / "disparity" / (fs::path(p.left_path).stem().string() + ".pfm");
      if (!s.given_pairs || p.rectified || !fs::exists(gt)) continue;
      try {
        const DisparityMetrics d = EvaluateDisparity(
            ReadPfm((fs::path(p.output_dir) / "disparity.pfm").string()), ReadPfm(gt.string()));
        bad2 += d.bad2;
        epe += d.epe;
        ++scored;
      } catch (const Error& e) {
        report->warnings.push_back(p.name + ": not scored: " + e.what());
      }
    }
    const size_t ok = s.pairs.size() - s.num_failed;
    if (ok > 0) {
      report->counts["valid_fraction"] = valid / ok;
      report->counts["compute_ms_per_pair"] = compute_ms / ok;
    }
    if (scored > 0) {
      report->errors["bad2"] = bad2 / scored;
      report->errors["epe_px"] = epe / scored;
    }
    if (ok == 0) throw Error("no stereo pair could be matched");
  }

 private:
  StageContext context_;
  StereoWorkspaceOptions options_;
  std::string pairs_ = "auto";
  OptionTable table_;
};

// ---------------------------------------------------------------------------------------------
class HullStage : public Stage {
 public:
  explicit HullStage(const StageContext& c) : context_(c) {
    options_.carving.num_threads = c.options->num_threads;
    table_.Bind("resolution", &options_.carving.resolution)
        .Bind("color", &options_.color)
        .Bind("max_views", &options_.max_views);
    table_.Read(c.Section(Name()), c.config_file, Name());
  }
  std::string Name() const override { return "hull"; }
  std::vector<std::string> DependsOn() const override { return {"sparse"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.HullDir(); }
  std::string OptionsKey() const override { return table_.Key(); }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    HashImageFolder(ws.MasksDir(), h);
    const fs::path truth = fs::path(ws.GtDir()) / "object_mesh.ply";
    if (fs::exists(truth)) h->AddFile(truth.string());
  }
  StageDecision Needed(const Workspace& ws) const override {
    if (ws.input().kind == InputKind::kScene) {
      if (!ReadSceneFacts(ws).has_masks) return {false, "the scene marks no object for masks"};
      return {true, "the scene has object masks"};
    }
    if (!fs::is_directory(ws.MasksDir()) || ListImageFiles(ws.MasksDir()).empty()) {
      return {false, "no masks (" + ws.MasksDir() + ")"};
    }
    return {true, "masks given"};
  }
  void Run(const Workspace& ws, StageReport* report) override {
    HullRunOptions o = options_;
    o.model_dir = (fs::path(ws.SparseDir()) / "0").string();
    o.masks_dir = ws.MasksDir();
    o.images_dir = ws.ImagesDir();
    o.out_dir = ws.HullDir();
    // The true mesh lives in the ground-truth frame; the hull in the frame of our model. The
    // truth is brought into the model's frame by the similarity that aligns the cameras.
    const fs::path truth = fs::path(ws.GtDir()) / "object_mesh.ply";
    if (fs::exists(truth) && HasGroundTruthModel(ws)) {
      try {
        const Reconstruction gt = ReadColmapText(ws.GtDir());
        const Reconstruction est = ReadColmapModel(o.model_dir);
        const ModelComparison c = CompareModels(gt, est);
        if (c.aligned) {
          const Sim3d est_from_gt = c.gt_from_est.Inverse();
          PlyData mesh = ReadPly(truth.string());
          for (Eigen::Vector3f& v : mesh.vertices) {
            v = (est_from_gt * v.cast<double>()).cast<float>();
          }
          mesh.normals.clear();
          o.truth_mesh = (fs::path(ws.HullDir()) / "truth_in_model_frame.ply").string();
          WritePly(o.truth_mesh, mesh);
        }
      } catch (const Error& e) {
        report->warnings.push_back(std::string("true mesh not used: ") + e.what());
      }
    }
    const HullRunSummary s = RunHull(o);
    report->counts["views"] = static_cast<double>(s.num_views);
    report->counts["triangles"] = static_cast<double>(s.topology.num_faces);
    report->counts["watertight"] = s.topology.IsWatertight();
    report->counts["carve_seconds"] = s.time_hull_s;
    report->counts["silhouette_mean_iou"] = s.silhouette_mean_iou;
    for (const std::string& w : s.warnings) report->warnings.push_back(w);
    if (s.evaluated) {
      report->errors["iou"] = s.evaluation.iou;
      report->errors["chamfer_mean_rel"] = s.evaluation.chamfer_mean_rel;
      report->errors["containment"] = s.evaluation.containment;
    }
    if (s.carving.empty) throw Error("the hull is empty (see hull/hull.json)");
  }

 private:
  StageContext context_;
  HullRunOptions options_;
  OptionTable table_;
};

}  // namespace

std::unique_ptr<Stage> MakeMatchingStage(const StageContext& c) {
  return std::make_unique<MatchingStage>(c);
}
std::unique_ptr<Stage> MakeSparseStage(const StageContext& c) {
  return std::make_unique<SparseStage>(c);
}
std::unique_ptr<Stage> MakeStereoStage(const StageContext& c) {
  return std::make_unique<StereoStage>(c);
}
std::unique_ptr<Stage> MakeHullStage(const StageContext& c) {
  return std::make_unique<HullStage>(c);
}

}  // namespace mvr::internal
