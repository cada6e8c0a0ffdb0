// reconstruct, plan.
#include <filesystem>
#include <memory>

#include "commands.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"
#include "mvr/pipeline/bench.h"
#include "mvr/pipeline/colmap_compare.h"
#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/stage_options.h"
#include "mvr/pipeline/stress.h"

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
  sub->add_option("--seed", o->seed, "Seed of every random choice")->check(Uint64Text());
  sub->add_option("--only", o->pipeline.only, "Run only these stages (comma-separated)")
      ->delimiter(',');
  sub->add_option("--from", o->pipeline.from, "Run this stage and all later ones");
  sub->add_option("--skip", o->pipeline.skip,
                  "Never run these stages nor those that need them (comma-separated)")
      ->delimiter(',');
  sub->add_flag("--force", o->pipeline.force,
                "Run every needed stage, even if up to date; and accept as --out a non-empty "
                "folder that mvrecon did not make (its files are left alone)");
}

}  // namespace

RunFn AddReconstruct(CLI::App* sub) {
  auto o = std::make_shared<ReconstructOptions>();
  AddCommonOptions(sub, o.get());
  return [o] {
    o->communicator = &World();
    const ReconstructResult r = Reconstruct(*o);
    // Every rank exits with rank 0's verdict; only rank 0 prints the table.
    if (World().is_root()) WriteOutput("-", FormatRunSummary(r.reports, r.seconds));
    return r.failed ? kExitFailed : kExitOk;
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

RunFn AddHelpConfig(CLI::App* sub) {
  auto stage = std::make_shared<std::string>();
  sub->add_option("--stage", *stage, "Only this stage's section");
  return [stage] {
    WriteOutput("-", FormatOptionReference(stage->empty() ? DescribeStageOptions()
                                                          : DescribeStageOptions(*stage)));
    return kExitOk;
  };
}

RunFn AddColmapCompare(CLI::App* sub) {
  auto o = std::make_shared<ColmapCompareOptions>();
  ReconstructOptions* r = &o->reconstruct;
  sub->add_option("INPUT", r->input,
                  "A scene of datasets-synthetic/ (name or .json file) or a folder of images")
      ->required();
  sub->add_option("--out", o->out_dir, "Output folder (mvrecon/, colmap/, comparison.md/.json)")
      ->required();
  sub->add_option("--config", r->config_file, "JSON file with per-stage options (mvrecon side)");
  sub->add_option("--camera-model", r->camera_model, "COLMAP camera model, e.g. SIMPLE_RADIAL");
  sub->add_option("--camera-params", r->camera_params,
                  "Intrinsics in COLMAP's order, comma-separated (both sides)");
  sub->add_option("--threads", r->num_threads, "Threads of both sides (<= 0: all)");
  sub->add_option("--seed", r->seed, "Seed of every random choice (mvrecon side)")
      ->check(Uint64Text());
  sub->add_option("--colmap", o->colmap_path, "The COLMAP executable")->capture_default_str();
  sub->add_option("--exhaustive-max-images", o->exhaustive_max_images,
                  "COLMAP: exhaustive matching up to this many images, sequential beyond")
      ->capture_default_str();
  return [o] {
    o->reconstruct.workspace = o->out_dir + "/mvrecon";
    const ColmapComparison c = CompareWithColmap(*o);
    WriteOutput("-", FormatColmapComparison(c));
    LogInfo("wrote {} and {}", c.markdown_path, c.json_path);
    return c.ours.success && c.colmap.success ? kExitOk : kExitFailed;
  };
}

RunFn AddBench(CLI::App* sub) {
  auto o = std::make_shared<BenchOptions>();
  sub->add_option("--scenes", o->scenes, "Scenes of datasets-synthetic/ (comma-separated)")
      ->delimiter(',')
      ->capture_default_str();
  sub->add_option("--datasets", o->datasets,
                  "Real-photo mode: dataset folders DIR/images + DIR/gt (comma-separated); "
                  "mvrecon against COLMAP 4.2 (incremental, global) and 3.8, one table each")
      ->delimiter(',');
  sub->add_flag("--unknown-intrinsics", o->unknown_intrinsics,
                "With --datasets: no side gets the intrinsics of gt/cameras.txt");
  sub->add_flag("--ablation", o->ablation,
                "With --datasets: also swap stages with COLMAP 4.2 (mvrecon's features or "
                "matches into COLMAP, COLMAP's into mvrecon) to see where the error enters");
  sub->add_flag("--scaling", o->scaling,
                "Cost curves: the street family (datasets-synthetic/street.json) at each of "
                "--scaling-views, ordered and unordered; time and peak memory per stage, log-log "
                "charts with fitted exponents");
  sub->add_option("--scaling-views", o->scaling_views, "With --scaling: the sizes (views)")
      ->delimiter(',')
      ->capture_default_str();
  sub->add_flag("!--scaling-ordered-only", o->scaling_unordered,
                "With --scaling: leave the unordered (shuffled-name) members out");
  sub->add_option("--scaling-colmap42-max-views", o->scaling_colmap42_max_views,
                  "With --scaling: also COLMAP 4.2 incremental (exhaustive matching) on the "
                  "ordered sizes up to this many views (0: none)")
      ->capture_default_str();
  sub->add_option("--colmap42-python", o->colmap42_python,
                  "Python of the COLMAP 4.2 venv (default: scripts/setup-colmap42.sh --check)");
  sub->add_option("--out", o->out_dir, "Output folder (bench.json, bench.md, bench.html)")
      ->required();
  sub->add_flag("!--no-colmap", o->colmap, "Leave COLMAP 3.8 out");
  sub->add_option("--colmap", o->colmap_path, "The COLMAP 3.8 executable")->capture_default_str();
  sub->add_flag("--quick", o->quick, "Fewer settings (a smoke run of the benchmark)");
  sub->add_option("--threads", o->num_threads, "Threads (<= 0: all)");
  sub->add_option("--seed", o->seed, "Seed of the renders and of every random choice")
      ->check(Uint64Text());
  return [o] {
    if (o->scaling) {
      // Each size in a child process of this very binary (a fresh heap for its peak memory).
      std::error_code ec;
      const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
      if (!ec) o->mvrecon_path = self.string();
    }
    const BenchResult r = RunBench(*o);
    if (!o->datasets.empty() || o->scaling) {
      WriteOutput("-", ReadFileToString(r.markdown_path));
      LogInfo("wrote {} and {}{}", r.json_path, r.markdown_path,
              r.html_path.empty() ? "" : " and " + r.html_path);
      return kExitOk;
    }
    WriteOutput("-", FormatBenchTable(r.rows));
    LogInfo("wrote {}, {} and {}", r.json_path, r.markdown_path, r.html_path);
    return kExitOk;
  };
}

RunFn AddStress(CLI::App* sub) {
  auto o = std::make_shared<StressOptions>();
  auto json_out = std::make_shared<std::string>();
  sub->add_option("--trials", o->trials, "Trials per cell")->capture_default_str();
  sub->add_flag("--quick", o->quick, "Fewer cells");
  sub->add_option("--seed", o->seed, "Seed of every random choice")->check(Uint64Text());
  sub->add_option("--threads", o->num_threads, "Threads (<= 0: all)");
  sub->add_option("--json-out", *json_out, "Also write the cells as JSON here");
  return [o, json_out] {
    const StressReport r = RunStress(*o);
    WriteOutput("-", FormatStressReport(r));
    if (!json_out->empty()) WriteOutput(*json_out, StressReportToJson(r));
    return r.total_non_finite == 0 ? kExitOk : kExitFailed;
  };
}

}  // namespace mvr::tools
