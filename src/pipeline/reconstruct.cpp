#include "mvr/pipeline/reconstruct.h"

#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/synth/renderer.h"
#include "stage_results_json.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

// A config file that cannot be read or parsed is a usage error like any other option error (the
// same exit code), still naming the file and where in it.
nlohmann::json LoadConfig(const ReconstructOptions& options) {
  const std::string& path = options.config_file;
  if (path.empty() && options.config_text.empty()) return nlohmann::json::object();
  try {
    return internal::ParseConfigText(
        options.config_text.empty() ? ReadFileToString(path) : options.config_text, path);
  } catch (const InputError& e) {
    std::string message = e.what();  // "FILE: ..." or "FILE:LINE: ...": the file is named once
    if (message.rfind(path + ":", 0) == 0) message = message.substr(path.size() + 1);
    if (!message.empty() && message[0] == ' ') message.erase(0, 1);
    throw OptionError(path, "config", message);
  }
}

Pipeline BuildPipeline(const ReconstructOptions& options) {
  internal::StageContext context;
  context.options = &options;
  context.config = LoadConfig(options);
  context.config_file = options.config_file;
  Pipeline pipeline;
  pipeline.AddStage(internal::MakeRenderStage(context));
  pipeline.AddStage(internal::MakeFeaturesStage(context));
  pipeline.AddStage(internal::MakeMatchingStage(context));
  pipeline.AddStage(internal::MakeSparseStage(context));
  pipeline.AddStage(internal::MakeStereoStage(context));
  pipeline.AddStage(internal::MakeHullStage(context));
  const std::vector<std::string> names = pipeline.StageNames();
  for (auto it = context.config.begin(); it != context.config.end(); ++it) {
    if (std::find(names.begin(), names.end(), it.key()) == names.end()) {
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
      throw InputError(options.config_file, 0, it.key(), "unknown stage (stages: " + list + ")");
    }
  }
  return pipeline;
}

void WriteReportJson(const Workspace& ws, const std::vector<StageReport>& reports, double seconds) {
  nlohmann::json j;
  j["workspace"] = ws.root();
  j["input"] = {{"kind", InputKindName(ws.input().kind)}, {"source", ws.input().source}};
  j["seconds"] = seconds;
  j["machine"] = {{"cpu", CpuIsaSummary()}, {"isa", IsaName(IsaInUse())}};
  j["stages"] = nlohmann::json::array();
  for (const StageReport& r : reports) j["stages"].push_back(internal::StageReportToJson(r));
  WriteStringAtomic(ws.ReportJsonPath(), j.dump(2) + "\n");
}

}  // namespace

void ReconstructOptions::Check() const {
  MVR_CHECK_OPTION(!workspace.empty(), "out", "give the workspace folder");
  MVR_CHECK_OPTION(camera_params.empty() || !camera_model.empty(), "camera-params",
                   "needs --camera-model");
  MVR_CHECK_OPTION(camera_model.empty() || !camera_params.empty(), "camera-model",
                   "needs --camera-params (the known intrinsics)");
  // Known intrinsics are checked before any stage runs on them.
  if (!camera_model.empty()) internal::MakeKnownCamera(camera_model, camera_params);
}

Workspace ResolveWorkspace(const ReconstructOptions& options) {
  options.Check();
  // No input: the one recorded in the workspace (input.json of an earlier run), else the input
  // folders below it.
  if (options.input.empty()) return Workspace::Open(options.workspace);
  WorkspaceInput in;
  if (fs::is_directory(options.input)) {
    const fs::path dir = fs::absolute(options.input);
    if (fs::is_directory(dir / "images")) {
      in = WorkspaceInput::Below(dir.string());  // a dataset layout (images/, masks/, gt/, ...)
    } else {
      in = WorkspaceInput::Below((fs::path(options.workspace) / "input").string());
      in.images_dir = dir.string();  // a plain folder of images, read in place
    }
    in.kind = InputKind::kFolder;
    in.source = dir.string();
    // A bare name that is both a folder here and a built-in scene: the folder wins, said aloud.
    if (options.input.find('/') == std::string::npos) {
      try {
        const std::string scene = ResolveSceneFile(options.input);
        LogWarning(
            "{}: taking the folder {}, not the built-in scene {} of the same name (give "
            "the scene's path to use it)",
            options.input, dir.string(), fs::absolute(scene).string());
      } catch (const std::exception&) {
        // No scene of that name: nothing to mix up.
      }
    }
    if (!options.masks_dir.empty()) in.masks_dir = fs::absolute(options.masks_dir).string();
  } else {
    in = WorkspaceInput::Below((fs::path(options.workspace) / "scene").string());
    in.kind = InputKind::kScene;
    in.source = fs::absolute(ResolveSceneFile(options.input)).string();
  }
  return Workspace(options.workspace, in);
}

