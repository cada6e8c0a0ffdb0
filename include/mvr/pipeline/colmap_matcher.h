// COLMAP 3.8's matcher as the peer of ours, on the same features: our keypoints and descriptors
// are imported into a COLMAP database (`colmap feature_importer`), COLMAP matches and verifies
// them (`colmap exhaustive_matcher` / `sequential_matcher`, CPU) or verifies our putative matches
// (`colmap matches_importer --match_type raw`), and its verified two-view geometries are read back
// from the database.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/io/match_file.h"

namespace mvr {

struct ColmapMatcherOptions {
  std::string colmap_path = "colmap";
  int num_threads = 2;
  std::string matcher = "exhaustive";  // "exhaustive", "sequential" or "raw" (verify a list)
  int sequential_overlap = 10;
  std::string raw_match_list;  // matcher "raw": COLMAP's raw match list to import
  std::string camera_model = "SIMPLE_RADIAL";
  std::string camera_params;  // known intrinsics "p1,p2,..." (empty: COLMAP guesses)
  void Check() const;
};

struct ColmapMatcherRun {
  bool success = false;
  std::string error;     // which step failed and the tail of its output
  double seconds = 0.0;  // wall time of the matching step (import of features excluded)
  int num_verified_pairs = 0;
  MatchSet matches;  // image names as ours; raw matches and COLMAP's geometry
};

// Writes work_dir/features/NAME.txt and work_dir/database.db; images_dir must hold the images
// (COLMAP reads their size). names[i] is the image of features[i].
ColmapMatcherRun RunColmapMatcher(const std::string& images_dir,
                                  const std::vector<std::string>& names,
                                  const std::vector<FeatureSet>& features,
                                  const std::string& work_dir, const ColmapMatcherOptions& options);

}  // namespace mvr
