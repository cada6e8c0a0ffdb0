// Which image pairs to match: all of them (exhaustive), neighbours in an ordered sequence
// (sequential, with a window), the most similar images by retrieval (for unordered sets and long
// sequences; it also proposes loop-closure candidates: similar pairs far apart in the sequence),
// or an explicit list ("NAME1 NAME2" per line).
#pragma once

#include <string>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/types.h"
#include "mvr/matching/retrieval.h"

namespace mvr {

enum class PairSelectionMode { kExhaustive, kSequential, kRetrieval, kFile };
const char* PairSelectionModeName(PairSelectionMode mode);

struct PairSelectionOptions {
  PairSelectionMode mode = PairSelectionMode::kExhaustive;
  // kSequential: every image with the next `window` images (images in name order). kRetrieval:
  // pairs this close in the sequence also count as sequential (not as loop candidates) and, when
  // retrieval_add_window is set, are always matched.
  int window = 10;
  // kSequential: also match the retrieval neighbours (loop closures); kRetrieval: also match the
  // sequential window.
  bool sequential_add_retrieval = true;
  bool retrieval_add_window = false;
  // kSequential / kRetrieval: every verified pair farther apart than `window` (a loop closure)
  // proposes its neighbours in the sequence, (i +- 1, j) and (i, j +- 1), which are matched in a
  // further round, until no new pair verifies: the whole overlapping stretch of a loop is found
  // from one retrieved pair, at the cost of the pairs along its border. Done by MatchFeatureSets.
  bool expand_loops = true;
  // The expansion adds at most this many pairs per image (0: no limit). Where the views overlap
  // far beyond the window (a camera looking down a long straight street sees every later view's
  // facades), the unlimited expansion matches most of the overlapping pairs, whose number grows
  // with the square of the sequence's length; a few loop partners per image are what the mapper
  // needs to close the loop.
  int expand_loops_max_per_image = 20;
  std::string pair_list_path;  // kFile
  RetrievalOptions retrieval;
  void Check() const;
};

enum class PairSource { kExhaustive, kSequential, kRetrieval, kLoopCandidate, kFile, kExpansion };

struct SelectedPair {
  ImagePair pair;  // image ids = index + 1 into the image list
  PairSource source = PairSource::kExhaustive;
  double retrieval_score = 0.0;  // when found by retrieval
};

struct PairSelectionReport {
  PairSelectionMode mode = PairSelectionMode::kExhaustive;
  int num_images = 0;
  int num_pairs = 0;
  int num_exhaustive_pairs = 0;  // n (n - 1) / 2, for comparison
  int num_sequential = 0;
  int num_retrieval = 0;
  int num_loop_candidates = 0;  // retrieval pairs farther apart than `window` in the sequence
  int num_expanded = 0;         // pairs added by expand_loops (filled by MatchFeatureSets)
  int num_words = 0;
  double seconds = 0.0;
};

// Pairs for the images `names` (sorted; ids = index + 1) with the given features (used by
// retrieval only). Sorted by (image_id1, image_id2), no duplicates.
std::vector<SelectedPair> SelectImagePairs(const std::vector<std::string>& names,
                                           const std::vector<const FeatureDescriptors*>& features,
                                           const PairSelectionOptions& options,
                                           PairSelectionReport* report = nullptr);

// A selection as text, for sending it to other processes: every pair (ids, source, retrieval
// score to the last bit) and the report. SelectionFromText reads it back; it throws
// std::invalid_argument on text that SelectionToText did not write.
std::string SelectionToText(const std::vector<SelectedPair>& pairs,
                            const PairSelectionReport& report);
std::vector<SelectedPair> SelectionFromText(const std::string& text, PairSelectionReport* report);

// Reads "NAME1 NAME2" lines (blank lines and '#' comments skipped). Throws InputError naming the
// file and line for a malformed line, an unknown image or a pair of an image with itself.
// Duplicates (in either order) are dropped.
std::vector<ImagePair> ReadImagePairList(const std::string& path,
                                         const std::vector<std::string>& names);

}  // namespace mvr