std::vector<PlannedStage> PlanReconstruction(const ReconstructOptions& options) {
  const Workspace ws = ResolveWorkspace(options);
  return BuildPipeline(options).MakePlan(ws, options.pipeline);
}

namespace {

// The lock and input.json of a distributed run: rank 0 claims the workspace, and every rank
// throws the same kind of error when it cannot (the other ranks never write before it did).
std::unique_ptr<WorkspaceLock> ClaimOnRoot(const Workspace& ws, const ReconstructOptions& options,
                                           const Communicator& comm) {
  std::unique_ptr<WorkspaceLock> lock;
  nlohmann::json problem = nullptr;
  std::exception_ptr error;
  if (comm.is_root()) {
    try {
      lock = ClaimWorkspace(ws.root(), options.pipeline.force);
      ws.SaveInput();
    } catch (const WorkspaceBusyError& e) {
      problem = {{"kind", "busy"}, {"what", e.what()}};
      error = std::current_exception();
    } catch (const OptionError& e) {
      problem = {{"kind", "option"}, {"field", e.field()}, {"what", e.message()}};
      error = std::current_exception();
    } catch (const std::exception& e) {
      problem = {{"kind", "error"}, {"what", e.what()}};
      error = std::current_exception();
    }
  }
  problem = nlohmann::json::parse(comm.Broadcast(problem.dump()));
  if (error) std::rethrow_exception(error);
  if (problem.is_null()) return lock;
  const std::string what = problem.at("what");
  if (problem.at("kind") == "busy") throw WorkspaceBusyError(what);
  if (problem.at("kind") == "option")
    throw OptionError(problem.at("field").get<std::string>(), what);
  throw Error(what);
}

}  // namespace

ReconstructResult Reconstruct(const ReconstructOptions& options) {
  Timer timer;
  const Communicator single;
  const Communicator& comm = options.communicator ? *options.communicator : single;
  const Workspace ws = ResolveWorkspace(options);
  Pipeline pipeline = BuildPipeline(options);
  std::unique_ptr<WorkspaceLock> lock;
  if (comm.distributed()) {
    lock = ClaimOnRoot(ws, options, comm);
  } else {
    lock = ClaimWorkspace(ws.root(), options.pipeline.force);
    ws.SaveInput();
  }
  ReconstructResult result;
  PipelineOptions po = options.pipeline;
  po.communicator = &comm;
  // The report after each stage is a progress view: when it cannot be written (the disk is full)
  // the stages still run, and the failure is said once.
  bool report_warned = false;
  size_t stages_done = 0;
  po.on_stage_done = [&](const std::vector<StageReport>& reports) {
    stages_done = reports.size();
    try {
      WriteReportJson(ws, reports, timer.ElapsedSeconds());
    } catch (const WriteError& e) {
      if (!report_warned) LogWarning("report.json not written: {}", e.what());
      report_warned = true;
    }
  };
  try {
    result.reports = pipeline.Run(ws, po);
  } catch (...) {
    // Rank 0 failed after the other ranks left the pipeline: they wait for its word (before, the
    // pipeline has stopped them).
    if (comm.distributed() && comm.is_root() &&
        stages_done >= pipeline.NumStagesWithDistributed()) {
      comm.Broadcast("failed");
    }
    throw;
  }
  if (!comm.is_root()) {
    // Rank 0 runs the stages after the distributed ones: wait for its word (without spinning).
    result.failed = comm.Broadcast("") == "failed";
    result.seconds = timer.ElapsedSeconds();
    return result;
  }
  result.seconds = timer.ElapsedSeconds();
  bool stage_failed = false;
  for (const StageReport& r : result.reports) stage_failed |= r.status == StageStatus::kFailed;
  result.failed = stage_failed;
  try {
    WriteReportJson(ws, result.reports, result.seconds);
  } catch (const WriteError& e) {
    // After a failed stage, whose error is the one to act on (usually the same full disk), the
    // report's failure is a consequence; after a run whose stages all ran it is the error.
    if (!stage_failed) {
      comm.Broadcast("failed");
      throw;
    }
    if (!report_warned) LogWarning("report.json not written: {}", e.what());
  }
  try {
    internal::WriteReportHtml(ws, result.reports, result.seconds);
  } catch (const std::exception& e) {
    LogWarning("report.html not written: {}", e.what());
  }
  comm.Broadcast(stage_failed ? "failed" : "ok");
  return result;
}

