#include "mvr/io/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mvr/core/error.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string TempNameFor(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  return path + ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
}

// Whether `s` ends in `tag` followed by one or more groups of digits joined by '-' (as many
// groups as given): ".tmp-" + "PID-N", ".tmp-" + "PID", ".old-" + "PID".
bool EndsWithNumbers(const std::string& s, const std::string& tag, int groups) {
  const size_t at = s.rfind(tag);
  if (at == std::string::npos) return false;
  size_t i = at + tag.size();
  for (int g = 0; g < groups; ++g) {
    const size_t begin = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9') ++i;
    if (i == begin) return false;
    if (g + 1 < groups) {
      if (i >= s.size() || s[i] != '-') return false;
      ++i;
    }
  }
  return i == s.size();
}

}  // namespace

bool IsStaleTemporaryName(const std::string& name, bool is_directory) {
  if (!is_directory) return EndsWithNumbers(name, ".tmp-", 2);
  return (!name.empty() && name[0] == '.' && EndsWithNumbers(name, ".tmp-", 1)) ||
         EndsWithNumbers(name, ".old-", 1);
}

std::vector<std::string> RemoveStaleTemporaries(const std::string& dir) {
  std::vector<std::string> removed;
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (auto it =
           fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const bool is_dir = it->is_directory(ec) && !it->is_symlink(ec);
    if (!is_dir && !it->is_regular_file(ec)) continue;
    if (IsStaleTemporaryName(it->path().filename().string(), is_dir)) {
      doomed.push_back(it->path());
      if (is_dir) it.disable_recursion_pending();
    }
  }
  for (const fs::path& p : doomed) {
    std::error_code rm;
    fs::remove_all(p, rm);
    if (!rm) removed.push_back(p.string());
  }
  return removed;
}

void WriteFileAtomic(const std::string& path, const std::function<void(std::ostream&)>& writer) {
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) {
    fs::create_directories(target.parent_path(), ec);
    if (ec) {
      throw WriteError(
          path, "cannot create folder " + target.parent_path().string() + ": " + ec.message());
    }
  }
  const std::string tmp = TempNameFor(path);
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out)
        throw WriteError(path, std::string("cannot open for writing: ") + std::strerror(errno));
      writer(out);
      out.flush();
      if (!out) throw WriteError(path, "write failed (disk full?)");
    }
    fs::rename(tmp, target, ec);
    if (ec) throw WriteError(path, "cannot rename temporary file into place: " + ec.message());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

void WriteStringAtomic(const std::string& path, const std::string& content) {
  WriteFileAtomic(path, [&](std::ostream& out) { out.write(content.data(), content.size()); });
}

std::string ReadFileToString(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, "read error");
  return ss.str();
}

std::string TempDirFor(const std::string& dir) {
  fs::path p(dir);
  if (p.filename().empty()) p = p.parent_path();
  return (p.parent_path() / ("." + p.filename().string() + ".tmp-" + std::to_string(getpid())))
      .string();
}

void CommitDir(const std::string& temp_dir, const std::string& dir) {
  std::error_code ec;
  const std::string old = dir + ".old-" + std::to_string(getpid());
  if (fs::exists(dir)) {
    fs::rename(dir, old, ec);
    if (ec) throw WriteError(dir, "cannot move old folder aside: " + ec.message());
  }
  fs::rename(temp_dir, dir, ec);
  if (ec) throw WriteError(dir, "cannot rename temporary folder into place: " + ec.message());
  fs::remove_all(old, ec);
}

void MergeDirInto(const std::string& temp_dir, const std::string& dir) {
  const fs::path from(temp_dir), to(dir);
  std::error_code ec;
  fs::create_directories(to, ec);
  if (ec) throw WriteError(dir, "cannot create folder: " + ec.message());
  fs::recursive_directory_iterator it(from, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const fs::path target = to / it->path().lexically_relative(from);
    if (it->is_directory()) {
      fs::create_directories(target, ec);
      if (ec || !fs::is_directory(target)) {
        throw WriteError(target.string(),
                         "cannot create folder: " + (ec ? ec.message() : "a file is in the way"));
      }
    } else {
      fs::rename(it->path(), target, ec);
      if (ec) throw WriteError(target.string(), "cannot move into place: " + ec.message());
    }
  }
  if (ec) throw WriteError(temp_dir, "cannot list: " + ec.message());
  fs::remove_all(from, ec);
}

}  // namespace mvr
