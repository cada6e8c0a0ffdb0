#include "mvr/pipeline/pipeline.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"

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
  const std::string out_dir = stage.OutputDir(ws);
  const StageStamp st = ReadStageStampFile(out_dir);
  const std::string stamp = st.state == StageStamp::State::kFinished ? st.key : "";
  const bool selected =
      std::find(options.only.begin(), options.only.end(), p.name) != options.only.end();
  // A finished stage's outputs are checked where they would be used as they are (cached, or
  // kept): a missing, truncated or edited file makes the stage run again.
  auto damaged = [&](std::string* why) {
    if (stamp.empty() || !st.has_outputs) return false;
    *why = CheckStageOutputs(out_dir, st.outputs, ws.root());
    return !why->empty();
  };
  std::string damage;
  if (!needed.needed) {
    p.action = StageAction::kSkipped;
    p.reason = needed.reason;
  } else if ((!options.only.empty() && !selected) || !*reached_from) {
    if (damaged(&damage)) {
      p.action = StageAction::kRun;
      p.reason = "output damaged: " + damage;
      p.damaged = true;
    } else {
      p.action = StageAction::kKept;
      p.result = st.result;
      p.reason = !options.only.empty() ? "not in --only" : "before --from " + options.from;
      // Its output stays as it was made: the stages after it depend on that, not on the options
      // of this run.
      if (!stamp.empty()) (*keys)[p.name] = stamp;
    }
  } else if (options.force || (selected && !options.only_if_outdated) || !options.from.empty()) {
    p.action = StageAction::kRun;
    p.reason = options.force ? "--force" : selected ? "--only" : "--from " + options.from;
  } else if (stamp == p.key && !st.has_outputs) {
    p.action = StageAction::kRun;
    p.reason = "its stamp records no outputs to check (an older mvrecon made it)";
  } else if (stamp == p.key && damaged(&damage)) {
    p.action = StageAction::kRun;
    p.reason = "output damaged: " + damage;
    p.damaged = true;
  } else if (stamp == p.key) {
    p.action = StageAction::kCached;
    p.result = st.result;
    p.reason = "up to date";
  } else {
    p.action = StageAction::kRun;
    switch (st.state) {
      case StageStamp::State::kAbsent:
        p.reason = "not done yet";
        break;
      case StageStamp::State::kRunning:
        p.reason = "not finished by an earlier run";
        break;
      case StageStamp::State::kUnreadable:
        p.reason = st.problem;
        p.damaged = true;
        break;
      case StageStamp::State::kFinished:
        p.reason = "inputs or options changed";
        break;
    }
  }
  return p;
}

// Files below dir that an earlier run of the stage wrote: those its stamp records, and those a
// run that did not finish wrote after it started.
std::set<std::string> EarlierOutputs(const std::string& dir, const StageStamp& stamp) {
  std::set<std::string> paths;
  for (const StageOutputRecord& o : stamp.outputs) paths.insert(o.path);
  if (stamp.state == StageStamp::State::kRunning && stamp.started_ns > 0) {
    for (const StageOutputRecord& o : RecordStageOutputs(dir, stamp.started_ns)) {
      paths.insert(o.path);
    }
  }
  return paths;
}

// Removes the files of earlier runs that this run did not write again (an image no longer in
// the input, a model fewer), and the folders that leaves empty. Only mvrecon's own files are
// candidates, so a user's file in a stage folder is never touched.
void RemoveStaleOutputs(const std::string& dir, const std::set<std::string>& earlier,
                        const std::vector<StageOutputRecord>& written) {
  std::set<std::string> now;
  for (const StageOutputRecord& o : written) now.insert(o.path);
  size_t removed = 0;
  for (const std::string& rel : earlier) {
    if (now.count(rel)) continue;
    std::error_code ec;
    std::filesystem::path p = std::filesystem::path(dir) / rel;
    if (!std::filesystem::remove(p, ec) || ec) continue;
    ++removed;
    for (p = p.parent_path(); p != std::filesystem::path(dir) && std::filesystem::is_empty(p, ec);
         p = p.parent_path()) {
      if (ec || !std::filesystem::remove(p, ec)) break;
    }
  }
  if (removed > 0) LogInfo("{}: removed {} outputs of an earlier run", dir, removed);
}