StageReport RunStage(const ReconstructOptions& options, const std::string& stage) {
  const Workspace ws = ResolveWorkspace(options);
  Pipeline pipeline = BuildPipeline(options);
  ReconstructOptions o = options;
  o.pipeline.only = {stage};
  o.pipeline.from.clear();
  o.pipeline.only_if_outdated = !options.pipeline.force;
  o.pipeline.force = false;  // --force is for this stage only
  const std::unique_ptr<WorkspaceLock> lock =
      ClaimWorkspace(ws.root(), options.pipeline.force || options.named_workspace);
  ws.SaveInput();
  for (const StageReport& r : pipeline.Run(ws, o.pipeline)) {
    if (r.name == stage) return r;
  }
  throw InternalError("stage " + stage + " not run");
}

StereoPairSummary MatchStereoPair(const ReconstructOptions& options, const std::string& left,
                                  const std::string& right, const std::string& out_dir,
                                  const StereoCalibration& calibration) {
  internal::StageContext context;
  context.options = &options;
  context.config = LoadConfig(options);
  context.config_file = options.config_file;
  const StereoWorkspaceOptions stage = internal::StereoStageOptions(context);
  StereoPairOptions o;
  o.match = stage.match;
  o.point_stride = stage.point_stride;
  o.calibration = calibration;
  return RunStereoPair(left, right, out_dir, o);
}

FeatureOptions FeatureStageOptions(const ReconstructOptions& options) {
  internal::StageContext context;
  context.options = &options;
  context.config = LoadConfig(options);
  context.config_file = options.config_file;
  FeatureOptions o = internal::FeaturesStageOptions(context);
  o.num_threads = 1;  // as the stage describes each image (its threads go across images)
  return o;
}

MatchingOptions MatchingStageOptions(const ReconstructOptions& options) {
  internal::StageContext context;
  context.options = &options;
  context.config = LoadConfig(options);
  context.config_file = options.config_file;
  return internal::MatchingStageOptions(context);
}

HullRunSummary MakeHull(const ReconstructOptions& options, const HullRunOptions& run) {
  internal::StageContext context;
  context.options = &options;
  context.config = LoadConfig(options);
  context.config_file = options.config_file;
  HullRunOptions o = run;
  o.carving.num_threads = options.num_threads;
  internal::OptionTable table("hull");
  internal::DeclareHullOptions(&table, &o);
  context.ReadOptions(table);
  context.CheckOptions(table, [&] { o.carving.Check(); });
  return RunHull(o);
}

std::vector<OptionInfo> DescribeStageOptions() {
  const ReconstructOptions defaults;
  const Pipeline pipeline = BuildPipeline(defaults);
  std::vector<OptionInfo> infos;
  for (const std::string& name : pipeline.StageNames()) {
    for (OptionInfo& i : pipeline.FindStage(name)->DescribeOptions()) infos.push_back(i);
  }
  return infos;
}

std::vector<OptionInfo> DescribeStageOptions(const std::string& stage) {
  const ReconstructOptions defaults;
  const Pipeline pipeline = BuildPipeline(defaults);
  const Stage* s = pipeline.FindStage(stage);
  if (!s) throw OptionError("stage", "no stage '" + stage + "'");
  return s->DescribeOptions();
}

std::string FormatOptionReference(const std::vector<OptionInfo>& options) {
  std::string s;
  std::string section;
  for (const OptionInfo& o : options) {
    if (o.section != section) {
      section = o.section;
      s += fmt::format("{}[{}]\n", s.empty() ? "" : "\n", section);
    }
    std::string help = o.help;
    if (!o.choices.empty()) {
      std::string list;
      for (const std::string& c : o.choices) list += (list.empty() ? "" : ", ") + c;
      if (help.find(list) == std::string::npos) help += " {" + list + "}";
    }
    s += fmt::format("  {:<28} {:<8} {:<14} {}\n", o.key, OptionTypeName(o.type), o.default_value,
                     help);
  }
  return s;
}

std::string FormatRunSummary(const std::vector<StageReport>& reports, double seconds) {
  std::string s = fmt::format("{:<10} {:<8} {:>8} {:>8}  {}\n", "stage", "status", "time [s]",
                              "mem [MB]", "counts / errors against ground truth");
  for (const StageReport& r : reports) {
    std::string details;
    for (const ResultValue& v : ResultValues(r.result)) {
      details += fmt::format("{}={} ", v.name, FormatResultValue(v));
    }
    if (r.status != StageStatus::kRan) details = r.reason + (details.empty() ? "" : "; " + details);
    if (!r.warnings.empty()) details += fmt::format("({} warnings)", r.warnings.size());
    s += fmt::format("{:<10} {:<8} {:>8.2f} {:>8.0f}  {}\n", r.name, StageStatusName(r.status),
                     r.seconds, r.peak_memory_mb, details);
  }
  s += fmt::format("total {:.2f} s\n", seconds);
  return s;
}

}  // namespace mvr
