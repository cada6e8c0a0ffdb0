#include "mvr/pipeline/workspace.h"

#include <filesystem>

#include "mvr/core/error.h"

namespace fs = std::filesystem;

namespace mvr {

Workspace::Workspace(std::string root) : root_(std::move(root)) {}

std::string Workspace::Path(const std::string& relative) const {
  return (fs::path(root_) / relative).string();
}

std::string Workspace::FeaturePath(const std::string& image_name) const {
  return (fs::path(FeaturesDir()) / (image_name + ".feat")).string();
}

void Workspace::Create() const {
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) throw Error(root_ + ": cannot create workspace folder: " + ec.message());
}

}  // namespace mvr
