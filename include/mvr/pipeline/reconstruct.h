// `mvrecon reconstruct`: from a synthetic scene (rendered on demand into the workspace) or a folder
// of images to cameras, sparse points, depth maps and hulls, as a graph of stages that runs only
// what the scene needs and what is not already done, and reports with ground-truth errors where
// they exist.
//
// Stages, in order (each skipped when not needed; see `mvrecon plan`):
//   render     a scene file -> WORKSPACE/scene/ (images, masks, ground truth, manifest)
//   features   images -> features/NAME.feat
//   matching   features -> matches/matches.bin (pairs: exhaustive up to 40 images, else
//              sequential + retrieval for ordered input, retrieval otherwise; known intrinsics
//              from --camera-model or the scene's manifest)
//   sparse     matches -> sparse/0, 1, ... (incremental SfM with loop closing unless the manifest
//              says the path is open; triangulation only when known poses are given)
//   stereo     rectified pairs (stereo_pairs.txt) or, with {"stereo": {"pairs": "model"}}, pairs of
//              the SfM model -> stereo/<pair>/, stereo/fused.ply
//   hull       masks + sparse/0 -> hull/hull.ply, scored against gt/object_mesh.ply
// After the run: report.json (after every stage) and report.html with pictures in report/.
// Each stage reads its options from its section of the --config JSON file, e.g.
//   {"features": {"detector": "sift", "max_features": 4000}}
// Unknown sections or fields are errors naming the file and the field.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mvr/features/extraction.h"
#include "mvr/matching/matching.h"
#include "mvr/pipeline/hull_controller.h"
#include "mvr/pipeline/pipeline.h"
#include "mvr/pipeline/stage_options.h"
#include "mvr/pipeline/stereo_controller.h"
#include "mvr/pipeline/workspace.h"

namespace mvr {

struct ReconstructOptions {
  // Scene name (e.g. "default") or .json file, or a folder of images; empty: the input recorded
  // in the workspace (see RunStage).
  std::string input;
  std::string workspace;    // output folder
  std::string config_file;  // optional per-stage options (JSON)
  // The same per-stage options as JSON text instead of a file (the Python bindings' config dict):
  // when set, no file is read and config_file only names the text in error messages.
  std::string config_text;
  std::string camera_model;   // COLMAP model name; empty: from the scene, or estimated
  std::string camera_params;  // "p1,p2,..." in COLMAP's order, with camera_model
  std::string masks_dir;      // folder input: masks/NAME(.png) for the visual hull
  int num_threads = -1;       // <= 0: all hardware threads
  uint64_t seed = 0;          // every random choice of every stage
  PipelineOptions pipeline;   // --only, --from, --force
  // The folder was named as a workspace (`--workspace` of the per-stage tools, not `--out`): one
  // without mvrecon's marker (its features made by the library or by hand) is taken as one, as
  // --force takes it (ClaimWorkspace).
  bool named_workspace = false;
  // Stage options given on the command line, as text: stage -> key -> value. They override the
  // config file's; a value is parsed as the option's declared type (stage_options.h).
  std::map<std::string, std::map<std::string, std::string>> stage_options;
  // The processes of the run (null: this one alone). With several ranks every rank calls
  // Reconstruct: the features and matching stages are spread over them, rank 0 runs the others
  // and writes the reports (pipeline.h).
  const Communicator* communicator = nullptr;
  // Checks the fields, and the known intrinsics (camera_model, camera_params) when given.
  void Check() const;
};

struct ReconstructResult {
  std::vector<StageReport> reports;  // on rank 0 of a distributed run (the others: so far)
  double seconds = 0.0;
  bool failed = false;  // a stage failed (the same on every rank of a distributed run)
};

// The workspace for the options: resolves the input (scene or folder) and its layout.
Workspace ResolveWorkspace(const ReconstructOptions& options);
// The plan only (nothing is run or written).
std::vector<PlannedStage> PlanReconstruction(const ReconstructOptions& options);
// Runs the pipeline; writes WORKSPACE/input.json and WORKSPACE/report.json (after every stage).
// Holds the workspace's lock while it runs and refuses a place that is not a workspace
// (ClaimWorkspace; options.pipeline.force adopts a user's non-empty folder).
ReconstructResult Reconstruct(const ReconstructOptions& options);

// Runs one stage on a workspace, as `reconstruct` runs it (the per-stage tools): the same
// defaults, options (config file, then options.stage_options), files and stamp. The stage runs
// unless its stamp says it is up to date (then "cached"), or always with options.pipeline.force;
// the stages before it are used as they are. Empty options.input: the input recorded in the
// workspace (input.json), else the folders below it. Writes no report.json. Claims the workspace
// as Reconstruct does.
StageReport RunStage(const ReconstructOptions& options, const std::string& stage);

// Matches one rectified pair of image files outside a workspace with the stereo stage's options
// (its defaults, options.config_file's "stereo" section, then options.stage_options): the
// standalone `mvrecon stereo --left L --right R`. Writes out_dir as RunStereoPair does.
StereoPairSummary MatchStereoPair(const ReconstructOptions& options, const std::string& left,
                                  const std::string& right, const std::string& out_dir,
                                  const StereoCalibration& calibration);

// The standalone `mvrecon hull --model M --masks D --out O`: `run` names the model, masks, output
// and the silhouette and box settings; the hull stage's options (resolution, color, max_views)
// come from its defaults, options.config_file's "hull" section and options.stage_options.
HullRunSummary MakeHull(const ReconstructOptions& options, const HullRunOptions& run);

// The extraction options of the features stage (its defaults, options.config_file's or
// config_text's "features" section, then options.stage_options) for one image outside a
// workspace: the Python module's extract_features.
FeatureOptions FeatureStageOptions(const ReconstructOptions& options);

// The matcher and verification options of the matching stage (its defaults, the "matching"
// section of options.config_file or config_text, then options.stage_options) for two feature
// sets outside a workspace: the Python module's match_features. Unknown keys and bad values are
// OptionErrors with the CLI's messages.
MatchingOptions MatchingStageOptions(const ReconstructOptions& options);

// The table printed at the end of a run: per stage status, time, memory, counts and errors.
std::string FormatRunSummary(const std::vector<StageReport>& reports, double seconds);

}  // namespace mvr
