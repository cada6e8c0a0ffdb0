#include "mvr/pipeline/workspace.h"

#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"

namespace fs = std::filesystem;

namespace mvr {

const char* InputKindName(InputKind kind) {
  switch (kind) {
    case InputKind::kScene:
      return "scene";
    case InputKind::kFolder:
      return "folder";
    case InputKind::kWorkspace:
      return "workspace";
  }
  return "?";
}

bool InputKindFromName(const std::string& name, InputKind* kind) {
  for (InputKind k : {InputKind::kScene, InputKind::kFolder, InputKind::kWorkspace}) {
    if (name == InputKindName(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

WorkspaceInput WorkspaceInput::Below(const std::string& dir) {
  WorkspaceInput in;
  const fs::path d(dir);
  in.images_dir = (d / "images").string();
  in.masks_dir = (d / "masks").string();
  in.gt_dir = (d / "gt").string();
  in.manifest_path = (d / "manifest.json").string();
  in.stereo_pairs_path = (d / "stereo_pairs.txt").string();
  return in;
}

Workspace::Workspace(std::string root)
    : root_(std::move(root)), input_(WorkspaceInput::Below(root_)) {}

Workspace::Workspace(std::string root, WorkspaceInput input)
    : root_(std::move(root)), input_(std::move(input)) {}

Workspace Workspace::Open(const std::string& root) {
  const std::string path = (fs::path(root) / "input.json").string();
  if (!fs::exists(path)) return Workspace(root);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFileToString(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, "", std::string("malformed JSON: ") + e.what());
  }
  WorkspaceInput in;
  auto get = [&](const char* field, std::string* out) {
    if (!j.contains(field) || !j[field].is_string()) {
      throw InputError(path, 0, field, "missing or not a string");
    }
    *out = j[field].get<std::string>();
  };
  std::string kind;
  get("kind", &kind);
  if (!InputKindFromName(kind, &in.kind)) {
    throw InputError(path, 0, "kind", "expected scene, folder or workspace, got \"" + kind + "\"");
  }
  get("source", &in.source);
  get("images_dir", &in.images_dir);
  get("masks_dir", &in.masks_dir);
  get("gt_dir", &in.gt_dir);
  get("manifest_path", &in.manifest_path);
  get("stereo_pairs_path", &in.stereo_pairs_path);
  return Workspace(root, in);
}

void Workspace::SaveInput() const {
  const nlohmann::json j = {{"kind", InputKindName(input_.kind)},
                            {"source", input_.source},
                            {"images_dir", input_.images_dir},
                            {"masks_dir", input_.masks_dir},
                            {"gt_dir", input_.gt_dir},
                            {"manifest_path", input_.manifest_path},
                            {"stereo_pairs_path", input_.stereo_pairs_path}};
  WriteStringAtomic(Path("input.json"), j.dump(2) + "\n");
}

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
