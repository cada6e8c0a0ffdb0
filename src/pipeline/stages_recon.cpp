// The matching, sparse (SfM), stereo and hull stages.
#include <filesystem>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/ply.h"
#include "mvr/matching/matching.h"
#include "mvr/pipeline/hull_controller.h"
#include "mvr/pipeline/matching_controller.h"
#include "mvr/pipeline/sparse_controller.h"
#include "mvr/pipeline/stereo_controller.h"
#include "mvr/pipeline/workspace.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/mapping.h"
#include "mvr/stereo/stereo_pipeline.h"
#include "mvr/synth/scene.h"
#include "option_table.h"
#include "stages.h"
#include "truth_scoring.h"

namespace fs = std::filesystem;

namespace mvr::internal {

nlohmann::json ReadManifest(const Workspace& ws) {
  if (!fs::exists(ws.ManifestPath())) return nlohmann::json::object();
  try {
    nlohmann::json j = nlohmann::json::parse(ReadFileToString(ws.ManifestPath()));
    return j.is_object() ? j : nlohmann::json::object();
  } catch (const nlohmann::json::exception& e) {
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
  if (*source == "--camera-model") {
    *camera = MakeKnownCamera(model, params);
    return true;
  }
  try {
    *camera = MakeKnownCamera(model, params);
  } catch (const OptionError& e) {
    // The same check, reported against the manifest: its message without "option FIELD: ".
    const std::string what = e.what(), prefix = "option " + e.field() + ": ";
    throw InputError(
        *source, 0, e.field(),
        what.compare(0, prefix.size(), prefix) == 0 ? what.substr(prefix.size()) : what);
  }
  return true;
}

Camera MakeKnownCamera(const std::string& model, const std::string& params) {
  Camera c;
  c.camera_id = 1;
  c.model_id = CameraModelIdFromName(model);
  if (c.model_id == CameraModelId::kInvalid) {
    throw OptionError("camera_model", "unknown camera model \"" + model + "\"");
  }
  std::string why;
  if (!c.SetParamsFromString(params, &why)) {
    throw OptionError("camera_params", "malformed parameter list: " + why);
  }
  // The size comes from the images later; any size lets the parameters be checked now (count
  // for the model, finite, positive focal length), before a stage runs on them.
  Camera sized = c;
  sized.width = sized.height = 1;
  if (!sized.VerifyParams(&why)) {
    throw OptionError("camera_params", model + " \"" + params + "\": " + why);
  }
  c.has_prior_focal_length = true;
  return c;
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

// Whether there are at least two images to match or map, and if not, why: the images of the
// input, or for a workspace whose features were made elsewhere, its feature files.
StageDecision NeedsTwoImages(const Workspace& ws) {
  if (ws.input().kind == InputKind::kScene) return {true, ""};  // rendered before it runs
  const size_t images =
      fs::is_directory(ws.ImagesDir()) ? ListImageFiles(ws.ImagesDir()).size() : 0;
  const size_t features = ws.ListFeatureImages().size();
  if (std::max(images, features) >= 2) return {true, ""};
  return {false, fmt::format("fewer than 2 images ({} in {}, {} feature files in {})", images,
                             ws.ImagesDir(), features, ws.FeaturesDir())};
}

// ---------------------------------------------------------------------------------------------
class MatchingStage : public Stage {
 public:
  explicit MatchingStage(const StageContext& c) : context_(c) {
    MatchingOptions& m = options_.matching;
    m.num_threads = c.options->num_threads;
    m.verification.random_seed = c.options->seed;
    table_
        .Add("pairs", &pairs_, std::string("auto"),
             "auto (exhaustive up to exhaustive_max_images, else sequential for ordered input, "
             "retrieval otherwise), exhaustive, sequential, retrieval, or a file of NAME1 NAME2 "
             "lines")
        .Check(
            [this] {
              return pairs_ == "auto" || pairs_ == "exhaustive" || pairs_ == "sequential" ||
                     pairs_ == "retrieval" || fs::exists(pairs_);
            },
            "auto, exhaustive, sequential, retrieval or an existing pair-list file")
        .Add("exhaustive_max_images", &exhaustive_max_images_, 40,
             "pairs = auto: exhaustive up to this many images")
        .Add("window", &m.pairs.window,
             "sequential: each image with the next N (retrieval: the sequence distance of a "
             "loop candidate)")
        .Add("num_neighbors", &m.pairs.retrieval.num_neighbors,
             "retrieval: most similar images per image")
        .Add("num_words", &m.pairs.retrieval.num_words, "retrieval: visual words (0: automatic)")
        .Add("retrieval_window", &m.pairs.retrieval_add_window,
             "retrieval: also match the sequential window")
        .Add("loop_retrieval", &m.pairs.sequential_add_retrieval,
             "sequential: also match the retrieval neighbours (loop closures)")
        .Add("expand_loops", &m.pairs.expand_loops,
             "sequential / retrieval: also match the sequence neighbours of verified loop pairs")
        .Add("expand_loops_max_per_image", &m.pairs.expand_loops_max_per_image,
             "sequential / retrieval: the loop expansion adds at most this many pairs per image "
             "(0: no limit)")
        .Add("matcher", &matcher_, std::string("auto"),
             "auto (by the size of the feature sets), bruteforce or flann")
        .Choices({"auto", "bruteforce", "flann"})
        .Add("max_ratio", &m.matcher.max_ratio, "Lowe's ratio test (1: off)")
        .Add("max_distance", &m.matcher.max_distance,
             "Largest normalised descriptor distance of a match (2: off)")
        .Add("cross_check", &m.matcher.cross_check, "Keep mutual nearest neighbours only")
        .Add("max_error_px", &m.verification.max_error_px, "RANSAC threshold, pixels")
        .Add("inlier_max_error_px", &m.verification.inlier_max_error_px,
             "Residual of the inliers kept, pixels")
        .Add("min_num_inliers", &m.verification.min_num_inliers, "Fewest inliers of a pair")
        .Add("significance_sigmas", &m.verification.significance_sigmas,
             "Inliers needed above chance, in standard deviations")
        // On in the pipeline: it only acts where an image hangs on a single verified pair, and
        // there a rescued pair is what the triangle checks and the tracks need.
        .Add("weak_image_min_pairs", &m.weak_image_min_pairs, 2,
             "An image with fewer verified pairs has its other pairs verified again at "
             "weak_image_min_num_inliers (0: never)")
        .Add("weak_image_min_num_inliers", &m.weak_image_min_num_inliers,
             "Fewest inliers of a pair verified again for a weak image")
        // Guided matching of large feature sets, off in the library: at the pipeline's feature
        // budget it makes matching much faster without losing accuracy (`mvrecon bench`).
        .Add("guided_prescreen_features", &m.guided_prescreen_features, 1024,
             "Guided matching: prescreen each pair on this many strongest features (0: off)")
        .Add("guided_epipolar", &m.guided_epipolar,
             "Guided matching: candidates along the epipolar line only (false: the prescreen "
             "only rejects pairs, the others are brute-forced)")
        .Add("guided_global_check", &m.guided_global_check,
             "Guided matching: keep a guided match only where the image-wide brute force agrees")
        .Add("guided_band_px", &m.guided_band_px,
             "Guided matching: candidates within this distance of the epipolar line, pixels")
        .Add("guided_max_ratio", &m.guided_max_ratio, "Guided matching: ratio test")
        .Add("guided_min_inliers", &m.guided_min_inliers,
             "Guided matching: inliers of the prescreen to go on with the pair")
        .Add("guided_significance_sigmas", &m.guided_significance_sigmas,
             "Guided matching: prescreen inliers above chance, in standard deviations")
        .Add("export_colmap", &options_.export_colmap_path,
             "Also write COLMAP's match list here (colmap matches_importer --match_type raw); "
             "\"\": no")
        .Add("export_colmap_raw", &export_colmap_raw_,
             "export_colmap writes the putative matches instead of the verified ones")
        .Add("debug_pair", &debug_pair_,
             "NAME1,NAME2: draw the pair's matches into matches/debug/ (\"\": the first two "
             "images)");
    c.ReadOptions(table_);
    MVR_CHECK(ParseMatcherType(matcher_, &m.matcher.type));  // one of the declared choices
    options_.export_colmap_verified = !export_colmap_raw_;
    if (!debug_pair_.empty()) {
      const std::vector<std::string> names = Split(debug_pair_, ",");
      if (names.size() != 2) {
        throw OptionError("matching.debug_pair",
                          "expected NAME1,NAME2, got \"" + debug_pair_ + "\"");
      }
      options_.debug_pairs = {{names[0], names[1]}};
    }
    c.CheckOptions(table_, [&] { m.Check(); });
  }
  const MatchWorkspaceOptions& options() const { return options_; }
  std::string Name() const override { return "matching"; }
  std::vector<std::string> DependsOn() const override { return {"features"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.MatchesDir(); }
  std::string OptionsKey() const override {
    return table_.Key() + "seed=" + std::to_string(context_.options->seed) +
           ";camera=" + context_.options->camera_model + context_.options->camera_params;
  }
  std::vector<OptionInfo> DescribeOptions() const override { return table_.Describe(); }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    if (fs::exists(ws.ManifestPath())) h->AddFile(ws.ManifestPath());
    if (fs::exists(pairs_)) h->AddFile(pairs_);
  }
  StageDecision Needed(const Workspace& ws) const override { return NeedsTwoImages(ws); }
  void Prepare(const StageRunContext& context) override { run_ = context; }
  bool Distributed() const override { return true; }  // by blocks of pairs
  void Run(const Workspace& ws, StageReport* report) override {
    MatchWorkspaceOptions o = options_;
    MatchingOptions& m = o.matching;
    const std::vector<std::string> names = ws.ListFeatureImages();
    const size_t n = names.size();
    const bool ordered = ReadManifest(ws).value("ordered_sequence", false);
    std::string mode = pairs_;
    if (mode == "auto") {
      mode = static_cast<int>(n) <= exhaustive_max_images_ ? "exhaustive"
             : ordered                                     ? "sequential"
                                                           : "retrieval";
      if (run_.rank() == 0) {
        LogInfo("matching: {} pairs ({} images{})", mode, n, ordered ? ", ordered" : "");
      }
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
    if (o.debug_pairs.empty() && names.size() >= 2) o.debug_pairs = {{names[0], names[1]}};
    const DistributedRun d = run_.Share();
    const MatchingSummary s = MatchWorkspace(ws, o, d);
    if (run_.rank() != 0) return;  // rank 0 reports every rank's pairs
    MatchingResult result;
    result.images = static_cast<int64_t>(n);
    result.pairs_tested = static_cast<int64_t>(s.pair_selection.num_pairs);
    result.pairs_verified = static_cast<int64_t>(s.num_pairs_verified);
    result.inlier_matches = static_cast<int64_t>(s.num_inlier_matches);
    result.known_intrinsics = !m.cameras.empty();
    result.pair_mode_exhaustive = mode == "exhaustive";
    if (s.num_pairs_prescreened > 0) {
      result.prescreen = {static_cast<int64_t>(s.num_pairs_prescreened),
                          static_cast<int64_t>(s.num_pairs_prescreen_failed),
                          static_cast<int64_t>(s.num_pairs_guided)};
    }
    if (s.num_pairs_weak_image_verified > 0) {
      result.pairs_weak_image_verified = static_cast<int64_t>(s.num_pairs_weak_image_verified);
    }
    report->result = result;
  }

 private:
  StageContext context_;
  MatchWorkspaceOptions options_;
  StageRunContext run_;
  std::string pairs_;
  std::string matcher_;
  int exhaustive_max_images_ = 0;
  bool export_colmap_raw_ = false;
  std::string debug_pair_;
  OptionTable table_{"matching"};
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
    table_
        .Add("known_poses", &known_poses_, std::string("auto"),
             "auto: the input's known_poses/ (a COLMAP model) when it has one; gt: the ground "
             "truth's poses (checks triangulation alone); off: always map; or a model folder")
        .Add("mapper", &mapper_, std::string("auto"),
             "incremental, global, or auto (with known focal lengths - given, EXIF or from the "
             "view graph - global where the incremental mapper leaves connected views "
             "unregistered or gives several models; its model is kept if it holds and agrees with "
             "the incremental one and registers more)")
        .Choices({"incremental", "global", "auto"})
        .Add("global_triplets", &options_.global.triplets.enabled,
             "Global mapper: each pair's rotation from a bundle adjustment of a triangle of views "
             "on their common points, where one fits (resolves the two-view bas-relief ambiguity "
             "of narrow fields of view)")
        .Add("global_triplet_min_unreliable_share", &options_.global.triplets.min_unreliable_share,
             "Global mapper: triangles only when at least this share of the pairs barely "
             "triangulate (0: always)")
        .Add("global_triplet_min_points", &options_.global.triplets.min_tracks,
             "Global mapper: points seen in all three views a triangle needs to be adjusted")
        .Add("loop_closing", &loop_closing_, std::string("auto"),
             "auto: unless the manifest says the path does not close a loop; on; off")
        .Choices({"auto", "on", "off"})
        .Add("partition", &partition_, std::string("auto"),
             "Partitioned mapping: the view graph cut into overlapping clusters (METIS where "
             "built with it), each mapped by sparse.mapper, merged by Sim(3) on shared views, "
             "then adjusted as one; auto: from partition_min_views connected views; on; off")
        .Choices({"auto", "on", "off"})
        .Add("partition_min_views", &options_.partition_min_views,
             "partition auto: partitioned mapping from this many connected views")
        .Add("partition_max_cluster_views", &options_.partitioned.partition.max_cluster_views,
             "Partitioned mapping: ceil(views / this) clusters before the overlap")
        .Add("partition_overlap_views", &options_.partitioned.partition.overlap_views,
             "Partitioned mapping: views each cluster takes from each neighbouring cluster (the "
             "most strongly matched), shared for the merge")
        .Add("partition_parallel_clusters", &options_.partitioned.num_parallel_clusters,
             "Partitioned mapping: clusters mapped at once, the threads split between them (0: "
             "one per thread; memory grows with it)")
        .Add("loop_min_gap", &m.graph.loop_min_sequence_gap,
             "Pairs at least this far apart in the sequence are loop pairs")
        .Add("refine_intrinsics", &options_.camera.refine_intrinsics,
             "Refine known intrinsics too (estimated ones always are)")
        .Add("refine_principal_point", &options_.camera.refine_principal_point,
             "Also refine the principal point when refining intrinsics (in every global BA)")
        .Add("principal_point_if_determined", &options_.camera.principal_point_if_determined,
             "Estimated intrinsics: refine the principal point in one last BA of each model, kept "
             "where its standard deviation is at most principal_point_max_std_deg")
        .Add("principal_point_max_std_deg", &options_.camera.principal_point_max_std_deg,
             "Largest standard deviation of a kept principal point, as an angle at the focal "
             "length")
        .Add("use_exif", &options_.camera.use_exif,
             "Without known intrinsics: EXIF focal lengths as priors, cameras grouped by make, "
             "model, size and focal length")
        .Add("focal_from_view_graph", &options_.calibrate_from_view_graph,
             "Without known intrinsics or EXIF: focal lengths from the verified pairs' "
             "fundamental matrices where they agree (else the size-based guess)")
        .Add("single_camera", &options_.camera.single_camera,
             "One camera shared by the images of one size (false: one per image)")
        .Add("estimated_camera_model", &options_.camera.model,
             "Camera model estimated when no intrinsics are known (COLMAP name)")
        .Add("local_ba", &local_ba_, std::string("new_image"),
             "Local BA after each image: new_image (it and its young points) or local_images "
             "(COLMAP's: it, its neighbours and all their points)")
        .Choices({"new_image", "local_images"})
        .Add("local_ba_num_images", &m.local_ba_num_images, "local_images: images in local BA")
        .Add("global_ba_images_ratio", &m.global_ba_images_ratio,
             "Global BA when the model has grown by this ratio")
        .Add("multiple_models", &m.multiple_models,
             "Start new models from the images left over (sparse/1, ...)")
        .Add("final_ba_min_track_length", &m.final_ba_min_track_length,
             "The final adjustments take the poses from tracks of at least this many images "
             "(2: every point)")
        .Add("final_ba_function_tolerance", &m.final_ba.function_tolerance,
             "The final adjustments stop when an iteration lowers the cost by less than this "
             "share of it")
        .Add("global_ba_function_tolerance", &m.global_ba.function_tolerance,
             "The global adjustments stop when an iteration lowers the cost by less than this "
             "share of it")
        .Add("final_ba_loss", &final_ba_loss_, std::string(LossTypeName(m.final_ba.loss)),
             "Loss of the final adjustments: trivial (least squares), huber, cauchy or soft_l1")
        .Choices({"trivial", "huber", "cauchy", "soft_l1"})
        .Add("final_ba_loss_sigmas", &m.final_ba.loss_scale_sigmas,
             "The final adjustments' robust loss bends at this many robust standard deviations "
             "of the model's residuals (0: at final_ba_loss_min_px)")
        .Add("final_ba_loss_min_px", &m.final_ba.loss_scale,
             "The final adjustments' robust loss bends at this many pixels at least")
        .Add("two_view_tracks", &two_view_tracks_,
             "Also triangulate tracks seen in only two images (unconfirmed matches; off as in "
             "COLMAP; the initial pair's points are kept either way)");
    c.ReadOptions(table_);
    m.triangulation.ignore_two_view_tracks = !two_view_tracks_;
    m.final_ba.loss = LossTypeFromName(final_ba_loss_);          // one of the declared choices
    MVR_CHECK(ParseMapperType(mapper_, &options_.mapper_type));  // one of the declared choices
    MVR_CHECK(ParsePartitionMode(partition_, &options_.partition));
    m.local_ba_mode = local_ba_ == "new_image"
                          ? IncrementalMapperOptions::LocalBAMode::kNewImage
                          : IncrementalMapperOptions::LocalBAMode::kLocalImages;
    c.CheckOptions(table_, [&] {
      options_.camera.Check();
      m.Check();
      MVR_CHECK_OPTION(options_.partition_min_views >= 2, "sparse.partition_min_views",
                       "must be >= 2");
      options_.partitioned.partition.Check();
    });
  }
  std::string Name() const override { return "sparse"; }
  std::vector<std::string> DependsOn() const override { return {"matching"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.SparseDir(); }
  std::string OptionsKey() const override {
    return table_.Key() + "seed=" + std::to_string(context_.options->seed) +
           ";camera=" + context_.options->camera_model + context_.options->camera_params;
  }
  std::vector<OptionInfo> DescribeOptions() const override { return table_.Describe(); }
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
  StageDecision Needed(const Workspace& ws) const override { return NeedsTwoImages(ws); }
  void Prepare(const StageRunContext& context) override { run_ = context; }
  // By clusters of a partitioned mapping (rank 0 alone maps an unpartitioned view graph).
  bool Distributed() const override { return true; }
  void Run(const Workspace& ws, StageReport* report) override {
    MappingOptions o = options_;
    const nlohmann::json manifest = ReadManifest(ws);
    // No closed loop (a manifest that says so) -> no loop closing.
    if (loop_closing_ == "off" || (loop_closing_ == "auto" && manifest.contains("closed_loop") &&
                                   !manifest.at("closed_loop").get<bool>())) {
      o.loop_closing = false;
    }
    // Views in no particular order (a manifest that says so): a gap in the name order says
    // nothing about a loop, so no pair is a loop pair; otherwise, with loop closing off, every
    // pair far apart in name order would be left out of the mapper's graph.
    if (manifest.contains("ordered_sequence") && !manifest.at("ordered_sequence").get<bool>()) {
      o.mapper.graph.loop_min_sequence_gap = 0;
    }
    Camera camera;
    std::string source;
    if (KnownCamera(ws, *context_.options, &camera, &source)) {
      o.camera.model = CameraModelName(camera.model_id);
      o.camera.params = camera.params;
    }
    MapWorkspaceOptions wo;
    wo.mapping = o;
    wo.known_poses_dir = KnownPosesDir(ws);
    if (!wo.known_poses_dir.empty() && run_.rank() == 0) {
      LogInfo("sparse: known poses in {}: triangulating instead of mapping", wo.known_poses_dir);
    }
    const DistributedRun d = run_.Share();
    const MappingSummary s = MapWorkspace(ws, wo, d);
    if (run_.rank() != 0) return;  // rank 0 merged the clusters and reports the stage
    SparseResult result;
    result.known_poses = !wo.known_poses_dir.empty();
    result.images = static_cast<int64_t>(s.num_images);
    result.models = static_cast<int64_t>(s.models.size());
    result.loop_closing = o.loop_closing;
    result.mapper_global = s.mapper_name == "global";
    result.ran_global_mapper = s.ran_global;
    if (!s.mapper_reason.empty()) LogInfo("sparse: {}", s.mapper_reason);
    if (!s.models.empty()) {
      const MappingModelSummary& m = s.models[0];
      result.model = {static_cast<int64_t>(m.num_registered), static_cast<int64_t>(m.num_points),
                      m.mean_track_length, m.mean_reprojection_error};
    }
    for (const LoopClosureReport& l : s.mapper.loop_closures) result.loops_closed += l.closed;
    for (const std::string& u : s.unregistered) report->warnings.push_back("not registered: " + u);
    if (s.ground_truth.available) {
      const MappingGroundTruthScores& g = s.ground_truth;
      result.truth = {
          g.num_gt_images ? static_cast<double>(g.num_registered) / g.num_gt_images : 0.0,
          g.rotation_error_deg_median, g.center_error_rel_median, g.auc_3deg, g.final_drift_rel};
    }
    report->result = result;
    if (!s.success) throw Error("no model could be built (see sparse/summary.json)");
  }

 private:
  StageContext context_;
  MappingOptions options_;
  std::string loop_closing_;
  std::string mapper_;
  std::string partition_;
  std::string known_poses_;
  std::string local_ba_;
  bool two_view_tracks_ = false;
  std::string final_ba_loss_;
  StageRunContext run_;
  OptionTable table_{"sparse"};
};

// ---------------------------------------------------------------------------------------------
class StereoStage : public Stage {
 public:
  explicit StereoStage(const StageContext& c) : context_(c) {
    options_.match.num_threads = c.options->num_threads;
    // The enums' defaults by name (the library's).
    method_ = StereoMethodName(options_.match.method);
    cost_ = StereoCostName(options_.match.sgm.cost);
    const SubpixelFit fit = options_.match.sgm.subpixel;
    subpixel_ = fit == SubpixelFit::kNone       ? "none"
                : fit == SubpixelFit::kParabola ? "parabola"
                                                : "equiangular";
    table_
        .Add("pairs", &pairs_, std::string("auto"),
             "auto: the input's stereo_pairs.txt; model: neighbouring pairs of the SfM model; off")
        .Choices({"auto", "model", "off"})
        // The library matches every pair it is given; a model of many images has many
        // neighbouring pairs, and the stage bounds the time the dense step takes.
        .Add("max_pairs", &options_.max_pairs, 8, "At most this many pairs (0: all)")
        .Add("method", &method_,
             "sgm (ours), opencv-sgbm (StereoSGBM 3-way), opencv-sgbm-5dir, opencv-sgbm-hh, "
             "opencv-bm")
        .Choices({"sgm", "opencv-sgbm", "opencv-sgbm-5dir", "opencv-sgbm-hh", "opencv-bm"})
        .Add("min_disparity", &options_.match.min_disparity,
             "Smallest disparity searched when the scene gives no range")
        .Add("num_disparities", &options_.match.num_disparities,
             "Disparities searched (from min_disparity) when the scene gives no range")
        .Add("range_from_scene", &options_.range_from_scene,
             "Disparity range from the sparse points both views see")
        .Add("num_paths", &options_.match.sgm.num_paths, "SGM paths: 4 or 8")
        .Add("cost", &cost_, "SGM matching cost")
        .Choices(
            {"census9x7", "census9x7-sparse", "census5x5", "ad-gradient", "census+ad-gradient"})
        .Add("p1", &options_.match.sgm.p1, "SGM penalty for disparity changes of 1")
        .Add("p2", &options_.match.sgm.p2, "SGM penalty for larger jumps (lowered across edges)")
        .Add("uniqueness", &options_.match.sgm.uniqueness_ratio,
             "SGM uniqueness margin in percent (0: off)")
        .Add("lr_max_diff", &options_.match.sgm.lr_max_diff,
             "SGM left-right check tolerance (-1: off)")
        .Add("speckle_size", &options_.match.sgm.speckle_window_size,
             "SGM: remove regions below this size")
        .Add("subpixel", &subpixel_, "SGM sub-pixel fit")
        .Choices({"none", "parabola", "equiangular"})
        .Add("fill_holes", &options_.match.sgm.fill_holes,
             "SGM: fill invalid pixels with the background disparity")
        .Add("simd", &options_.match.sgm.use_simd,
             "SGM: the AVX2 kernels where the CPU has them (false: scalar, identical results)")
        .Add("avx512", &options_.match.sgm.use_avx512,
             "SGM: the AVX-512 kernels where the CPU has them (identical results)")
        .Add("point_stride", &options_.point_stride, "points.ply: every n-th pixel")
        .Add("fuse", &options_.fuse, "Fuse the pairs' points into stereo/fused.ply")
        .Add("min_consistent", &options_.fusion.min_consistent_views,
             "Fusion: keep points that this many other pairs confirm (0: all)")
        .Add("voxel", &options_.fusion.voxel_size, "Fusion voxel size (0: automatic)");
    c.ReadOptions(table_);
    // The names are among the declared choices.
    MVR_CHECK(StereoMethodFromName(method_, &options_.match.method));
    MVR_CHECK(StereoCostFromName(cost_.c_str(), &options_.match.sgm.cost));
    options_.match.sgm.subpixel = subpixel_ == "none"       ? SubpixelFit::kNone
                                  : subpixel_ == "parabola" ? SubpixelFit::kParabola
                                                            : SubpixelFit::kEquiangular;
    c.CheckOptions(table_, [&] { options_.Check(); });
  }
  const StereoWorkspaceOptions& options() const { return options_; }
  std::string Name() const override { return "stereo"; }
  std::vector<std::string> DependsOn() const override { return {"sparse"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.StereoDir(); }
  std::string OptionsKey() const override { return table_.Key(); }
  std::vector<OptionInfo> DescribeOptions() const override { return table_.Describe(); }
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
  void Prepare(const StageRunContext& context) override { run_ = context; }
  bool Distributed() const override { return true; }  // by pair
  void Run(const Workspace& ws, StageReport* report) override {
    const StereoWorkspaceSummary s =
        RunStereoWorkspace(ws, options_, /*use_given_pairs=*/pairs_ != "model", run_.Share());
    if (run_.rank() != 0) return;  // rank 0 gathered every rank's pairs and reports them
    StereoResult result;
    result.pairs = static_cast<int64_t>(s.pairs.size());
    result.failed_pairs = static_cast<int64_t>(s.num_failed);
    result.fused_points = static_cast<int64_t>(s.fusion.num_output_points);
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
      if (!p.truth_error.empty())
        report->warnings.push_back(p.name + ": not scored: " + p.truth_error);
      if (!p.scored) continue;
      bad2 += p.truth.bad2;
      epe += p.truth.epe;
      ++scored;
    }
    const size_t ok = s.pairs.size() - s.num_failed;
    if (ok > 0) result.matched = {valid / ok, compute_ms / ok};
    if (scored > 0) result.truth = {bad2 / scored, epe / scored};
    report->result = result;
    if (ok == 0) throw Error("no stereo pair could be matched");
  }

 private:
  StageContext context_;
  StereoWorkspaceOptions options_;
  StageRunContext run_;
  std::string pairs_, method_, cost_, subpixel_;
  OptionTable table_{"stereo"};
};

}  // namespace

void DeclareHullOptions(OptionTable* table, HullRunOptions* o) {
  table->Add("resolution", &o->carving.resolution, "Voxels along the longest side")
      .Add("color", &o->color, "Colour the mesh from the images")
      .Add("max_views", &o->max_views, "Carve with at most this many views (0: all)");
}

namespace {

// ---------------------------------------------------------------------------------------------
class HullStage : public Stage {
 public:
  explicit HullStage(const StageContext& c) : context_(c) {
    options_.carving.num_threads = c.options->num_threads;
    DeclareHullOptions(&table_, &options_);
    c.ReadOptions(table_);
    // Checked now, so that `plan` refuses what the run would.
    c.CheckOptions(table_, [&] { options_.carving.Check(); });
  }
  std::string Name() const override { return "hull"; }
  std::vector<std::string> DependsOn() const override { return {"sparse"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.HullDir(); }
  std::string OptionsKey() const override { return table_.Key(); }
  std::vector<OptionInfo> DescribeOptions() const override { return table_.Describe(); }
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
    const fs::path truth_path = fs::path(ws.GtDir()) / "object_mesh.ply";
    TruthMesh truth;
    bool have_truth = false;
    if (fs::exists(truth_path) && HasGroundTruthModel(ws)) {
      try {
        have_truth = TruthMeshInModelFrame(ReadColmapText(ws.GtDir()), ReadColmapModel(o.model_dir),
                                           ReadPly(truth_path.string()), &truth.mesh);
        truth.source = truth_path.string() + " (in the model's frame)";
      } catch (const Error& e) {
        report->warnings.push_back(std::string("true mesh not used: ") + e.what());
      }
    }
    const HullRunSummary s = RunHull(o, have_truth ? &truth : nullptr);
    HullResult result;
    result.views = static_cast<int64_t>(s.num_views);
    result.triangles = static_cast<int64_t>(s.topology.num_faces);
    result.watertight = s.topology.IsWatertight();
    result.carve_seconds = s.time_hull_s;
    result.silhouette_mean_iou = s.silhouette_mean_iou;
    for (const std::string& w : s.warnings) report->warnings.push_back(w);
    if (s.evaluated) {
      result.truth = {s.evaluation.iou, s.evaluation.chamfer_mean_rel, s.evaluation.containment};
    }
    report->result = result;
    if (s.carving.empty) throw Error("the hull is empty (see hull/hull.json)");
  }

 private:
  StageContext context_;
  HullRunOptions options_;
  OptionTable table_{"hull"};
};

}  // namespace

std::unique_ptr<Stage> MakeMatchingStage(const StageContext& c) {
  return std::make_unique<MatchingStage>(c);
}
MatchingOptions MatchingStageOptions(const StageContext& c) {
  return MatchingStage(c).options().matching;
}
std::unique_ptr<Stage> MakeSparseStage(const StageContext& c) {
  return std::make_unique<SparseStage>(c);
}
std::unique_ptr<Stage> MakeStereoStage(const StageContext& c) {
  return std::make_unique<StereoStage>(c);
}
StereoWorkspaceOptions StereoStageOptions(const StageContext& c) {
  return StereoStage(c).options();
}
std::unique_ptr<Stage> MakeHullStage(const StageContext& c) {
  return std::make_unique<HullStage>(c);
}

}  // namespace mvr::internal
