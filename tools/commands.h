// One Add function per subcommand, each defined in its own <name>_command.cpp.
#pragma once

#include "command.h"

namespace mvr::tools {

RunFn AddReconstruct(CLI::App* sub);
RunFn AddPlan(CLI::App* sub);
RunFn AddHelpConfig(CLI::App* sub);
RunFn AddColmapCompare(CLI::App* sub);
RunFn AddBench(CLI::App* sub);
RunFn AddStress(CLI::App* sub);
RunFn AddCompareModels(CLI::App* sub);
RunFn AddModelConvert(CLI::App* sub);
RunFn AddModelTransform(CLI::App* sub);
RunFn AddFeatures(CLI::App* sub);
RunFn AddEvalFeatures(CLI::App* sub);
RunFn AddRender(CLI::App* sub);
RunFn AddStereo(CLI::App* sub);
RunFn AddEvalStereo(CLI::App* sub);
RunFn AddHull(CLI::App* sub);
RunFn AddEvalHull(CLI::App* sub);
RunFn AddMatch(CLI::App* sub);
RunFn AddEvalMatches(CLI::App* sub);
RunFn AddMap(CLI::App* sub);
RunFn AddExport(CLI::App* sub);

}  // namespace mvr::tools