// A stage's run between its stamps: a running stamp first (a run killed inside the stage must
// not look finished, and the stamp records the key so that the next run with the same key may
// keep the units of work this one finished), the finished one, with the record of what it wrote,
// only when Run returned. In a distributed run Begin and Finish are rank 0's.
struct StageRun {
  std::string out_dir;
  std::set<std::string> earlier;
  int64_t started_ns = 0;
  StageRunContext context;

  void Begin(const Stage& stage, const Workspace& ws, const PlannedStage& p) {
    out_dir = stage.OutputDir(ws);
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (ec) throw WriteError(out_dir, "cannot create the stage's folder: " + ec.message());
    const StageStamp before = ReadStageStampFile(out_dir);
    earlier = EarlierOutputs(out_dir, before);
    context.key = p.key;
    if (before.state == StageStamp::State::kRunning && before.running_key == p.key &&
        before.started_ns > 0) {
      for (const StageOutputRecord& o : RecordStageOutputs(out_dir, before.started_ns)) {
        context.resumable.insert(o.path);
      }
    }
    started_ns = FileSystemNow(out_dir);
    std::vector<StageOutputRecord> carried;
    for (const std::string& rel : earlier) carried.push_back({rel, 0, 0});
    WriteRunningStamp(out_dir, p.name, started_ns, carried, p.key);
  }
  void Finish(const PlannedStage& p, const StageReport& report) const {
    const std::vector<StageOutputRecord> written = RecordStageOutputs(out_dir, started_ns);
    RemoveStaleOutputs(out_dir, earlier, written);
    WriteStageStamp(out_dir, p.name, p.key, written, report.result);
  }
};

void RunStage(Stage* stage, const Workspace& ws, const PlannedStage& p, StageReport* report) {
  StageRun run;
  run.Begin(*stage, ws, p);
  stage->Prepare(run.context);
  stage->Run(ws, report);
  run.Finish(p, *report);
}

// A Distributed() stage on every rank: rank 0 begins it, each rank runs its share, and rank 0
// stamps it when no rank failed; otherwise every rank throws the first failure's message.
void RunDistributedStage(Stage* stage, const Workspace& ws, const PlannedStage& p,
                         const Communicator& comm, StageReport* report) {
  StageRun run;
  std::string problem;
  if (comm.is_root()) {
    try {
      run.Begin(*stage, ws, p);
    } catch (const std::exception& e) {
      problem = e.what();
    }
  }
  problem = comm.Broadcast(problem);
  if (!problem.empty()) throw Error(problem);
  // The units rank 0 found resumable, the same on every rank.
  nlohmann::json resumable = nlohmann::json::array();
  for (const std::string& r : run.context.resumable) resumable.push_back(r);
  run.context.key = p.key;
  run.context.resumable.clear();
  for (const auto& r : nlohmann::json::parse(comm.Broadcast(resumable.dump()))) {
    run.context.resumable.insert(r.get<std::string>());
  }
  run.context.communicator = &comm;
  try {
    stage->Prepare(run.context);
    stage->Run(ws, report);
  } catch (const std::exception& e) {
    problem = comm.size() > 1 && !comm.is_root() ? fmt::format("rank {}: {}", comm.rank(), e.what())
                                                 : std::string(e.what());
    if (problem.empty()) problem = "failed";
  }
  const std::vector<std::string> problems = comm.Gather(problem);
  std::string first;
  for (const std::string& q : problems) {
    if (first.empty()) first = q;
  }
  // Rank 0 stamps the stage only when every rank finished its share; each rank's error is its
  // own, rank 0 reports the first.
  if (comm.is_root() && first.empty()) {
    try {
      run.Finish(p, *report);
    } catch (const std::exception& e) {
      first = e.what();
    }
  }
  first = comm.Broadcast(first);
  if (!first.empty()) throw Error(first);
}

