// Internal: the stages of `mvrecon reconstruct` and the shared context they are built from.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "mvr/pipeline/reconstruct.h"
#include "mvr/pipeline/stage.h"

namespace mvr::internal {

// What every stage may read besides its own config section.
struct StageContext {
  const ReconstructOptions* options = nullptr;
  nlohmann::json config;    // the whole --config file (object; empty when none)
  std::string config_file;  // for error messages
  // The section for a stage (null when absent).
  const nlohmann::json& Section(const std::string& name) const;
};

std::unique_ptr<Stage> MakeRenderStage(const StageContext& context);
std::unique_ptr<Stage> MakeFeaturesStage(const StageContext& context);

// Hashes the names and bytes of the image files below dir (cache keys of stages reading images).
void HashImageFolder(const std::string& dir, Hasher* hasher);

}  // namespace mvr::internal
