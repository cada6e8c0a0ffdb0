// match, eval-matches.
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "mvr/core/camera.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/feature_file.h"
#include "mvr/matching/colmap_matcher.h"
#include "mvr/matching/match_evaluation.h"
#include "mvr/matching/matching.h"

namespace mvr::tools {
namespace {

// --camera-model M --camera-params P1,...: one camera shared by every image (size from the
// features).
Camera CameraFromArgs(const std::string& model, const std::string& params) {
  Camera c;
  c.camera_id = 1;
  c.model_id = CameraModelIdFromName(model);
  if (c.model_id == CameraModelId::kInvalid) {
    throw OptionError("--camera-model", "unknown camera model \"" + model + "\"");
  }
  if (!c.SetParamsFromString(params)) {
    throw OptionError("--camera-params", "malformed parameter list \"" + params + "\"");
  }
  Camera sized = c;  // the size comes from the feature files; any size checks the parameters
  sized.width = sized.height = 1;
  std::string why;
  if (!sized.VerifyParams(&why)) throw OptionError("--camera-params", why);
  c.has_prior_focal_length = true;
  return c;
}

}  // namespace

RunFn AddMatch(CLI::App* sub) {
  struct Args {
    std::string workspace, pairs = "exhaustive", matcher = "auto", camera_model, camera_params;
    std::vector<std::string> debug_pairs;
    std::string json_out;
    bool no_cross_check = false, raw_export = false;
    MatchWorkspaceOptions options;
  };
  auto a = std::make_shared<Args>();
  MatchingOptions& m = a->options.matching;
  sub->add_option("--workspace", a->workspace,
                  "Workspace: reads WS/features/*.feat, writes WS/matches/matches.bin")
      ->required();
  sub->add_option("--pairs", a->pairs,
                  "exhaustive, sequential, retrieval, or a file of 'NAME1 NAME2' lines")
      ->capture_default_str();
  sub->add_option("--window", m.pairs.window,
                  "sequential: match each image with the next N (retrieval: the sequence "
                  "distance of a loop candidate)")
      ->capture_default_str();
  sub->add_option("--num-neighbors", m.pairs.retrieval.num_neighbors,
                  "retrieval: most similar images per image")
      ->capture_default_str();
  sub->add_option("--num-words", m.pairs.retrieval.num_words,
                  "retrieval: visual words (0: automatic)")
      ->capture_default_str();
  sub->add_flag("--retrieval-window", m.pairs.retrieval_add_window,
                "retrieval: also match the sequential window");
  sub->add_flag("!--no-loop-retrieval", m.pairs.sequential_add_retrieval,
                "sequential: do not add the retrieval neighbours (loop closures)");
  sub->add_flag("!--no-loop-expansion", m.pairs.expand_loops,
                "sequential / retrieval: do not match the sequence neighbours of verified loop "
                "pairs");
  sub->add_option("--matcher", a->matcher, "auto, bruteforce or flann")
      ->check(CLI::IsMember({"auto", "bruteforce", "flann"}))
      ->capture_default_str();
  sub->add_option("--ratio", m.matcher.max_ratio, "Lowe's ratio test (1: off)")
      ->capture_default_str();
  sub->add_option("--max-distance", m.matcher.max_distance,
                  "Maximum normalised descriptor distance (2: off)")
      ->capture_default_str();
  sub->add_flag("--no-cross-check", a->no_cross_check, "Keep matches that are not mutual");
  sub->add_option("--max-error", m.verification.max_error_px, "RANSAC threshold, pixels")
      ->capture_default_str();
  sub->add_option("--inlier-max-error", m.verification.inlier_max_error_px,
                  "Residual of the inliers kept, pixels")
      ->capture_default_str();
  sub->add_option("--min-inliers", m.verification.min_num_inliers, "Fewest inliers of a pair")
      ->capture_default_str();
  sub->add_option("--significance", m.verification.significance_sigmas,
                  "Inliers needed above chance, in standard deviations")
      ->capture_default_str();
  sub->add_option("--camera-model", a->camera_model,
                  "Known intrinsics, COLMAP model name (with --camera-params); without them "
                  "verification uses F and H only");
  sub->add_option("--camera-params", a->camera_params, "Known intrinsics: P1,P2,...");
  sub->add_option("--threads", m.num_threads, "Threads across pairs (<= 0: all)")
      ->capture_default_str();
  sub->add_option("--seed", m.verification.random_seed, "Seed of RANSAC and retrieval");
  sub->add_option("--export-colmap", a->options.export_colmap_path,
                  "Also write COLMAP's raw match list (colmap matches_importer --match_type raw)");
  sub->add_flag("--export-raw", a->raw_export,
                "--export-colmap writes the putative matches instead of the verified ones");
  sub->add_option("--debug-pair", a->debug_pairs,
                  "NAME1,NAME2: draw the pair's matches into WS/matches/debug/ (repeatable)");
  sub->add_option("--json-out", a->json_out, "Also write the summary as JSON here");
  return [a] {
    MatchWorkspaceOptions& o = a->options;
    MatchingOptions& m = o.matching;
    if (a->pairs == "exhaustive") {
      m.pairs.mode = PairSelectionMode::kExhaustive;
    } else if (a->pairs == "sequential") {
      m.pairs.mode = PairSelectionMode::kSequential;
    } else if (a->pairs == "retrieval") {
      m.pairs.mode = PairSelectionMode::kRetrieval;
    } else {
      m.pairs.mode = PairSelectionMode::kFile;
      m.pairs.pair_list_path = a->pairs;
    }
    m.pairs.retrieval.random_seed = m.verification.random_seed;
    ParseMatcherType(a->matcher, &m.matcher.type);
    m.matcher.cross_check = !a->no_cross_check;
    if (!a->camera_model.empty() || !a->camera_params.empty()) {
      if (a->camera_model.empty() || a->camera_params.empty()) {
        throw OptionError("--camera-model", "--camera-model and --camera-params go together");
      }
      m.cameras = {CameraFromArgs(a->camera_model, a->camera_params)};
    }
    o.export_colmap_verified = !a->raw_export;
    for (const std::string& p : a->debug_pairs) {
      const std::vector<std::string> t = Split(p, ",");
      if (t.size() != 2) throw OptionError("--debug-pair", "expected NAME1,NAME2, got " + p);
      o.debug_pairs.emplace_back(t[0], t[1]);
    }
    const MatchingSummary summary = MatchWorkspace(a->workspace, o);
    LogInfo("matching: {}", summary.ToText());
    if (!a->json_out.empty()) WriteOutput(a->json_out, summary.ToJson());
    return summary.num_pairs_matched > 0 || summary.pair_selection.num_pairs == 0 ? kExitOk
                                                                                  : kExitFailed;
  };
}

RunFn AddEvalMatches(CLI::App* sub) {
  struct Args {
    std::string dataset, workspace, json_out, camera_model, camera_params;
    bool json = false, per_pair = false, colmap = false;
    std::string colmap_matcher = "exhaustive", colmap_database;
    int colmap_threads = 2;
    MatchEvaluationOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("DATASET_DIR", a->dataset, "Rendered dataset (images/, gt/, gt/depth/)")
      ->required();
  sub->add_option("WORKSPACE", a->workspace, "Workspace after `mvrecon match`")->required();
  sub->add_option("--max-epipolar", a->options.metrics.max_epipolar_px,
                  "Precision: symmetric epipolar distance under the true geometry, pixels")
      ->capture_default_str();
  sub->add_option("--max-transfer", a->options.metrics.max_transfer_px,
                  "Depth precision and recall: transfer error, pixels")
      ->capture_default_str();
  sub->add_option("--min-common", a->options.min_common_points,
                  "A pair overlaps if its ground-truth tracks share this many points")
      ->capture_default_str();
  sub->add_option("--max-view-angle", a->options.max_view_angle_deg,
                  "...and the cameras look within this angle (degrees) of each other")
      ->capture_default_str();
  sub->add_option("--loop-gap", a->options.loop_min_gap,
                  "Overlapping pairs farther apart than this in the sequence are loop pairs "
                  "(0: half the sequence)")
      ->capture_default_str();
  sub->add_flag("--per-pair", a->per_pair, "Also print one line per pair");
  sub->add_flag("--colmap", a->colmap,
                "Also run COLMAP 3.8's matcher on the same features and score it the same way");
  sub->add_option("--colmap-matcher", a->colmap_matcher, "exhaustive or sequential")
      ->check(CLI::IsMember({"exhaustive", "sequential"}))
      ->capture_default_str();
  sub->add_option(
      "--colmap-database", a->colmap_database,
      "Also score the matches of this COLMAP database (e.g. of an earlier --colmap run)");
  sub->add_option("--colmap-threads", a->colmap_threads, "SiftMatching.num_threads")
      ->capture_default_str();
  sub->add_option("--camera-model", a->camera_model, "Intrinsics given to COLMAP (with params)");
  sub->add_option("--camera-params", a->camera_params, "P1,P2,...");
  sub->add_flag("--json", a->json, "Print JSON instead of the table");
  sub->add_option("--json-out", a->json_out, "Also write the JSON to this file");
  return [a] {
    namespace fs = std::filesystem;
    std::vector<MatchEvaluation> evals;
    evals.push_back(EvaluateWorkspaceMatches(a->dataset, a->workspace, a->options));
    const fs::path summary = fs::path(a->workspace) / "matches" / "summary.json";
    if (fs::exists(summary)) {
      const auto j = nlohmann::json::parse(ReadFileToString(summary.string()), nullptr, false);
      if (j.is_object() && j.contains("seconds_total")) evals[0].seconds = j["seconds_total"];
    }
    if (a->colmap) {
      const std::vector<std::string> names = ListFeatureImages(a->workspace);
      std::vector<FeatureSet> features;
      for (const std::string& n : names) {
        features.push_back(
            ReadFeatureFile((fs::path(a->workspace) / "features" / (n + ".feat")).string()));
      }
      ColmapMatcherOptions co;
      co.num_threads = a->colmap_threads;
      co.matcher = a->colmap_matcher;
      if (!a->camera_model.empty()) co.camera_model = a->camera_model;
      co.camera_params = a->camera_params;
      LogInfo("running COLMAP's {} matcher on the same features ({} threads)", co.matcher,
              co.num_threads);
      const ColmapMatcherRun run =
          RunColmapMatcher((fs::path(a->dataset) / "images").string(), names, features,
                           (fs::path(a->workspace) / "colmap-matching").string(), co);
      if (!run.success) throw Error(run.error);
      MatchEvaluation e = EvaluateMatchSet(a->dataset, run.matches, features, a->options, "colmap");
      e.seconds = run.seconds;
      evals.push_back(std::move(e));
    }
    if (!a->colmap_database.empty()) {
      const std::vector<std::string> names = ListFeatureImages(a->workspace);
      std::vector<FeatureSet> features;
      for (const std::string& n : names) {
        features.push_back(
            ReadFeatureFile((fs::path(a->workspace) / "features" / (n + ".feat")).string()));
      }
      evals.push_back(EvaluateMatchSet(a->dataset,
                                       ReadColmapDatabaseMatches(a->colmap_database, names),
                                       features, a->options, "colmap-db"));
    }
    const std::string json = MatchEvaluationsToJson(evals);
    WriteOutput("-", a->json ? json : FormatMatchEvaluations(evals, a->per_pair));
    if (!a->json_out.empty()) WriteOutput(a->json_out, json);
    return kExitOk;
  };
}

}  // namespace mvr::tools
