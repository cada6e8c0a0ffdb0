#include "stage_command.h"

#include <cstdio>

#include "mvr/core/logging.h"
#include "mvr/pipeline/stage_options.h"

namespace mvr::tools {

StageFlags::StageFlags(CLI::App* sub, const std::string& stage) : stage_(stage) {
  for (const OptionInfo& info : DescribeStageOptions(stage)) {
    Flag f;
    f.key = info.key;
    f.value = std::make_shared<std::string>();
    // Shown as in the config file, without the quotes of a JSON string.
    std::string shown = info.default_value;
    if (info.type == OptionType::kString) shown = shown.substr(1, shown.size() - 2);
    const std::string help = info.help + " [" + stage + "." + info.key + "]";
    if (info.type == OptionType::kBool) {
      // --flag alone is true; --flag=false turns a default of true off.
      f.option = sub->add_flag(FlagName(info.key), *f.value, help + " (=true|false)");
    } else {
      f.option = sub->add_option(FlagName(info.key), *f.value, help);
    }
    f.option->default_str(shown);
    if (info.type == OptionType::kInt) f.option->type_name("INT");
    if (info.type == OptionType::kUnsigned) f.option->type_name("UINT");
    if (info.type == OptionType::kDouble) f.option->type_name("FLOAT");
    if (!info.choices.empty()) f.option->check(CLI::IsMember(info.choices));
    flags_.push_back(std::move(f));
  }
}

void StageFlags::Finish(ReconstructOptions* options) const {
  for (const Flag& f : flags_) {
    if (f.option->count() > 0) options->stage_options[stage_][f.key] = *f.value;
  }
}

void AddStageRunOptions(CLI::App* sub, ReconstructOptions* o, bool known_intrinsics) {
  sub->add_option("--config", o->config_file,
                  "JSON file of per-stage options, as for reconstruct (flags override it)");
  sub->add_option("--threads", o->num_threads, "Threads (<= 0: all)");
  sub->add_option("--seed", o->seed, "Seed of every random choice")->check(Uint64Text());
  sub->add_flag("--force", o->pipeline.force,
                "Run the stage even if its output is up to date; and accept a non-empty folder "
                "that mvrecon did not make as the workspace (its files are left alone)");
  if (known_intrinsics) {
    sub->add_option("--camera-model", o->camera_model,
                    "Known intrinsics: COLMAP camera model, e.g. SIMPLE_RADIAL (with "
                    "--camera-params)");
    sub->add_option("--camera-params", o->camera_params,
                    "Known intrinsics in COLMAP's parameter order, comma-separated");
  }
}

int RunStageCommand(const ReconstructOptions& options, const std::string& stage) {
  const StageReport r = RunStage(options, stage);
  // The stage's row of reconstruct's summary: its counts and errors against ground truth.
  WriteOutput("-", FormatRunSummary({r}, r.seconds));
  switch (r.status) {
    case StageStatus::kRan:
      LogInfo("{}: ran in {:.2f} s", stage, r.seconds);
      return kExitOk;
    case StageStatus::kCached:
      LogInfo("{}: up to date, nothing to do (--force runs it again)", stage);
      return kExitOk;
    case StageStatus::kFailed:
      std::fprintf(stderr, "error: %s failed: %s\n", stage.c_str(), r.reason.c_str());
      return kExitFailed;
    case StageStatus::kSkipped:
    case StageStatus::kKept:
      break;
  }
  std::fprintf(stderr, "error: %s not run: %s\n", stage.c_str(), r.reason.c_str());
  return kExitFailed;
}

}  // namespace mvr::tools
