// `mvrecon colmap-compare`: the same images through mvrecon (features, matching, SfM) and through
// COLMAP 3.8 (CPU, matched settings: the same camera model, known intrinsics when we have them,
// the same feature budget, exhaustive matching up to the same image count and sequential beyond),
// both models scored against the ground truth with the same metrics (eval/pose_metrics.h), and a
// side-by-side table with times, as DIR/comparison.md and DIR/comparison.json.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/pipeline/colmap_runner.h"
#include "mvr/pipeline/reconstruct.h"

namespace mvr {

struct ColmapCompareOptions {
  ReconstructOptions reconstruct;  // input and workspace (= DIR/mvrecon), config, threads, seed
  std::string out_dir;             // DIR
  std::string colmap_path = "colmap";
  int exhaustive_max_images = 40;  // COLMAP: exhaustive matching up to this many images
  void Check() const;
};

// One side of the table.
struct ComparedRun {
  std::string name;  // "mvrecon", "colmap", "colmap42-incremental", ...
  bool ran = true;   // false: not run at all (error says why, e.g. no COLMAP 4.2 venv)
  bool success = false;
  std::string error;
  double feature_seconds = 0, matching_seconds = 0, mapping_seconds = 0, total_seconds = 0;
  size_t num_images = 0, num_registered = 0, num_points = 0, num_models = 0;
  double mean_track_length = 0, mean_reprojection_error = 0;
  bool scored = false;  // against ground truth
  double rotation_error_deg_median = 0, rotation_error_deg_max = 0, center_error_rel_median = 0;
  double auc_1deg = 0, auc_3deg = 0, auc_5deg = 0;
  std::string model_dir;
};

struct ColmapComparison {
  ComparedRun ours, colmap;
  double speedup = 0;  // colmap total / ours total (same machine, same run)
  std::string markdown_path, json_path;
};

// COLMAP with settings matched to ours for a workspace's input: the known intrinsics (held, as
// ours are), exhaustive matching up to exhaustive_max_images images and sequential beyond.
ColmapOptions MatchedColmapOptions(const Workspace& ws, const ReconstructOptions& options,
                                   size_t num_images, int exhaustive_max_images,
                                   const std::string& colmap_path);
// A model's counts and, when the workspace has a ground-truth model, its scores (scored = aligned):
// the one scoring function of every side of every comparison (eval/pose_metrics.h, similarity
// alignment to the ground truth, AUC at 1, 3 and 5 degrees).
void ScoreComparedRun(const Workspace& ws, const Reconstruction& model, ComparedRun* run);

// mvrecon through the sparse stage (features, matching, SfM; no dense stages, COLMAP has none
// here either): the input is first brought up to date (a scene rendered unless it is), then the
// three stages run afresh and are timed; the model sparse/0 is scored. options.workspace is the
// workspace; *ws and *result (optional) receive it and the stage reports.
ComparedRun RunOursToSparse(const ReconstructOptions& options, Workspace* ws = nullptr,
                            ReconstructResult* result = nullptr);
// The counts, stage times (of the stages that ran) and ground-truth scores of a workspace's
// sparse/0 after a run: the mvrecon side of every comparison.
ComparedRun SummarizeOurSparseRun(const std::string& name, const ReconstructResult& result,
                                  const Workspace& ws);
// A COLMAP run (3.8 or 4.2) as a side of the table, scored with ScoreComparedRun.
ComparedRun ScoreColmapRun(const Workspace& ws, const std::string& name, const ColmapRun& run,
                           size_t num_images);

// A markdown table with one column per run, headed by headers[i]: status, registered / total,
// models, rotation error (median, max), centre error, AUC@1/3/5deg, points, track length,
// reprojection error, seconds per stage and in total, and the speed ratio of runs[0] against
// each other run (their total time / its total time; > 1: runs[0] is faster).
std::string FormatComparedRuns(const std::vector<const ComparedRun*>& runs,
                               const std::vector<std::string>& headers);

// Throws Error when COLMAP cannot be run at all; a failing COLMAP step is reported in the table.
ColmapComparison CompareWithColmap(const ColmapCompareOptions& options);
std::string FormatColmapComparison(const ColmapComparison& c);  // the markdown table

}  // namespace mvr
