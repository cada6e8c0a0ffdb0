// map: the pipeline's sparse stage (incremental SfM) on a workspace: features + matches ->
// sparse models (sparse/).
#include <memory>

#include "commands.h"
#include "stage_command.h"

namespace mvr::tools {

RunFn AddMap(CLI::App* sub) {
  auto o = std::make_shared<ReconstructOptions>();
  sub->add_option("--workspace", o->workspace,
                  "Workspace with features/ and matches/matches.bin; writes sparse/ (its input is "
                  "the one recorded in WS/input.json, else the folders below WS)")
      ->required();
  AddStageRunOptions(sub, o.get(), /*known_intrinsics=*/true);
  auto flags = std::make_shared<StageFlags>(sub, "sparse");
  return [o, flags] {
    flags->Finish(o.get());
    o->named_workspace = true;
    return RunStageCommand(*o, "sparse");
  };
}

}  // namespace mvr::tools
