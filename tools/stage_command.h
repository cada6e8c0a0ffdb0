// The per-stage tools (features, match, map, stereo --workspace, hull --workspace) run the
// pipeline's own stage (RunStage): their
// flags are generated from the stage's option declarations, so they share the defaults, the
// spelling (--key-with-dashes for the config key key_with_dashes) and the checks of the config
// file's section.
#pragma once

#include <memory>
#include <string>

#include "command.h"
#include "mvr/pipeline/reconstruct.h"

namespace mvr::tools {

// Adds one flag per option of `stage`; after parsing, Finish copies the flags given
// into options->stage_options.
class StageFlags {
 public:
  StageFlags(CLI::App* sub, const std::string& stage);
  void Finish(ReconstructOptions* options) const;

 private:
  struct Flag {
    std::string key;
    CLI::Option* option = nullptr;
    std::shared_ptr<std::string> value;
  };
  std::string stage_;
  std::vector<Flag> flags_;
};

// --config, --threads, --seed, --force, and with `known_intrinsics` --camera-model and
// --camera-params.
void AddStageRunOptions(CLI::App* sub, ReconstructOptions* options, bool known_intrinsics);

// Runs the stage and reports it: 0 when it ran or was up to date, 1 when it failed or could not
// run (the reason on stderr).
int RunStageCommand(const ReconstructOptions& options, const std::string& stage);

}  // namespace mvr::tools
