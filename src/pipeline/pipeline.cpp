#include "mvr/pipeline/pipeline.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"

namespace mvr {

void PipelineOptions::Check(const std::vector<std::string>& names) const {
  auto known = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  };
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  for (const std::string& n : only) {
    MVR_CHECK_OPTION(known(n), "only", "unknown stage '" + n + "' (stages: " + list + ")");
  }
  for (const std::string& n : skip) {
    MVR_CHECK_OPTION(known(n), "skip", "unknown stage '" + n + "' (stages: " + list + ")");
  }
  MVR_CHECK_OPTION(from.empty() || known(from), "from",
                   "unknown stage '" + from + "' (stages: " + list + ")");
  MVR_CHECK_OPTION(from.empty() || only.empty(), "from", "use either --only or --from, not both");
}

void Pipeline::AddStage(std::unique_ptr<Stage> stage) {
  MVR_CHECK(!FindStage(stage->Name()));
  for (const std::string& dep : stage->DependsOn()) {
    MVR_CHECK_MSG(FindStage(dep), "stage " + stage->Name() + " depends on unknown stage " + dep);
  }
  stages_.push_back(std::move(stage));
}

std::vector<std::string> Pipeline::StageNames() const {
  std::vector<std::string> names;
  for (const auto& s : stages_) names.push_back(s->Name());
  return names;
}

Stage* Pipeline::FindStage(const std::string& name) const {
  for (const auto& s : stages_) {
    if (s->Name() == name) return s.get();
  }
  return nullptr;
}

const char* StageActionName(StageAction action) {
  switch (action) {
    case StageAction::kRun:
      return "run";
    case StageAction::kCached:
      return "cached";
    case StageAction::kSkipped:
      return "skipped";
    case StageAction::kKept:
      return "kept";
  }
  return "?";
}

namespace {

// The status of a stage that is not run (a stage to run gets its status from running it).
StageStatus StatusBeforeRunning(StageAction action) {
  switch (action) {
    case StageAction::kCached:
      return StageStatus::kCached;
    case StageAction::kKept:
      return StageStatus::kKept;
    case StageAction::kRun:
    case StageAction::kSkipped:
      break;
  }
  return StageStatus::kSkipped;
}

// Decides what to do with one stage, given the keys of the stages before it. The key is computed
// now (not up front) because a stage's inputs may only exist once the stages before it have run.
PlannedStage Decide(const Stage& stage, const Workspace& ws, const PipelineOptions& options,
                    std::map<std::string, std::string>* keys, bool* reached_from) {
  PlannedStage p;
  p.name = stage.Name();
  if (!*reached_from && p.name == options.from) *reached_from = true;
  Hasher h;
  h.Add(p.name).Add(stage.OptionsKey());
  for (const std::string& dep : stage.DependsOn()) h.Add(dep).Add((*keys)[dep]);
  // Stages skipped by --skip, and those that need them, carry the key "--skip".
  StageDecision needed;
  std::string skipped_dep;
  for (const std::string& dep : stage.DependsOn()) {
    if ((*keys)[dep] == "--skip") skipped_dep = dep;
  }
  const bool skip_option =
      std::find(options.skip.begin(), options.skip.end(), p.name) != options.skip.end();
  if (skip_option) {
    needed = {false, "--skip"};
  } else if (!skipped_dep.empty()) {
    needed = {false, "needs " + skipped_dep + " (--skip)"};
  } else {
    needed = stage.Needed(ws);
  }
  if (needed.needed) stage.HashInputs(ws, &h);
  p.key = h.HexDigest();
  (*keys)[p.name] = needed.needed                           ? p.key
                    : (skip_option || !skipped_dep.empty()) ? "--skip"
                                                            : "skipped";
  const std::string stamp = ReadStageStamp(stage.OutputDir(ws));
  const bool selected =
      std::find(options.only.begin(), options.only.end(), p.name) != options.only.end();
  if (!needed.needed) {
    p.action = StageAction::kSkipped;
    p.reason = needed.reason;
  } else if ((!options.only.empty() && !selected) || !*reached_from) {
    p.action = StageAction::kKept;
    p.reason = !options.only.empty() ? "not in --only" : "before --from " + options.from;
    // Its output stays as it was made: the stages after it depend on that, not on the options
    // of this run.
    if (!stamp.empty()) (*keys)[p.name] = stamp;
  } else if (options.force || (selected && !options.only_if_outdated) || !options.from.empty()) {
    p.action = StageAction::kRun;
    p.reason = options.force ? "--force" : selected ? "--only" : "--from " + options.from;
  } else if (stamp == p.key) {
    p.action = StageAction::kCached;
    p.reason = "up to date";
  } else {
    p.action = StageAction::kRun;
    p.reason = stamp.empty() ? "not done yet" : "inputs or options changed";
  }
  return p;
}

}  // namespace

