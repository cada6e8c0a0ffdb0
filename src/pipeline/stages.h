// Internal: the stages of `mvrecon reconstruct` and the shared context they are built from.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mvr/core/camera.h"
#include "mvr/pipeline/colmap_compare.h"
#include "mvr/pipeline/hull_controller.h"
#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/stage.h"
#include "mvr/pipeline/stereo_controller.h"
#include "option_table.h"

namespace mvr::internal {

// What every stage may read besides its own config section.
struct StageContext {
  const ReconstructOptions* options = nullptr;
  nlohmann::json config;    // the whole --config file (object; empty when none)
  std::string config_file;  // for error messages
  // The section for a stage (null when absent).
  const nlohmann::json& Section(const std::string& name) const;
  // Sets the table's options from the stage's config section, then from the command line
  // (options->stage_options), which overrides the file.
  void ReadOptions(const OptionTable& table) const;
  // Runs the stage's Check() of the options just read. An OptionError for a key that the config
  // file set (and no flag overrode) is given again naming the file and "<section>.<key>", as an
  // error of ReadOptions would be.
  void CheckOptions(const OptionTable& table, const std::function<void()>& check) const;
};

// Known intrinsics given as text (--camera-model M --camera-params P1,P2,...): one camera shared
// by every image, its size taken later from the images. Throws OptionError naming
// camera_model / camera_params for an unknown model or a parameter list that is malformed, of
// the wrong length for the model, or not valid (non-positive focal length).
Camera MakeKnownCamera(const std::string& model, const std::string& params);

std::unique_ptr<Stage> MakeRenderStage(const StageContext& context);
std::unique_ptr<Stage> MakeFeaturesStage(const StageContext& context);
std::unique_ptr<Stage> MakeMatchingStage(const StageContext& context);
std::unique_ptr<Stage> MakeSparseStage(const StageContext& context);
std::unique_ptr<Stage> MakeStereoStage(const StageContext& context);
std::unique_ptr<Stage> MakeHullStage(const StageContext& context);
// The features stage's extraction options as read from the context (config file, then command
// line): what one image outside a workspace is described with.
FeatureOptions FeaturesStageOptions(const StageContext& context);
// The matching stage's matcher and verification options as read from the context: what two
// feature sets outside a workspace are matched and verified with.
MatchingOptions MatchingStageOptions(const StageContext& context);
// Declares the hull stage's options, bound to `o` (the stage's, or a standalone run's).
void DeclareHullOptions(OptionTable* table, HullRunOptions* o);
// The stereo stage's options as read from the context (config file, then command line): what a
// single pair outside a workspace is matched with.
StereoWorkspaceOptions StereoStageOptions(const StageContext& context);

// The input's manifest.json (an empty object when there is none); InputError when malformed.
nlohmann::json ReadManifest(const Workspace& ws);
// Known intrinsics: --camera-model/--camera-params, else the manifest's (known_intrinsics), both
// through MakeKnownCamera (errors from the manifest name its file).
bool KnownCamera(const Workspace& ws, const ReconstructOptions& options, Camera* camera,
                 std::string* source);
bool HasGroundTruthModel(const Workspace& ws);
// WS/report.html and its pictures in WS/report/ (report_html.cpp).
void WriteReportHtml(const Workspace& ws, const std::vector<StageReport>& reports, double seconds);

// Every field of one side of a comparison (colmap_compare.cpp; comparison.json, bench.json).
nlohmann::json ComparedRunToJson(const ComparedRun& run);

// Hashes the names and bytes of the image files below dir (cache keys of stages reading images).
void HashImageFolder(const std::string& dir, Hasher* hasher);

}  // namespace mvr::internal
