// `mvrecon stress`: numerical stability sweeps of the geometric core, with success rates.
//   two-view  verification (F / E / H, classification, relative pose) over pixel noise, outlier
//             ratio and degenerate configurations: general, planar, pure rotation, tiny baseline;
//   scale     the whole sparse chain (synthetic features -> matching -> verification -> mapping
//             -> bundle adjustment) on a random model whose coordinates are scaled from 1e-3 to
//             1e6 units;
//   focal     the same chain from very wide (f = 60 px at 640x480) to very narrow (f = 20000 px)
//             cameras;
//   collinear the same chain with every camera centre on one straight line (a sideways track);
//   rotation-averaging  the global mapper's rotation averaging on random 30-view graphs over
//             relative-rotation noise (0-5 deg) and outlier pairs (0-40%);
//   positioning  its global positioning over rotation noise and outlier rays (0-40%).
// Every output is checked for non-finite values; a crash would end the sweep, a NaN fails it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace mvr {

struct StressOptions {
  int trials = 6;  // per cell
  uint64_t seed = 0;
  bool quick = false;  // fewer cells (what the ctest runs)
  int num_threads = -1;
  void Check() const;
};

struct StressCell {
  std::string sweep;  // "two-view", "scale", "focal", "collinear", "rotation-averaging", ...
  std::string name;   // e.g. "planar, noise 1 px, outliers 50%"
  int trials = 0;
  int successes = 0;                    // the right answer to the stated accuracy
  int sensible = 0;                     // two-view: a classification that fits the configuration
  int non_finite = 0;                   // outputs holding NaN or inf
  double worst_rotation_error_deg = 0;  // over the successful trials
  bool easy = false;                    // a cell where the success rate must be (nearly) 100%
};

struct StressReport {
  std::vector<StressCell> cells;
  int total_non_finite = 0;
};

StressReport RunStress(const StressOptions& options);
std::string FormatStressReport(const StressReport& report);
std::string StressReportToJson(const StressReport& report);

}  // namespace mvr
