// Runs COLMAP on a folder of images with settings matched to ours: CPU SIFT, the same camera model
// and known intrinsics when we have them, the same feature budget.
//   * COLMAP 3.8, Debian's `colmap` executable: exhaustive or sequential matching, the incremental
//     mapper. Used by `mvrecon colmap-compare`, `mvrecon bench` and the colmap tests.
//   * COLMAP 4.2, pycolmap 4.2.1 in the virtual environment made by scripts/setup-colmap42.sh,
//     through scripts/colmap42.py: exhaustive matching, the incremental or the global (GLOMAP)
//     mapper. Used by `mvrecon bench --datasets` and the colmap tests only.
#pragma once

#include <cstdint>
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
  std::string model_dir;  // the largest model (3.8: binary work_dir/sparse/N; 4.2: text sparse/0)
  int num_models = 0;
  std::string log_path;  // work_dir/colmap.log: everything COLMAP printed
};

// True if the executable runs.
bool ColmapAvailable(const std::string& colmap_path = "colmap");

// Runs feature_extractor, the matcher and mapper in work_dir (database.db, sparse/). The images
// are read in place. Failure of a step is reported (success = false), not thrown.
ColmapRun RunColmap(const std::string& images_dir, const std::string& work_dir,
                    const ColmapOptions& options);

struct Colmap42Options {
  // Camera model, known intrinsics (held fixed when given), threads and feature budget; matching
  // is always exhaustive (settings.matcher must say so).
  ColmapOptions settings;
  std::string python_path;             // the venv's python (FindColmap42Python)
  std::string script_path;             // empty: scripts/colmap42.py of this checkout
  std::string mapper = "incremental";  // or "global" (GLOMAP)
  uint64_t seed = 0;
  // Stage swaps (bench --ablation): another program's features (a folder of COLMAP text feature
  // files, NAME.txt) instead of COLMAP's extraction, and its matches (COLMAP's raw match list,
  // needs features_from) instead of COLMAP's matching; COLMAP still verifies them.
  std::string features_from;
  std::string matches_from;
  void Check() const;
};

// scripts/NAME of the checkout the running binary was built in (found upwards from the binary,
// then below the current folder); empty when there is none.
std::string FindProjectScript(const std::string& name);

// The python of COLMAP 4.2's venv: explicit_path when given (it must import pycolmap 4.2.1), else
// what `scripts/setup-colmap42.sh --check` prints (it honours MVR_COLMAP42_VENV). Empty when
// there is none, with the reason in *why.
std::string FindColmap42Python(const std::string& explicit_path, std::string* why);

// Runs scripts/colmap42.py in work_dir (database.db, models/, sparse/0 as text, timings.json,
// colmap.log). Step times are those the script measured (python's start-up and import not
// included). Failure of a step is reported (success = false), not thrown.
ColmapRun RunColmap42(const std::string& images_dir, const std::string& work_dir,
                      const Colmap42Options& options);

}  // namespace mvr
