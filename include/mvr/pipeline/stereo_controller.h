// The stereo stage's controller: reads the workspace's pairs (stereo_pairs.txt, or pairs of the
// SfM model), images and cameras, matches each pair in memory (stereo/stereo_pipeline.h), writes
// each pair's folder (see stereo_pipeline.h), WS/stereo/fused.ply and WS/stereo/stereo.json.
// Also the standalone pair: two image files to an output folder.
#pragma once

#include <string>
#include <vector>

#include "mvr/pipeline/distributed_run.h"
#include "mvr/pipeline/workspace.h"
#include "mvr/stereo/fusion.h"
#include "mvr/stereo/stereo_pipeline.h"

namespace mvr {

struct StereoWorkspaceSummary {
  std::string model_dir;     // where the cameras came from ("" if none)
  bool given_pairs = false;  // stereo_pairs.txt (rectified) rather than pairs of the model
  std::vector<StereoPairSummary> pairs;
  size_t num_failed = 0;
  FusionSummary fusion;
  std::string fused_path;
  double total_ms = 0;
};

// Runs every pair of the workspace: its stereo_pairs.txt (rectified pairs, cameras from WS/gt/
// or WS/sparse/; only when use_given_pairs) or, without it, neighbouring pairs of the SfM model
// in WS/sparse/ (rectified here). Writes WS/stereo/<pair>/..., WS/stereo/fused.ply and
// WS/stereo/stereo.json. A given pair whose left image has a true disparity
// (WS/gt/disparity/<left stem>.pfm) is scored against it (StereoPairSummary::truth). A pair that
// fails is reported and skipped. Throws InputError if the workspace has neither pairs nor a model.
StereoWorkspaceSummary RunStereoWorkspace(const Workspace& ws,
                                          const StereoWorkspaceOptions& options,
                                          bool use_given_pairs = true);

// The same for the stereo stage of a run, on every rank of it (a collective call; one process
// when run.communicator is null or of one rank). Pair j of the work list is matched by rank
// j mod size, which writes its folder (its stereo.json last, with run.key). Rank 0 then gathers
// every pair's summary, reads the depth maps and colours of the pairs it did not match in this
// process back from their folders, fuses and writes fused.ply and stereo.json: the same files as
// one process. A pair whose stereo.json is in run.resumable (a killed run of the same key; paths
// relative to WS/stereo) and records its success and that key is kept, not matched again, in one
// process too. Only rank 0's summary is the stage's (the others return their own pairs').
StereoWorkspaceSummary RunStereoWorkspace(const Workspace& ws,
                                          const StereoWorkspaceOptions& options,
                                          bool use_given_pairs, const DistributedRun& run);

// Matches a rectified pair of image files and writes out_dir (see stereo_pipeline.h). Throws
// InputError when an image cannot be read or the two differ in size (the message names both
// files).
StereoPairSummary RunStereoPair(const std::string& left_path, const std::string& right_path,
                                const std::string& out_dir, const StereoPairOptions& options);

// Writes a pair's output folder from its products (not stereo.json). Sets summary->output_dir.
void WriteStereoPairOutputs(const std::string& out_dir, const StereoPairProducts& products,
                            StereoPairSummary* summary);
// Writes summary.output_dir/stereo.json. Called once the summary is final (success set), so the
// file never says a pair failed that succeeded.
void WriteStereoPairSummary(const StereoPairSummary& summary);

std::string StereoPairSummaryToJson(const StereoPairSummary& summary);
// The inverse (output_dir excepted): the summary a pair's stereo.json holds, and the key of the
// run that wrote it ("" when none). Throws InputError naming `path` and what is wrong.
StereoPairSummary StereoPairSummaryFromJson(const std::string& text, const std::string& path,
                                            std::string* key = nullptr);
std::string StereoWorkspaceSummaryToJson(const StereoWorkspaceSummary& summary);

}  // namespace mvr
