#include "mvr/io/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <streambuf>
#include <vector>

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

// An output stream buffer over a file descriptor that keeps the errno of the first failed
// write(2) or close(2), so that a failed write says why (no space left on the device, a
// read-only file system, a file size limit) rather than guessing: std::ofstream loses errno.
class FdOutBuf : public std::streambuf {
 public:
  explicit FdOutBuf(int fd) : fd_(fd), buffer_(1 << 16) { ResetPut(); }
  ~FdOutBuf() override {
    if (fd_ >= 0) ::close(fd_);
  }
  // Writes what is buffered and closes the file; false (and error() set) if either failed.
  bool Close() {
    const bool drained = Drain();
    const int rc = ::close(fd_);
    if (rc != 0 && error_ == 0) error_ = errno;
    fd_ = -1;
    return drained && rc == 0;
  }
  int error() const { return error_; }

 protected:
  int_type overflow(int_type ch) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n <= 0) return 0;  // e.g. an empty vector's data(): nothing to copy (s may be null)
    if (n < epptr() - pptr()) {
      std::memcpy(pptr(), s, static_cast<size_t>(n));
      pbump(static_cast<int>(n));
      return n;
    }
    return Drain() && WriteAll(s, static_cast<size_t>(n)) ? n : 0;
  }
  int sync() override { return Drain() ? 0 : -1; }

 private:
  void ResetPut() { setp(buffer_.data(), buffer_.data() + buffer_.size()); }
  bool Drain() {
    const bool ok = WriteAll(pbase(), static_cast<size_t>(pptr() - pbase()));
    ResetPut();
    return ok;
  }
  bool WriteAll(const char* p, size_t n) {
    if (error_ != 0) return false;
    while (n > 0) {
      const ssize_t w = ::write(fd_, p, n);
      if (w < 0) {
        if (errno == EINTR) continue;
        error_ = errno;
        return false;
      }
      p += w;
      n -= static_cast<size_t>(w);
    }
    return true;
  }

  int fd_;
  std::vector<char> buffer_;
  int error_ = 0;
};

}  // namespace

bool IsStaleTemporaryName(const std::string& name, bool is_directory) {
  if (!is_directory) return EndsWithNumbers(name, ".tmp-", 2);
  // .NAME.tmp-PID (TempDirFor) and .NAME.tmp-PID-N (a render's folder, RenderScene).
  return (!name.empty() && name[0] == '.' &&
          (EndsWithNumbers(name, ".tmp-", 1) || EndsWithNumbers(name, ".tmp-", 2))) ||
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
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw WriteError(path, std::string("cannot create: ") + std::strerror(errno));
  try {
    {
      FdOutBuf buf(fd);
      std::ostream out(&buf);
      writer(out);
      out.flush();
      const bool closed = buf.Close();
      if (!out || !closed) {
        const int err = buf.error();
        throw WriteError(path, err != 0 ? std::string("cannot write: ") + std::strerror(err)
                                        : std::string("the writer's stream failed"));
      }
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

void WriteDirMerged(const std::string& dir,
                    const std::function<void(const std::string& temp_dir)>& writer) {
  const std::string temp = TempDirFor(dir);
  std::error_code ec;
  fs::remove_all(temp, ec);
  fs::create_directories(temp, ec);
  if (ec) throw WriteError(dir, "cannot create the temporary folder " + temp + ": " + ec.message());
  try {
    writer(temp);
  } catch (const WriteError& e) {
    fs::remove_all(temp, ec);
    // The place the file was meant for, not the temporary folder that is gone now.
    const fs::path rel = fs::path(e.path()).lexically_relative(temp);
    if (rel.empty() || *rel.begin() == "..") throw;
    throw WriteError((fs::path(dir) / rel).string(), e.reason());
  } catch (...) {
    fs::remove_all(temp, ec);
    throw;
  }
  MergeDirInto(temp, dir);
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
