// The stage interface that the batch pipeline is built from, and the cache stamps that let a run
// skip what is up to date and resume after being killed.
//
// A stage declares what it depends on (upstream stages), the folder it writes, and a text of the
// options that change its output. Its cache key hashes its name, that text, the keys of its
// upstream stages and any extra inputs it reads directly (HashInputs). When the stage finishes,
// the runner writes OutputDir/stamp.json holding the key; a later run whose key matches the stamp
// skips the stage. A stage killed half-way has no (or an older) stamp, so it runs again; its files
// are written atomically, so no half-written output is ever read.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mvr/core/hash.h"
#include "mvr/pipeline/stage_options.h"
#include "mvr/pipeline/workspace.h"

namespace mvr {

// What became of a stage in a run. report.json spells them as StageStatusName() does.
enum class StageStatus {
  kRan,      // it ran and finished
  kCached,   // up to date: its output was reused
  kSkipped,  // not needed by the scene, --skip, or a stage it needs failed
  kKept,     // outside --only / before --from: its output is used as it is
  kFailed,   // it ran and threw
};
const char* StageStatusName(StageStatus status);  // "ran", "cached", "skipped", "kept", "failed"
// Code that still compares against the names (src/pipeline/bench.cpp, colmap_compare.cpp, which
// are being changed elsewhere) keeps compiling; new code compares enums.
inline bool operator==(StageStatus status, std::string_view name) {
  return name == StageStatusName(status);
}
inline bool operator!=(StageStatus status, std::string_view name) {
  return !(status == name);
}

// What a stage reports after running (it fills counts and errors; the runner fills the rest).
struct StageReport {
  std::string name;
  StageStatus status = StageStatus::kSkipped;
  std::string reason;  // why it ran or was skipped
  double seconds = 0.0;
  double peak_memory_mb = 0.0;
  std::map<std::string, double> counts;  // e.g. "images": 36, "keypoints": 72000
  std::map<std::string, double> errors;  // against ground truth where it exists
  std::vector<std::string> warnings;     // e.g. "image a.png is corrupt, skipped"
};

struct StageDecision {
  bool needed = true;
  std::string reason;
};

class Stage {
 public:
  virtual ~Stage() = default;
  virtual std::string Name() const = 0;
  virtual std::vector<std::string> DependsOn() const = 0;
  virtual std::string OutputDir(const Workspace& ws) const = 0;
  // Every option that changes the output, as text (e.g. "max_features=8000;detector=sift").
  virtual std::string OptionsKey() const = 0;
  // The options the stage declares (its config section and the per-stage tool's flags).
  virtual std::vector<OptionInfo> DescribeOptions() const { return {}; }
  // Inputs read directly from the workspace rather than from upstream stages (image files,
  // masks, ground truth): add them to the hasher.
  virtual void HashInputs(const Workspace& ws, Hasher* hasher) const {}
  // Whether the scene needs this stage at all (no masks -> no hull).
  virtual StageDecision Needed(const Workspace& ws) const { return {true, "always runs"}; }
  // Does the work; throws on failure that stops the stage (bad input is reported per item in
  // report->warnings where the stage can go on without it).
  virtual void Run(const Workspace& ws, StageReport* report) = 0;
};

// Stamps: OutputDir/stamp.json = {"stage": NAME, "key": HEX, "finished": ISO time}.
std::string ReadStageStamp(const std::string& output_dir);  // key, or "" if absent or unreadable
void WriteStageStamp(const std::string& output_dir, const std::string& stage,
                     const std::string& key);

}  // namespace mvr
