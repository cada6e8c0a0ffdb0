// reconstruct, plan.
#include <memory>

#include "commands.h"
#include "mvr/core/string_util.h"
#include "mvr/pipeline/reconstruct.h"

namespace mvr::tools {
namespace {

void AddCommonOptions(CLI::App* sub, ReconstructOptions* o) {
  sub->add_option("INPUT", o->input,
                  "A scene of datasets-synthetic/ (name or .json file) or a folder of images")
      ->required();
  sub->add_option("--out", o->workspace, "Workspace folder")->required();
  sub->add_option("--config", o->config_file, "JSON file with per-stage options");
  sub->add_option("--camera-model", o->camera_model, "COLMAP camera model, e.g. SIMPLE_RADIAL");
  sub->add_option("--camera-params", o->camera_params,
                  "Intrinsics in COLMAP's order, comma-separated");
  sub->add_option("--masks", o->masks_dir, "Masks folder (masks/NAME or masks/NAME.png)");
  sub->add_option("--threads", o->num_threads, "Threads (<= 0: all)");
  sub->add_option("--seed", o->seed, "Seed of every random choice");
  sub->add_option("--only", o->pipeline.only, "Run only these stages (comma-separated)")
      ->delimiter(',');
  sub->add_option("--from", o->pipeline.from, "Run this stage and all later ones");
  sub->add_flag("--force", o->pipeline.force, "Run every needed stage, even if up to date");
}

}  // namespace

RunFn AddReconstruct(CLI::App* sub) {
  auto o = std::make_shared<ReconstructOptions>();
  AddCommonOptions(sub, o.get());
  return [o] {
    const ReconstructResult r = Reconstruct(*o);
    WriteOutput("-", FormatRunSummary(r.reports, r.seconds));
    for (const StageReport& s : r.reports) {
      if (s.status == "failed") return kExitFailed;
    }
    return kExitOk;
  };
}

RunFn AddPlan(CLI::App* sub) {
  auto o = std::make_shared<ReconstructOptions>();
  AddCommonOptions(sub, o.get());
  return [o] {
    WriteOutput("-", FormatPlan(PlanReconstruction(*o)));
    return kExitOk;
  };
}

}  // namespace mvr::tools
