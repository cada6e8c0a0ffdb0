#include "mvr/pipeline/workspace.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"

namespace fs = std::filesystem;

namespace mvr {

std::vector<std::string> ListImageFiles(const std::string& dir,
                                        std::vector<std::string>* unreadable) {
  if (!fs::is_directory(dir)) throw InputError(dir, "not a folder of images");
  static const char* kExt[] = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"};
  std::vector<std::string> names;
  // One entry whose status cannot be read (a symlink loop, a dangling link, no permission) is
  // skipped and reported, never the end of the listing.
  std::error_code ec;
  fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
  if (ec) throw InputError(dir, "cannot list the folder: " + ec.message());
  for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) {
      if (unreadable) unreadable->push_back(dir + ": cannot list: " + ec.message());
      break;
    }
    const fs::directory_entry& e = *it;
    const std::string name = e.path().lexically_relative(dir).generic_string();
    std::error_code status_ec;
    const bool regular = e.is_regular_file(status_ec);
    if (status_ec) {
      if (unreadable) unreadable->push_back(name + ": " + status_ec.message());
      continue;
    }
    if (!regular) continue;
    const std::string ext = ToLower(e.path().extension().string());
    if (std::find(std::begin(kExt), std::end(kExt), ext) == std::end(kExt)) continue;
    names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  if (unreadable) std::sort(unreadable->begin(), unreadable->end());
  return names;
}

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

std::string Workspace::FeatureDebugPath(const std::string& image_name) const {
  return (fs::path(FeaturesDir()) / "debug" / (image_name + ".png")).string();
}

std::vector<std::string> Workspace::ListFeatureImages() const {
  const fs::path dir = FeaturesDir();
  std::vector<std::string> names;
  if (!fs::is_directory(dir)) return names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = e.path().lexically_relative(dir).generic_string();
    if (EndsWith(rel, ".feat")) names.push_back(rel.substr(0, rel.size() - 5));
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string Workspace::MatchDebugPath(const std::string& name1, const std::string& name2) const {
  auto flat = [](std::string s) {
    std::replace(s.begin(), s.end(), '/', '_');
    return s;
  };
  return (fs::path(MatchesDir()) / "debug" / (flat(name1) + "--" + flat(name2) + ".png")).string();
}

void Workspace::Create() const {
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) throw Error(root_ + ": cannot create workspace folder: " + ec.message());
}

}  // namespace mvr