// What rank 0 decided for a stage, sent to the other ranks of a distributed run.
std::string DecisionText(const PlannedStage& p, StageStatus status, bool run) {
  return nlohmann::json{{"name", p.name},
                        {"action", static_cast<int>(p.action)},
                        {"reason", p.reason},
                        {"key", p.key},
                        {"damaged", p.damaged},
                        {"status", static_cast<int>(status)},
                        {"run", run}}
      .dump();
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

size_t Pipeline::NumStagesWithDistributed() const {
  size_t n = 0;
  for (size_t i = 0; i < stages_.size(); ++i) {
    if (stages_[i]->Distributed()) n = i + 1;
  }
  return n;
}

std::vector<StageReport> Pipeline::Run(const Workspace& ws, const PipelineOptions& options) const {
  options.Check(StageNames());
  const Communicator single;
  const Communicator& comm = options.communicator ? *options.communicator : single;
  const bool root = comm.is_root();
  // The other ranks take part up to the last distributed stage.
  const size_t last_distributed = comm.distributed() ? NumStagesWithDistributed() : 0;
  if (root) {
    try {
      ws.Create();
    } catch (const std::exception& e) {
      // The other ranks wait for the first stage's decision: they stop too.
      if (last_distributed > 0) comm.Broadcast(nlohmann::json{{"abort", e.what()}}.dump());
      throw;
    }
  }
  std::vector<StageReport> reports;
  std::set<std::string> failed;  // failed stages and those that could not run because of them
  std::map<std::string, std::string> keys;
  bool reached_from = options.from.empty();
  for (size_t i = 0; i < stages_.size(); ++i) {
    if (!root && i >= last_distributed) break;
    Stage* stage = stages_[i].get();
    PlannedStage p;
    StageReport report;
    bool run = false;
    if (root) {
      try {
        p = Decide(*stage, ws, options, &keys, &reached_from);
      } catch (const std::exception& e) {
        if (i >= last_distributed) throw;
        // Rank 0 could not plan the stage: every rank stops.
        comm.Broadcast(nlohmann::json{{"abort", e.what()}}.dump());
        throw;
      }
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
      } else {
        run = p.action == StageAction::kRun;
      }
    }
    if (comm.distributed() && i < last_distributed) {
      const nlohmann::json d =
          nlohmann::json::parse(comm.Broadcast(DecisionText(p, report.status, run)));
      if (d.contains("abort")) throw Error("rank 0: " + d.at("abort").get<std::string>());
      p.name = d.at("name");
      p.action = static_cast<StageAction>(d.at("action").get<int>());
      p.reason = d.at("reason");
      p.key = d.at("key");
      p.damaged = d.at("damaged");
      report.name = p.name;
      report.status = static_cast<StageStatus>(d.at("status").get<int>());
      report.reason = p.reason;
      run = d.at("run");
    }
    const bool here = run && (root || stage->Distributed());
    if (here) {
      if (p.damaged) {
        if (root) LogWarning("stage {}: {}: running it again", p.name, p.reason);
        report.warnings.push_back(p.reason);
      } else if (root) {
        LogInfo("stage {}: {} ({})", p.name, "running", p.reason);
      }
      Timer timer;
      ResetPeakMemory();
      try {
        if (stage->Distributed() && comm.distributed()) {
          RunDistributedStage(stage, ws, p, comm, &report);
        } else {
          RunStage(stage, ws, p, &report);
        }
        report.status = StageStatus::kRan;
      } catch (const std::exception& e) {
        report.status = StageStatus::kFailed;
        report.reason = e.what();
        failed.insert(p.name);
        if (root) LogError("stage {} failed: {}", p.name, e.what());
      }
      report.seconds = timer.ElapsedSeconds();
      report.peak_memory_mb = PeakMemoryBytes() / (1024.0 * 1024.0);
      report.name = p.name;  // a stage may not rename itself
    } else if (root) {
      LogInfo("stage {}: {} ({})", p.name, StageActionName(p.action), p.reason);
      // Outputs taken as they are: report what the run that made them reported.
      if (p.action == StageAction::kCached || p.action == StageAction::kKept) {
        report.result = p.result;
      }
    }
    reports.push_back(report);
    if (root && options.on_stage_done) options.on_stage_done(reports);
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