std::vector<PlannedStage> Pipeline::MakePlan(const Workspace& ws,
                                             const PipelineOptions& options) const {
  options.Check(StageNames());
  std::vector<PlannedStage> plan;
  std::map<std::string, std::string> keys;
  bool reached_from = options.from.empty();
  for (const auto& stage : stages_) {
    plan.push_back(Decide(*stage, ws, options, &keys, &reached_from));
    // A stage that will run changes its outputs: what depends on it will run too.
    if (plan.back().action == StageAction::kRun) keys[plan.back().name] += "+rerun";
  }
  return plan;
}

std::vector<StageReport> Pipeline::Run(const Workspace& ws, const PipelineOptions& options) const {
  options.Check(StageNames());
  ws.Create();
  std::vector<StageReport> reports;
  std::set<std::string> failed;  // failed stages and those that could not run because of them
  std::map<std::string, std::string> keys;
  bool reached_from = options.from.empty();
  for (size_t i = 0; i < stages_.size(); ++i) {
    Stage* stage = stages_[i].get();
    const PlannedStage p = Decide(*stage, ws, options, &keys, &reached_from);
    StageReport report;
    report.name = p.name;
    report.status = StatusBeforeRunning(p.action);
    report.reason = p.reason;
    std::string blocked_by;
    for (const std::string& dep : stage->DependsOn()) {
      if (failed.count(dep)) blocked_by = dep;
    }
    if (p.action == StageAction::kRun && !blocked_by.empty()) {
      report.status = StageStatus::kSkipped;
      report.reason = "needs " + blocked_by + ", which failed";
      failed.insert(p.name);
    } else if (p.action == StageAction::kRun) {
      LogInfo("stage {}: {} ({})", p.name, "running", p.reason);
      const std::string out_dir = stage->OutputDir(ws);
      std::error_code ec;
      std::filesystem::create_directories(out_dir, ec);
      // Invalidate the stamp first: a run killed inside the stage must not look finished.
      std::filesystem::remove(std::filesystem::path(out_dir) / "stamp.json", ec);
      Timer timer;
      ResetPeakMemory();
      try {
        stage->Run(ws, &report);
        report.status = StageStatus::kRan;
        WriteStageStamp(out_dir, p.name, p.key);
      } catch (const std::exception& e) {
        report.status = StageStatus::kFailed;
        report.reason = e.what();
        failed.insert(p.name);
        LogError("stage {} failed: {}", p.name, e.what());
      }
      report.seconds = timer.ElapsedSeconds();
      report.peak_memory_mb = PeakMemoryBytes() / (1024.0 * 1024.0);
      report.name = p.name;  // a stage may not rename itself
    } else {
      LogInfo("stage {}: {} ({})", p.name, StageActionName(p.action), p.reason);
    }
    reports.push_back(report);
    if (options.on_stage_done) options.on_stage_done(reports);
  }
  return reports;
}

std::string FormatPlan(const std::vector<PlannedStage>& plan) {
  std::string s = fmt::format("{:<12} {:<8} {}\n", "stage", "action", "why");
  for (const PlannedStage& p : plan)
    s += fmt::format("{:<12} {:<8} {}\n", p.name, StageActionName(p.action), p.reason);
  return s;
}

}  // namespace mvr
