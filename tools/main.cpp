// mvrecon: one binary, one subcommand per stage or tool (see `mvrecon --help`).
#include <cstdio>
#include <iostream>
#include <vector>

#include "command.h"
#include "commands.h"
#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/dist/communicator.h"
#include "mvr/io/atomic_file.h"
#include "mvr/pipeline/workspace.h"

namespace mvr::tools {

void WriteOutput(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::cout << text << std::flush;
  } else {
    WriteStringAtomic(path, text);
  }
}

namespace {
const Communicator* g_world = nullptr;
}  // namespace

const Communicator& World() {
  static const Communicator single;
  return g_world ? *g_world : single;
}

namespace {

const CommandEntry kCommands[] = {
    {"reconstruct", "Run the whole pipeline on a scene or a folder of images", AddReconstruct},
    {"plan", "Print the stages reconstruct would run, skip or reuse, and why", AddPlan},
    {"help-config",
     "Print every stage option: config section and key, type, default, help (flags: --key-name)",
     AddHelpConfig},
    {"colmap-compare", "Run mvrecon and COLMAP 3.8 on the same images, score both, side by side",
     AddColmapCompare},
    {"bench", "Time against error over the scene suite, with OpenCV and COLMAP in the same run",
     AddBench},
    {"stress", "Numerical stability sweeps: noise, outliers, degenerate pairs, scale, focal length",
     AddStress},
    {"compare-models", "Score an estimated COLMAP model against ground truth", AddCompareModels},
    {"model-convert", "Convert a COLMAP model between text and binary", AddModelConvert},
    {"model-transform", "Move a model by a known Sim(3) and perturb its poses", AddModelTransform},
    {"features", "The features stage of reconstruct on a folder of images", AddFeatures},
    {"eval-features", "Score feature backends side by side on a rendered dataset", AddEvalFeatures},
    {"render", "Render a synthetic scene with complete ground truth", AddRender},
    {"stereo",
     "Dense disparity, depth and points of a rectified pair, or the stereo stage of reconstruct "
     "on a workspace",
     AddStereo},
    {"eval-stereo", "Score SGM and the OpenCV stereo matchers against true disparity",
     AddEvalStereo},
    {"hull",
     "Visual hull from silhouettes (octree carving, watertight mesh), or the hull stage of "
     "reconstruct on a workspace",
     AddHull},
    {"eval-hull", "Score a hull mesh against the true mesh: IoU, Chamfer, containment",
     AddEvalHull},
    {"match", "The matching stage of reconstruct on a workspace (match and verify pairs)",
     AddMatch},
    {"eval-matches", "Score a workspace's matches (and COLMAP's) against ground truth",
     AddEvalMatches},
    {"map", "The sparse stage of reconstruct: features + matches -> sparse models (sparse/)",
     AddMap},
    {"export",
     "A workspace's results for other tools: nerfstudio, undistorted (Gaussian splatting), "
     "colmap-db",
     AddExport},
};

}  // namespace
}  // namespace mvr::tools

int main(int argc, char** argv) {
  using namespace mvr::tools;
  // MPI only when launched by mpirun or srun (one process otherwise, as without MPI).
  mvr::MpiSession mpi(&argc, &argv);
  g_world = &mpi.world();
  if (!mvr::BuiltWithMpi() && mvr::LauncherWorldSize() > 1) {
    // N copies of the one-process program would run the same work N times into one workspace.
    if (mvr::LauncherRank() == 0) {
      std::fprintf(stderr,
                   "Error: this mvrecon was built without MPI (MVR_WITH_MPI=OFF) and started as "
                   "%d processes by an MPI launcher: run it without mpirun/srun, or build it with "
                   "MPI (libopenmpi-dev, scripts/setup.sh)\n",
                   mvr::LauncherWorldSize());
    }
    return kExitUsage;
  }
  CLI::App app{"mvrecon - multi-view 3D reconstruction: features, matching, SfM, stereo, hulls"};
  app.require_subcommand(1);
  app.fallthrough();
  int verbose = 0;
  bool quiet = false;
  app.add_flag("-v,--verbose", verbose, "More log output (-v debug)");
  app.add_flag("-q,--quiet", quiet, "Errors only, no progress display");
  std::string isa;
  app.add_option("--isa", isa,
                 "Widest SIMD kernel path to use: scalar, avx2 or avx512 (default: the widest "
                 "the CPU runs; the environment variable MVR_ISA does the same)")
      ->check(CLI::IsMember({"scalar", "avx2", "avx512"}));

  std::vector<std::pair<CLI::App*, RunFn>> commands;
  for (const CommandEntry& entry : kCommands) {
    CLI::App* sub = app.add_subcommand(entry.name, entry.summary);
    commands.emplace_back(sub, entry.add(sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  mvr::SetLogLevel(quiet         ? mvr::LogLevel::kError
                   : verbose > 0 ? mvr::LogLevel::kDebug
                                 : mvr::LogLevel::kInfo);
  if (!isa.empty()) {
    mvr::Isa cap = mvr::Isa::kAvx512;
    mvr::IsaFromName(isa, &cap);
    mvr::SetIsaCap(cap);
  }
  if (World().distributed()) {
    // The other ranks log their own lines, marked; only rank 0 draws progress.
    mvr::SetLogPrefix("rank " + std::to_string(World().rank()) + ": ");
    if (!World().is_root()) mvr::SetProgressEnabled(false);
  }
  mvr::LogDebug("{}", mvr::CpuIsaSummary());
  try {
    const bool reconstruct = app.got_subcommand("reconstruct");
    if (World().distributed() && !reconstruct) {
      throw mvr::OptionError("mpirun",
                             "only reconstruct runs on several MPI ranks; run this command as "
                             "one process");
    }
    for (auto& [sub, run] : commands) {
      if (sub->parsed()) return run();
    }
  } catch (const mvr::OptionError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitUsage;
  } catch (const mvr::WorkspaceBusyError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitUsage;
  } catch (const mvr::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitFailed;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitFailed;
  }
  return kExitUsage;
}
