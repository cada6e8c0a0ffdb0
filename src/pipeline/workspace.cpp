#include "mvr/pipeline/workspace.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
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

std::string Workspace::DebugPictureInfoPath(const std::string& picture_path) {
  return fs::path(picture_path).replace_extension(".json").string();
}

void Workspace::Create() const {
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) throw Error(root_ + ": cannot create workspace folder: " + ec.message());
}

namespace {

constexpr const char* kLockName = ".mvrecon.lock";
constexpr const char* kMarkerName = ".mvrecon";

std::string HostName() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) return "?";
  return host;
}

std::string UtcNow() {
  char when[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return when;
}

std::string ReadAll(int fd) {
  std::string text;
  char buf[4096];
  for (off_t at = 0;;) {
    const ssize_t n = pread(fd, buf, sizeof(buf), at);
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
    at += n;
  }
  return text;
}

// "pid 123 on host h since T" from the lock file's text (what is known of it).
std::string DescribeHolder(const std::string& text) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    return fmt::format("pid {} on host {} since {}", j.value("pid", int64_t{0}),
                       j.value("host", std::string("?")), j.value("since", std::string("?")));
  } catch (const std::exception&) {
    return "";
  }
}

}  // namespace

WorkspaceLock::WorkspaceLock(const std::string& root)
    : path_((fs::path(root) / kLockName).string()) {
  // A releasing holder removes the file while it still holds it: a lock won on a file that is
  // no longer at path_ is worthless, so try again on the new one.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw WriteError(path_, std::string("cannot create the lock: ") + strerror(errno));
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string holder = DescribeHolder(ReadAll(fd));
      close(fd);
      if (err != EWOULDBLOCK) throw Error(path_ + ": cannot lock: " + strerror(err));
      throw WorkspaceBusyError(
          fmt::format("workspace {} is in use by another mvrecon run ({}; lock {}): wait for it "
                      "to finish, or give another --out",
                      root, holder.empty() ? "it is starting" : holder, path_));
    }
    struct stat held, named;
    if (fstat(fd, &held) != 0 || stat(path_.c_str(), &named) != 0 || held.st_ino != named.st_ino ||
        held.st_dev != named.st_dev) {
      close(fd);
      continue;
    }
    const std::string old = ReadAll(fd);
    if (!old.empty()) taken_over_ = DescribeHolder(old);
    if (!old.empty() && taken_over_.empty()) taken_over_ = "an unreadable lock file";
    const nlohmann::json me = {
        {"pid", static_cast<int64_t>(getpid())}, {"host", HostName()}, {"since", UtcNow()}};
    const std::string text = me.dump() + "\n";
    if (ftruncate(fd, 0) != 0 ||
        pwrite(fd, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
      const int err = errno;
      close(fd);
      throw WriteError(path_, std::string("cannot write the lock: ") + strerror(err));
    }
    fd_ = fd;
    if (!taken_over_.empty()) {
      LogWarning("workspace {}: taking over the lock of {}, which is no longer running", root,
                 taken_over_);
    }
    return;
  }
  throw WorkspaceBusyError("workspace " + root + ": its lock " + path_ +
                           " keeps changing hands; try again");
}

WorkspaceLock::~WorkspaceLock() {
  if (fd_ < 0) return;
  unlink(path_.c_str());
  close(fd_);
}

namespace {

// Places that are never a workspace, whatever --force says: the file system's root, the home
// folder and the top-level system folders.
void CheckWorkspacePlace(const std::string& root) {
  std::error_code ec;
  const fs::path place = fs::weakly_canonical(fs::absolute(root, ec), ec);
  auto refuse = [&](const std::string& what) {
    throw OptionError(
        "out", root + " is " + what + ", not a place for a workspace: give a new folder for it");
  };
  if (place == place.root_path()) refuse("the root of the file system");
  if (const char* home = std::getenv("HOME"); home && *home) {
    if (place == fs::weakly_canonical(home, ec)) refuse("your home folder");
  }
  static const char* kSystem[] = {"bin",   "boot", "dev", "etc",  "home", "lib", "lib64",
                                  "media", "mnt",  "opt", "proc", "root", "run", "sbin",
                                  "srv",   "sys",  "tmp", "usr",  "var"};
  if (place.parent_path() == place.root_path()) {
    for (const char* name : kSystem) {
      if (place.filename() == name) refuse("a system folder");
    }
  }
  if (fs::exists(place, ec) && !fs::is_directory(place, ec)) refuse("a file");
}

// The files an older mvrecon (before the marker) left in a workspace it made.
bool LooksLikeOlderWorkspace(const fs::path& root) {
  std::error_code ec;
  if (fs::exists(root / "input.json", ec) || fs::exists(root / "report.json", ec)) return true;
  for (const auto& e : fs::directory_iterator(root, ec)) {
    if (e.is_directory(ec) && fs::exists(e.path() / "stamp.json", ec)) return true;
  }
  return false;
}

}  // namespace

std::unique_ptr<WorkspaceLock> ClaimWorkspace(const std::string& root, bool allow_foreign) {
  CheckWorkspacePlace(root);
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec || !fs::is_directory(root)) {
    throw WriteError(root, "cannot create the workspace folder: " +
                               (ec ? ec.message() : std::string("a file is in the way")));
  }
  auto lock = std::make_unique<WorkspaceLock>(root);
  const fs::path dir(root);
  if (fs::exists(dir / kMarkerName, ec)) {
    // Holding the lock, no other run writes here: temporaries are what a killed run left. Not in
    // a folder mvrecon adopted (--force), where a user's file might have such a name.
    bool adopted = false;
    try {
      adopted = nlohmann::json::parse(ReadFileToString((dir / kMarkerName).string()))
                    .value("adopted", false);
    } catch (const std::exception&) {
      adopted = true;  // unreadable: leave everything alone
    }
    if (!adopted) {
      const std::vector<std::string> stale = RemoveStaleTemporaries(root);
      if (!stale.empty()) {
        LogWarning("workspace {}: removed {} temporary file(s) of an interrupted run (e.g. {})",
                   root, stale.size(), fs::relative(stale.front(), root, ec).string());
      }
    }
    return lock;
  }
  bool empty = true;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().filename() != kLockName) empty = false;
  }
  nlohmann::json marker = {{"made_by", "mvrecon"}, {"created", UtcNow()}};
  if (!empty && !LooksLikeOlderWorkspace(dir)) {
    if (!allow_foreign) {
      throw OptionError(
          "out", fmt::format("{} is a folder with files that mvrecon did not make (it has no {} "
                             "marker): give an empty or new folder, or --force to use it anyway "
                             "(mvrecon never removes files it did not write)",
                             root, kMarkerName));
    }
    LogWarning(
        "workspace {}: taking a folder that mvrecon did not make as the workspace; its own "
        "files are left alone",
        root);
    marker["adopted"] = true;
  }
  WriteStringAtomic((dir / kMarkerName).string(), marker.dump(2) + "\n");
  return lock;
}

}  // namespace mvr
