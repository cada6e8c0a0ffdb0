// The matching stage's controller: reads the workspace's feature files, matches and verifies the
// image pairs in memory (MatchFeatureSets, matching/matching.h) and writes WS/matches/matches.bin
// and WS/matches/summary.json atomically, optionally COLMAP's match list and debug pictures.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/matching/match_evaluation.h"
#include "mvr/matching/matching.h"
#include "mvr/pipeline/distributed_run.h"
#include "mvr/pipeline/workspace.h"

namespace mvr {

struct MatchWorkspaceOptions {
  MatchingOptions matching;
  std::string export_colmap_path;      // also write COLMAP's raw match list here ("" = no)
  bool export_colmap_verified = true;  // the verified inliers (else the putative matches)
  // Pairs (NAME1, NAME2) to draw into Workspace::MatchDebugPath (needs the workspace's images).
  std::vector<std::pair<std::string, std::string>> debug_pairs;
};

// Runs the stage on a workspace. Throws InputError for an unreadable feature file or a debug
// pair of unknown images, Error if there are no feature files.
MatchingSummary MatchWorkspace(const Workspace& ws, const MatchWorkspaceOptions& options);

// The same, distributed (every rank calls it): each round of pairs (MatchFeatureSets) is cut into
// blocks of consecutive pairs, block b matched and verified by rank b % size, which writes it to
// WS/matches/parts/ROUND-B.part atomically; after a barrier every rank reads every block (the next
// round is chosen from all of them). Rank 0 then writes the outputs as MatchWorkspace does (the
// same bytes) and removes the parts. A part named in `distributed.resumable` (left by a killed
// run of the same key; paths relative to WS/matches) whose key, round and pairs agree is kept
// instead of matched again. Rank 0's summary counts every pair.
MatchingSummary MatchWorkspace(const Workspace& ws, const MatchWorkspaceOptions& options,
                               const DistributedRun& distributed);

// The feature files of the images `names` (features[i] belongs to names[i]), read in parallel.
std::vector<FeatureSet> ReadWorkspaceFeatures(const Workspace& ws,
                                              const std::vector<std::string>& names,
                                              int num_threads = -1);

// Scores matches against a rendered data set's truth: DATASET/gt/{cameras,images,points3D}.txt
// (true cameras, poses and the tracks of sampled visible points) and DATASET/gt/depth/STEM.pfm
// (optional). An image of the matches missing from the truth is an InputError naming
// gt/images.txt.
MatchEvaluation EvaluateDatasetMatches(const std::string& dataset_dir, const MatchSet& matches,
                                       const std::vector<FeatureSet>& features,
                                       const MatchEvaluationOptions& options,
                                       const std::string& method);
// Scores WS/matches/matches.bin (with WS/features/*.feat) against the rendered dataset.
MatchEvaluation EvaluateWorkspaceMatches(const std::string& dataset_dir, const Workspace& ws,
                                         const MatchEvaluationOptions& options);

}  // namespace mvr
