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

#include <memory>
#include <set>
#include <string>
#include <vector>

#include "mvr/core/hash.h"
#include "mvr/dist/communicator.h"
#include "mvr/pipeline/distributed_run.h"
#include "mvr/pipeline/stage_options.h"
#include "mvr/pipeline/stage_results.h"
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

// What a stage reports after running (it fills result and warnings; the runner fills the rest).
struct StageReport {
  std::string name;
  StageStatus status = StageStatus::kSkipped;
  std::string reason;  // why it ran or was skipped
  double seconds = 0.0;
  double peak_memory_mb = 0.0;
  StageResult result;                 // counts, and errors against ground truth where it exists
  std::vector<std::string> warnings;  // e.g. "image a.png is corrupt, skipped"
};

struct StageDecision {
  bool needed = true;
  std::string reason;
};

// What the runner tells a stage before it runs.
struct StageRunContext {
  std::string key;  // the cache key its outputs will be stamped with
  // Outputs (paths relative to OutputDir) that an earlier run with the same key wrote before it
  // was killed. Written atomically, so complete: a stage may keep them as finished units of work
  // (an image's features), and must then touch them (TouchFile) so that this run records them.
  std::set<std::string> resumable;
  // The processes of the run: a Distributed() stage runs on each and splits its work over them.
  const Communicator* communicator = nullptr;  // null: one process
  int rank() const { return communicator ? communicator->rank() : 0; }
  int size() const { return communicator ? communicator->size() : 1; }
  // What a distributed stage hands its controller: the communicator, key and resumable outputs.
  DistributedRun Share() const {
    return {communicator, key, std::vector<std::string>(resumable.begin(), resumable.end())};
  }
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
  // Called by the runner before Run, on every rank that runs the stage.
  virtual void Prepare(const StageRunContext& context) {}
  // Whether the stage runs on every rank of a distributed run (each doing its share; rank 0's
  // report is the stage's), rather than on rank 0 alone. Run must then make the same collective
  // calls on every rank, whatever fails.
  virtual bool Distributed() const { return false; }
};

// Stamps: OutputDir/stamp.json, written by the runner (Pipeline::Run), never by a stage.
//   finished: {"stage": NAME, "key": HEX, "finished": ISO time,
//              "result": {"counts": {...}, "errors": {...}},
//              "outputs": [{"path": REL, "size": BYTES, "hash": HEX}, ...]}
//   running:  {"stage": NAME, "state": "running", "started_ns": T, "resume_key": HEX,
//              "outputs": [...]}
// A finished stamp lists every file the stage wrote (paths relative to OutputDir, their size and
// ContentHasher digest), so that the next run can tell a missing, truncated or edited output from
// a good one (CheckStageOutputs). A running stamp replaces it while the stage runs: the stage is
// not done, and the files the runs before it wrote (its "outputs", and files written since
// started_ns by a run that was killed) are known as mvrecon's, which is what lets the runner
// remove an output that a later run no longer makes without ever touching a file it did not write.
struct StageOutputRecord {
  std::string path;  // relative to the stage's output folder, '/'-separated
  uint64_t size = 0;
  uint64_t hash = 0;
};

struct StageStamp {
  enum class State { kAbsent, kUnreadable, kRunning, kFinished };
  State state = State::kAbsent;
  std::string problem;       // kUnreadable: why
  std::string key;           // kFinished
  bool has_outputs = false;  // kFinished: false for a stamp of an older mvrecon (no record)
  int64_t started_ns = 0;    // kRunning: when the run that wrote it started (file-system time)
  std::string running_key;   // kRunning: the key that run was to stamp (none from older ones)
  std::vector<StageOutputRecord> outputs;
  // kFinished: what the stage reported when it made these outputs, which a later run that takes
  // them as cached reports again (none from an older mvrecon, or when it cannot be read).
  StageResult result;
};

StageStamp ReadStageStampFile(const std::string& output_dir);
std::string ReadStageStamp(const std::string& output_dir);  // key when finished, else ""
void WriteStageStamp(const std::string& output_dir, const std::string& stage,
                     const std::string& key, const std::vector<StageOutputRecord>& outputs = {},
                     const StageResult& result = {});
void WriteRunningStamp(const std::string& output_dir, const std::string& stage, int64_t started_ns,
                       const std::vector<StageOutputRecord>& outputs, const std::string& key = "");
// Sets a file's modification time to now (an output kept from a killed run, recorded again).
// Throws WriteError when it cannot.
void TouchFile(const std::string& path);

// The modification time the file system gives a file written now in `dir` (a probe file, created
// and removed): files the stage writes after it are at least as new, whatever the clocks say.
int64_t FileSystemNow(const std::string& dir);
// The files below output_dir modified at or after since_ns (stamp.json and temporary files of
// atomic writes left out), with their digests, sorted by path.
std::vector<StageOutputRecord> RecordStageOutputs(const std::string& output_dir, int64_t since_ns);
// "" when every recorded output is there with its size and digest; else what is wrong with the
// first one that is not, e.g. "features/a.png.feat is missing" (paths shown relative to
// shown_from, usually the workspace root).
std::string CheckStageOutputs(const std::string& output_dir,
                              const std::vector<StageOutputRecord>& outputs,
                              const std::string& shown_from);

}  // namespace mvr
