// The batch pipeline: a graph of stages (stage.h) run in order, each skipped when the scene does
// not need it or when its output is up to date.
//
// Planning, for every stage in order:
//   * listed in --skip, or not needed by the scene (Stage::Needed) -> "skipped", with the reason;
//   * --only given and the stage not in it, or before --from -> "kept" (its existing output is
//     used as it is, stamped or not; what depends on it is keyed by its stamp, i.e. by what
//     its output was made from) - unless its stamp's outputs are damaged: then "run";
//   * --force, listed in --only (unless only_if_outdated), or at/after --from -> "run";
//   * its stamp matches its cache key                   -> "cached", unless an output the stamp
//                                                           records is missing, truncated or
//                                                           edited: then "run" (damaged);
//   * otherwise                                         -> "run" (no stamp yet, or inputs or
//                                                           options changed: the reason says
//                                                           which).
// A stage's cache key hashes its name, OptionsKey(), HashInputs() and the keys of the stages it
// depends on, so a changed option reruns exactly that stage and what depends on it.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mvr/pipeline/stage.h"

namespace mvr {

struct PipelineOptions {
  std::vector<std::string>
      only;          // run just these stages (the others' outputs are used as they are)
  std::string from;  // run this stage and every later one, unconditionally
  std::vector<std::string> skip;  // never run these (nor what depends on them)
  bool force = false;             // run every needed stage even if up to date
  // The stages of --only run only when they are not up to date (the per-stage tools: a stage
  // that `reconstruct` already made is reused); without it --only always runs them.
  bool only_if_outdated = false;
  // Called after every stage with the reports so far (e.g. to rewrite report.json): a run killed
  // half-way still leaves a report of what finished.
  std::function<void(const std::vector<StageReport>&)> on_stage_done;
  // The processes of a distributed run (null or one rank: this process alone). Every rank calls
  // Run: rank 0 plans, runs the stages that are not Distributed() and writes the stamps; every
  // rank runs its share of a Distributed() stage. The others return after the last distributed
  // stage, with the reports of the stages so far as rank 0 decided them (statuses only).
  const Communicator* communicator = nullptr;
  void Check(const std::vector<std::string>& stage_names) const;
};

// What the planner decided for a stage (`mvrecon plan` spells them as StageActionName() does).
enum class StageAction { kRun, kCached, kSkipped, kKept };
const char* StageActionName(StageAction action);  // "run", "cached", "skipped", "kept"

struct PlannedStage {
  std::string name;
  StageAction action = StageAction::kRun;
  std::string reason;
  std::string key;  // cache key (hex)
  // Its stamp or a recorded output is missing, truncated or changed (the reason says which): it
  // runs again, with a warning.
  bool damaged = false;
  // kCached and kKept: what the run that made the outputs reported (from its stamp).
  StageResult result;
};

class Pipeline {
 public:
  void AddStage(std::unique_ptr<Stage> stage);
  std::vector<std::string> StageNames() const;
  Stage* FindStage(const std::string& name) const;

  std::vector<PlannedStage> MakePlan(const Workspace& ws, const PipelineOptions& options) const;
  // Runs the plan. A stage that throws is reported as "failed" and stops the stages that depend on
  // it (they are reported as skipped with the reason); independent stages still run. A
  // distributed stage fails when it throws on any rank (the first rank's message is the reason).
  std::vector<StageReport> Run(const Workspace& ws, const PipelineOptions& options) const;
  // The stages up to the last Distributed() one: the other ranks of a distributed run return
  // from Run once rank 0 has reported that many stages (on_stage_done).
  size_t NumStagesWithDistributed() const;

 private:
  std::vector<std::unique_ptr<Stage>> stages_;
};

// "stage  action  reason" lines for `mvrecon plan`.
std::string FormatPlan(const std::vector<PlannedStage>& plan);

}  // namespace mvr
