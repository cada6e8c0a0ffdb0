// Scores the matches of a run (ours, or COLMAP's matcher on the same features) against ground
// truth in memory: per pair and in total, precision (epipolar and depth), recall and
// relative-pose errors (eval/match_metrics.h), and how well the pair selection covered the truly
// overlapping pairs and the loop-closure pairs of a closed sequence.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"
#include "mvr/core/reconstruction.h"
#include "mvr/eval/match_metrics.h"
#include "mvr/io/match_file.h"

namespace mvr {

struct MatchEvaluationOptions {
  MatchMetricsOptions metrics;
  // A pair truly overlaps when the ground-truth tracks (gt/points3D.txt) put at least this many
  // points in both images and the cameras look within max_view_angle_deg of each other (points
  // seen from opposite sides are not matchable by local descriptors).
  int min_common_points = 30;
  double max_view_angle_deg = 60.0;
  // Overlapping pairs farther apart than this in name order are loop pairs: in a closed sequence,
  // where the end returns to the start, the pairs that close the loop. 0 = half the sequence.
  int loop_min_gap = 0;
  int num_threads = -1;
  void Check() const;
};

struct MatchPairEvaluation {
  std::string name1, name2;
  TwoViewConfig config = TwoViewConfig::kUndefined;
  int num_raw_matches = 0;
  int num_common_points = 0;  // ground truth
  MatchPairMetrics metrics;
};

struct MatchEvaluation {
  std::string method;    // e.g. "mvrecon", "colmap"
  double seconds = 0.0;  // matching + verification wall time, when known (0 = unknown)
  int num_images = 0;
  int num_pairs_exhaustive = 0;
  int num_pairs_selected = 0;  // pairs in the match set
  int num_pairs_verified = 0;  // non-degenerate
  int num_overlapping = 0;     // truly overlapping pairs (ground truth)
  int num_overlapping_selected = 0, num_overlapping_verified = 0;
  int num_loop_pairs = 0, num_loop_selected = 0, num_loop_verified = 0;
  int num_verified_not_overlapping = 0;  // verified pairs that share no ground-truth point
  std::vector<std::pair<std::string, std::string>> missed_loop_pairs;  // not selected
  size_t num_verified_matches = 0, num_epipolar_correct = 0;
  size_t num_depth_evaluable = 0, num_depth_correct = 0;
  size_t num_true_correspondences = 0, num_true_recovered = 0;
  double precision_epipolar = 0, precision_depth = 0, recall = 0;  // over all matches
  int num_poses = 0;  // verified pairs with a relative pose
  double rotation_error_median_deg = 0, rotation_error_p90_deg = 0;
  double translation_error_median_deg = 0, translation_error_p90_deg = 0;
  // The same over the kCalibrated pairs only (planar pairs carry the homography's twofold
  // ambiguity, uncalibrated ones a guessed focal length).
  int num_calibrated_poses = 0;
  double calibrated_rotation_error_median_deg = 0, calibrated_rotation_error_p90_deg = 0;
  double calibrated_translation_error_median_deg = 0, calibrated_translation_error_p90_deg = 0;
  std::vector<MatchPairEvaluation> pairs;
};

// The true z-depth of an image by name, or nullopt where there is none (then only the epipolar
// precision and pose errors are computed for its pairs). Called at most once per image, from
// several threads at once.
using TrueDepthSource = std::function<std::optional<BitmapF>(const std::string& image_name)>;

// `truth` has the true cameras, poses and the tracks of sampled visible points; features[i]
// belongs to matches.image_names[i]. An image missing from the truth is an Error. The pipeline's
// EvaluateDatasetMatches (pipeline/matching_controller.h) reads a rendered data set for it.
MatchEvaluation EvaluateMatchSet(const Reconstruction& truth, const TrueDepthSource& true_depth,
                                 const MatchSet& matches, const std::vector<FeatureSet>& features,
                                 const MatchEvaluationOptions& options, const std::string& method);

// Side-by-side table of the totals (one column per evaluation) and, with per_pair, one line per
// pair of the first; JSON with every field.
std::string FormatMatchEvaluations(const std::vector<MatchEvaluation>& evaluations,
                                   bool per_pair = false);
std::string MatchEvaluationsToJson(const std::vector<MatchEvaluation>& evaluations);

}  // namespace mvr
