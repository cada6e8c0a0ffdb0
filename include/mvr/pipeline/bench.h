// `mvrecon bench`: time against error over the scene suite. For each scene it sweeps the settings
// that trade one for the other - feature budget and detector (ours, OpenCV's SIFT), matcher, pair
// selection, local BA schedule - through features, matching and SfM; COLMAP 3.8 runs on the same
// images in the same process run; stereo sweeps SGM paths against OpenCV's StereoSGBM / BM on the
// scenes with rectified pairs; the hull sweeps resolution and number of views on the scenes with
// masks. Writes OUT/bench.json, OUT/bench.md (the table) and OUT/bench.html (Pareto charts of time
// against error). Times are wall clock on this machine, at the given thread count.
//
// `mvrecon bench --datasets DIR,DIR,...` benchmarks real photographs instead: a dataset folder is
// DIR/images + DIR/gt (a COLMAP text model of the surveyed cameras). For each dataset, in one run,
// on the same images with the same intrinsics (the first camera line of gt/cameras.txt, held
// fixed; with unknown_intrinsics none, every side guessing its own): mvrecon through the sparse
// stage, COLMAP 4.2 incremental and global (pycolmap 4.2.1 in the venv of
// scripts/setup-colmap42.sh; when absent its columns say so and the rest runs) and COLMAP 3.8,
// each scored by ScoreComparedRun. Writes OUT/bench.md (one table per dataset) and OUT/bench.json.
//
// `mvrecon bench --scaling` measures cost curves instead: the street family of datasets-synthetic
// (street.json) rendered at each of scaling_views (cached in OUT/scenes), ordered and with shuffled
// names, each through features, matching and sparse with the default options (pairs auto:
// sequential + retrieval loop candidates for ordered input, retrieval for unordered). Per size:
// each stage's wall time and peak memory (VmHWM, reset when the stage starts), registered views,
// median rotation error, final drift. Writes OUT/bench.md (the table and, per stage, the exponent
// of a least-squares fit of log time on log views), OUT/bench.json and OUT/bench.html (log-log
// charts). Optionally COLMAP 4.2 incremental (exhaustive matching) on the ordered sizes up to
// scaling_colmap42_max_views.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "mvr/pipeline/colmap_compare.h"

namespace mvr {

struct BenchOptions {
  std::vector<std::string> scenes = {"default", "orbit", "stereo"};
  std::string out_dir;
  bool colmap = true;  // also run COLMAP on the SfM scenes
  std::string colmap_path = "colmap";
  bool quick = false;  // fewer settings (a smoke run of the benchmark itself)
  int num_threads = -1;
  uint64_t seed = 0;
  // Real-photo mode (instead of scenes): dataset folders (images/ + gt/).
  std::vector<std::string> datasets;
  bool unknown_intrinsics = false;  // no side is given the intrinsics of gt/cameras.txt
  std::string colmap42_python;      // empty: what scripts/setup-colmap42.sh --check prints
  // Real-photo mode: also the stage swaps with COLMAP 4.2 (where the error enters): mvrecon's
  // features into COLMAP's matching and mapper, mvrecon's verified matches into COLMAP's
  // verification and mappers, COLMAP's features into mvrecon's matching and mapper, COLMAP's
  // verified matches into mvrecon's mapper.
  bool ablation = false;
  // Scaling mode: the street family at these numbers of views.
  bool scaling = false;
  std::vector<int> scaling_views = {50, 100, 200, 400, 800};
  bool scaling_unordered = true;       // also the shuffled-name member of each size
  int scaling_colmap42_max_views = 0;  // COLMAP 4.2 on the ordered sizes up to this (0: none)
  // Scaling mode: run each size as `MVRECON reconstruct` in a child process, so that its peak
  // memory starts from a fresh heap (`mvrecon bench` passes itself); "": in this process.
  std::string mvrecon_path;
  void Check() const;
};

// One dataset of the real-photo mode: the sides in table order (mvrecon, COLMAP 4.2 incremental,
// COLMAP 4.2 global, COLMAP 3.8) and their column headers.
struct DatasetBench {
  std::string name, path;
  size_t num_images = 0;
  std::string camera;  // "PINHOLE 768x512 689.87,..." given to every side, or "unknown"
  std::vector<ComparedRun> runs;
  std::vector<std::string> headers;
  std::vector<std::string> notes;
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

// One size of the scaling mode.
struct ScalingRow {
  int views = 0;
  std::string order;                             // "ordered" or "unordered"
  std::string method = "mvrecon";                // or "colmap42-incremental"
  bool ok = false;                               // every stage ran
  std::map<std::string, double> seconds;         // per stage: features, matching, sparse
  std::map<std::string, double> peak_memory_mb;  // per stage (mvrecon only)
  double pairs_tested = 0;
  size_t registered = 0;
  double rotation_error_deg_median = 0;
  double final_drift_rel = -1;  // < 0: not measured (unordered input has no sequence)
  std::string notes;
};

// y = scale * x^exponent by least squares on (log x, log y); points with x or y <= 0 are left out.
struct PowerLawFit {
  bool valid = false;  // at least two distinct x
  double exponent = 0, scale = 0;
  int num_points = 0;
};
PowerLawFit FitPowerLaw(const std::vector<double>& x, const std::vector<double>& y);

struct BenchResult {
  std::vector<BenchRow> rows;                       // scene mode
  std::vector<DatasetBench> datasets;               // real-photo mode
  std::vector<ScalingRow> scaling;                  // scaling mode
  std::string json_path, markdown_path, html_path;  // html: scene mode only
};

BenchResult RunBench(const BenchOptions& options);
std::string FormatBenchTable(const std::vector<BenchRow>& rows);  // markdown
// The real-photo mode's bench.md: a header with the settings, then one table per dataset.
std::string FormatDatasetBench(const BenchOptions& options, const std::string& colmap42,
                               const std::vector<DatasetBench>& datasets);
// The scaling mode's bench.md: the table, then the fitted exponents per stage and order.
std::string FormatScalingBench(const std::vector<ScalingRow>& rows);

}  // namespace mvr
