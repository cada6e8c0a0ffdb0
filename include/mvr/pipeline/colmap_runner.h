// Runs COLMAP 3.8 (the reference) on a folder of images with settings matched to ours: CPU SIFT,
// the same camera model and known intrinsics when we have them, exhaustive or sequential matching,
// the incremental mapper. Used by `mvrecon colmap-compare`, `mvrecon bench` and the colmap tests.
#pragma once

#include <string>

namespace mvr {

struct ColmapOptions {
  std::string colmap_path = "colmap";  // the executable
  int num_threads = 2;
  std::string camera_model = "SIMPLE_RADIAL";  // COLMAP's name
  std::string camera_params;                   // "p1,p2,..." when known; empty = estimated
  bool refine_intrinsics = true;               // BA refines focal/extra params (COLMAP default)
  std::string matcher = "exhaustive";          // or "sequential"
  int sequential_overlap = 10;
  int max_num_features = 8192;
  void Check() const;
};

struct ColmapRun {
  bool success = false;
  std::string error;  // which step failed, and the tail of its log
  double feature_seconds = 0, matching_seconds = 0, mapping_seconds = 0;
  double total_seconds() const { return feature_seconds + matching_seconds + mapping_seconds; }
  std::string model_dir;  // the largest model, as COLMAP binary (work_dir/sparse/N)
  int num_models = 0;
  std::string log_path;  // work_dir/colmap.log: everything COLMAP printed
};

// True if the executable runs.
bool ColmapAvailable(const std::string& colmap_path = "colmap");

// Runs feature_extractor, the matcher and mapper in work_dir (database.db, sparse/). The images
// are read in place. Failure of a step is reported (success = false), not thrown.
ColmapRun RunColmap(const std::string& images_dir, const std::string& work_dir,
                    const ColmapOptions& options);

}  // namespace mvr
