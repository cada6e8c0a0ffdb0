// `mvrecon bench`: time against error over the scene suite. For each scene it sweeps the settings
// that trade one for the other - feature budget and detector (ours, OpenCV's SIFT), matcher, pair
// selection, local BA schedule - through features, matching and SfM; COLMAP 3.8 runs on the same
// images in the same process run; stereo sweeps SGM paths against OpenCV's StereoSGBM / BM on the
// scenes with rectified pairs; the hull sweeps resolution and number of views on the scenes with
// masks. Writes OUT/bench.json, OUT/bench.md (the table) and OUT/bench.html (Pareto charts of time
// against error). Times are wall clock on this machine, at the given thread count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace mvr {

struct BenchOptions {
  std::vector<std::string> scenes = {"default", "orbit", "stereo"};
  std::string out_dir;
  bool colmap = true;  // also run COLMAP on the SfM scenes
  std::string colmap_path = "colmap";
  bool quick = false;  // fewer settings (a smoke run of the benchmark itself)
  int num_threads = -1;
  uint64_t seed = 0;
  void Check() const;
};

struct BenchRow {
  std::string scene;
  std::string task;     // "sfm", "stereo", "hull"
  std::string setting;  // e.g. "sift 8192, bruteforce, exhaustive"
  std::string method;   // "mvrecon", "colmap", "opencv-sgbm", ...
  bool ok = false;      // ran, and (sfm) registered every image
  double seconds = 0;
  std::string error_name;  // "rotation error median [deg]", "bad-2", "1 - IoU"
  double error = 0;
  std::string notes;
};

struct BenchResult {
  std::vector<BenchRow> rows;
  std::string json_path, markdown_path, html_path;
};

BenchResult RunBench(const BenchOptions& options);
std::string FormatBenchTable(const std::vector<BenchRow>& rows);  // markdown

}  // namespace mvr
