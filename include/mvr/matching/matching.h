// The matching stage: select image pairs, match their descriptors and verify them geometrically,
// threads across pairs. A pair that fails (bad input, an exception) is reported and skipped; it
// never stops the run. In memory: the matching stage's controller (pipeline/matching_controller.h)
// reads and writes the workspace.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "mvr/core/camera.h"
#include "mvr/core/features.h"
#include "mvr/io/match_file.h"
#include "mvr/matching/descriptor_matcher.h"
#include "mvr/matching/pair_selection.h"
#include "mvr/matching/two_view_geometry.h"

namespace mvr {

struct MatchingOptions {
  PairSelectionOptions pairs;
  MatcherOptions matcher;
  TwoViewGeometryOptions verification;  // its random_seed is mixed with each pair's ids
  // Known intrinsics: none (unknown: verification assumes GuessCamera(width, height) and estimates
  // F and H only), one camera shared by every image, or one per image (in image order). With known
  // intrinsics E is estimated as well. A camera without a size (width or height 0) takes the image
  // size of the feature file.
  std::vector<Camera> cameras;
  // Guided matching of large feature sets (0 = off): a pair whose images both have more than
  // twice this many features is first matched and verified on each image's this many
  // strongest features (by response; the prescreen). A pair that fails there is degenerate without
  // matching the rest; one that verifies with an epipolar geometry is matched again over all
  // features, each compared only with the other image's features within guided_band_px of its
  // epipolar line (E in undistorted coordinates with known intrinsics, F otherwise), and that
  // set is verified as usual. Planar and panoramic pairs get the full brute force.
  int guided_prescreen_features = 0;
  // false: the prescreen only rejects the pairs that fail it; the others get the full brute
  // force (the band's local ratio test lets through wrong matches that lie near the line).
  bool guided_epipolar = true;
  // Guided matches are kept only where the exhaustive brute force agrees (KeepGlobalNearest).
  bool guided_global_check = true;
  double guided_band_px = 3.0;
  // Ratio test among the band's candidates (their second-best is farther away than the image's;
  // guided_global_check then applies matcher.max_ratio against the whole image).
  double guided_max_ratio = 0.8;
  // The prescreen's verification: at most these minimum inliers and significance (sigmas).
  int guided_min_inliers = 10;
  int guided_max_trials = 500;  // RANSAC trials per model (most prescreened pairs do not overlap)
  double guided_significance_sigmas = 2.0;
  // An image left with fewer verified pairs than this has its other pairs verified again with
  // verification.min_num_inliers lowered to weak_image_min_num_inliers (0: never): an image
  // hanging on one pair cannot be checked by triangles of pairs, and a nearly textureless
  // neighbour often falls just short of the minimum.
  int weak_image_min_pairs = 0;
  int weak_image_min_num_inliers = 15;
  bool keep_raw_matches = true;  // store the putative matches too (evaluation, COLMAP export)
  int num_threads = -1;          // -1 = all hardware threads
  bool show_progress = true;
  void Check() const;
};

struct MatchingSummary {
  int num_images = 0;
  PairSelectionReport pair_selection;
  int num_pairs_matched = 0;                       // pairs whose descriptors were matched
  int num_pairs_verified = 0;                      // pairs with a non-degenerate geometry
  int num_pairs_failed = 0;                        // pairs that threw (see warnings)
  std::map<std::string, int> num_pairs_by_config;  // TwoViewConfigName -> count
  int num_pairs_bruteforce = 0, num_pairs_flann = 0;
  int num_pairs_prescreened = 0;          // guided matching: pairs matched on the prescreen first
  int num_pairs_prescreen_failed = 0;     // of those, pairs the prescreen rejected
  int num_pairs_guided = 0;               // of those, pairs matched along their epipolar lines
  int num_pairs_weak_image_verified = 0;  // verified on a second try (weak_image_min_pairs)
  size_t num_raw_matches = 0, num_inlier_matches = 0;
  std::string kernel;                 // brute-force kernel instruction set
  bool calibrated = false;            // intrinsics known
  double seconds_total = 0.0;         // wall clock
  double seconds_matching = 0.0;      // summed over threads
  double seconds_verification = 0.0;  // summed over threads
  std::vector<std::string> warnings;
  std::string ToText() const;
  std::string ToJson() const;
};

// What became of one pair: its matches and geometry, and what matching it cost and used.
struct PairOutcome {
  ImagePairMatches matches;  // ids, geometry, raw matches if kept
  bool ok = false;           // false: it threw (error says why)
  std::string error;
  double seconds_matching = 0.0;
  double seconds_verification = 0.0;
  MatcherType matcher = MatcherType::kBruteForce;
  bool prescreened = false, prescreen_failed = false, guided = false;  // guided matching
};

// Matches and verifies `pairs` in this process (threads across pairs): outcome i for pairs[i].
using MatchPairsHere = std::function<std::vector<PairOutcome>(const std::vector<ImagePair>& pairs)>;
// Who matches the pairs of one round of MatchFeatureSets. `round` names it ("0", "1", ... for the
// selected pairs and each loop expansion, "weak" for the weak images' second try); the result
// holds every pair's outcome, in the order of `pairs`. The rounds after it are chosen from those
// outcomes, so a runner that spreads a round over processes must give each of them all of it.
using PairRoundRunner = std::function<std::vector<PairOutcome>(
    const std::string& round, const std::vector<ImagePair>& pairs, const MatchPairsHere& here)>;

// Selects the pairs of MatchFeatureSets in this process (SelectImagePairs on its features).
using SelectPairsHere = std::function<std::vector<SelectedPair>(PairSelectionReport* report)>;
// Who selects them: a runner that spreads the matching over processes has one of them select
// (retrieval reads every image's descriptors) and sends the list, with its report, to the others.
using PairSelectionRunner = std::function<std::vector<SelectedPair>(const SelectPairsHere& here,
                                                                    PairSelectionReport* report)>;

// Who does the work of MatchFeatureSets; an empty member: this process.
struct MatchingRunners {
  PairSelectionRunner select;  // the first pair list
  PairRoundRunner round;       // each round of pairs
};

// Matches the images `names` (ids = index + 1) with features[i] belonging to names[i]. The pairs
// are selected by `runners.select` and each round of pairs goes to `runners.round` when given
// (else it is done here); the result does not depend on who matched a pair (each pair's
// verification is seeded by its ids).
MatchSet MatchFeatureSets(const std::vector<std::string>& names,
                          const std::vector<FeatureSet>& features, const MatchingOptions& options,
                          MatchingSummary* summary = nullptr, const MatchingRunners& runners = {});

}  // namespace mvr
