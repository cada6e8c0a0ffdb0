// match (the pipeline's matching stage), eval-matches.
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "mvr/core/camera.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/feature_file.h"
#include "mvr/matching/match_evaluation.h"
#include "mvr/matching/matching.h"
#include "mvr/pipeline/colmap_matcher.h"
#include "mvr/pipeline/matching_controller.h"
#include "stage_command.h"

namespace mvr::tools {
RunFn AddMatch(CLI::App* sub) {
  auto o = std::make_shared<ReconstructOptions>();
  sub->add_option("--workspace", o->workspace,
                  "Workspace: reads WS/features/*.feat, writes WS/matches/matches.bin (its input "
                  "is the one recorded in WS/input.json, else the folders below WS)")
      ->required();
  AddStageRunOptions(sub, o.get(), /*known_intrinsics=*/true);
  auto flags = std::make_shared<StageFlags>(sub, "matching");
  return [o, flags] {
    flags->Finish(o.get());
    o->named_workspace = true;
    return RunStageCommand(*o, "matching");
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
    const Workspace ws(a->workspace);
    evals.push_back(EvaluateWorkspaceMatches(a->dataset, ws, a->options));
    const fs::path summary = ws.MatchSummaryPath();
    if (fs::exists(summary)) {
      const auto j = nlohmann::json::parse(ReadFileToString(summary.string()), nullptr, false);
      if (j.is_object() && j.contains("seconds_total")) evals[0].seconds = j["seconds_total"];
    }
    if (a->colmap) {
      const std::vector<std::string> names = ws.ListFeatureImages();
      const std::vector<FeatureSet> features = ReadWorkspaceFeatures(ws, names);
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
      MatchEvaluation e =
          EvaluateDatasetMatches(a->dataset, run.matches, features, a->options, "colmap");
      e.seconds = run.seconds;
      evals.push_back(std::move(e));
    }
    if (!a->colmap_database.empty()) {
      const std::vector<std::string> names = ws.ListFeatureImages();
      const std::vector<FeatureSet> features = ReadWorkspaceFeatures(ws, names);
      evals.push_back(EvaluateDatasetMatches(a->dataset,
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
