#include "mvr/pipeline/stage.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "stage_results_json.h"

namespace mvr {

const char* StageStatusName(StageStatus status) {
  switch (status) {
    case StageStatus::kRan:
      return "ran";
    case StageStatus::kCached:
      return "cached";
    case StageStatus::kSkipped:
      return "skipped";
    case StageStatus::kKept:
      return "kept";
    case StageStatus::kFailed:
      return "failed";
  }
  return "?";
}

namespace {

namespace fs = std::filesystem;

std::string Hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string StampPath(const std::string& output_dir) {
  return (fs::path(output_dir) / "stamp.json").string();
}

nlohmann::json OutputsToJson(const std::vector<StageOutputRecord>& outputs) {
  nlohmann::json a = nlohmann::json::array();
  for (const StageOutputRecord& o : outputs) {
    a.push_back({{"path", o.path}, {"size", o.size}, {"hash", Hex(o.hash)}});
  }
  return a;
}

// The stamp as JSON, one output record per line (readable, and short for thousands of files).
std::string StampText(nlohmann::json head, const std::vector<StageOutputRecord>& outputs) {
  std::string text = "{\n";
  for (auto it = head.begin(); it != head.end(); ++it) {
    text += "  " + nlohmann::json(it.key()).dump() + ": " + it.value().dump() + ",\n";
  }
  text += "  \"outputs\": [";
  const nlohmann::json a = OutputsToJson(outputs);
  for (size_t i = 0; i < a.size(); ++i) text += (i ? ",\n    " : "\n    ") + a[i].dump();
  text += outputs.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return text;
}

// A recorded path is one the stage can have written: relative, below its folder. The runner
// removes recorded files that a later run no longer makes, so an edited stamp naming
// "../../somewhere" or "/home/..." must not be taken as mvrecon's.
bool IsOutputPath(const std::string& path) {
  const fs::path p(path);
  if (path.empty() || p.is_absolute() || p.has_root_name()) return false;
  for (const fs::path& part : p) {
    if (part == ".." || part == ".") return false;
  }
  return true;
}

// Throws nlohmann::json exceptions or std::invalid_argument for a malformed list.
std::vector<StageOutputRecord> OutputsFromJson(const nlohmann::json& a) {
  if (!a.is_array()) throw std::invalid_argument("outputs is not a list");
  std::vector<StageOutputRecord> outputs;
  for (const nlohmann::json& o : a) {
    StageOutputRecord r;
    r.path = o.at("path").get<std::string>();
    if (!IsOutputPath(r.path)) {
      throw std::invalid_argument("output path \"" + r.path + "\" is not below the stage's folder");
    }
    // get<uint64_t>() of a negative or fractional number would convert it, or be undefined.
    if (!o.at("size").is_number_unsigned()) throw std::invalid_argument("bad output size");
    r.size = o.at("size").get<uint64_t>();
    const std::string hash = o.at("hash").get<std::string>();
    size_t used = 0;
    r.hash = std::stoull(hash, &used, 16);
    if (used != hash.size()) throw std::invalid_argument("bad output record");
    outputs.push_back(r);
  }
  return outputs;
}

std::string Now() {
  char when[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return when;
}

int64_t MtimeNs(const struct stat& st) {
  return static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

// Temporary files of atomic writes ("NAME.tmp-PID-N"), folders moved aside ("NAME.old-PID"),
// the clock probe: never outputs.
bool IsScratchName(const std::string& name) {
  return name.find(".tmp-") != std::string::npos || name.find(".old-") != std::string::npos ||
         name.rfind(".mvrecon-clock-", 0) == 0;
}

}  // namespace

StageStamp ReadStageStampFile(const std::string& output_dir) {
  StageStamp stamp;
  const std::string path = StampPath(output_dir);
  std::error_code ec;
  if (!fs::exists(path, ec)) return stamp;
  try {
    const nlohmann::json j = nlohmann::json::parse(ReadFileToString(path));
    if (!j.is_object()) throw std::invalid_argument("not a JSON object");
    if (j.value("state", "") == "running") {
      stamp.state = StageStamp::State::kRunning;
      if (j.contains("started_ns") && !j.at("started_ns").is_number_integer()) {
        throw std::invalid_argument("started_ns is not an integer");
      }
      stamp.started_ns = j.value("started_ns", int64_t{0});
      if (j.contains("resume_key") && j.at("resume_key").is_string()) {
        stamp.running_key = j.at("resume_key");
      }
    } else {
      stamp.key = j.at("key").get<std::string>();
      if (stamp.key.empty()) throw std::invalid_argument("empty key");
      stamp.state = StageStamp::State::kFinished;
    }
    stamp.has_outputs = j.contains("outputs");
    if (stamp.has_outputs) stamp.outputs = OutputsFromJson(j.at("outputs"));
    // The result only describes the outputs: one that cannot be read is left out, the stamp
    // (and the outputs it vouches for) still holds.
    if (stamp.state == StageStamp::State::kFinished && j.contains("result")) {
      try {
        stamp.result = internal::StageResultFromJson(j.value("stage", ""), j.at("result"));
      } catch (const std::exception&) {
        stamp.result = std::monostate{};
      }
    }
  } catch (const std::exception& e) {
    // An unreadable stamp means "not done": the stage runs again.
    stamp = StageStamp();
    stamp.state = StageStamp::State::kUnreadable;
    stamp.problem = path + " is unreadable (" + e.what() + ")";
  }
  return stamp;
}

std::string ReadStageStamp(const std::string& output_dir) {
  const StageStamp stamp = ReadStageStampFile(output_dir);
  return stamp.state == StageStamp::State::kFinished ? stamp.key : "";
}

void WriteStageStamp(const std::string& output_dir, const std::string& stage,
                     const std::string& key, const std::vector<StageOutputRecord>& outputs,
                     const StageResult& result) {
  nlohmann::json head = {{"stage", stage}, {"key", key}, {"finished", Now()}};
  if (!std::holds_alternative<std::monostate>(result)) {
    nlohmann::json counts, errors;
    internal::StageResultToJson(result, &counts, &errors);
    head["result"] = {{"counts", counts}, {"errors", errors}};
  }
  WriteStringAtomic(StampPath(output_dir), StampText(head, outputs));
}

void WriteRunningStamp(const std::string& output_dir, const std::string& stage, int64_t started_ns,
                       const std::vector<StageOutputRecord>& outputs, const std::string& key) {
  nlohmann::json head = {
      {"stage", stage}, {"state", "running"}, {"started", Now()}, {"started_ns", started_ns}};
  // Not "key": that a stamp has one means finished (to older mvrecons, and to readers of it).
  if (!key.empty()) head["resume_key"] = key;
  WriteStringAtomic(StampPath(output_dir), StampText(head, outputs));
}

void TouchFile(const std::string& path) {
  if (::utimensat(AT_FDCWD, path.c_str(), nullptr, 0) != 0) {
    throw WriteError(path, std::string("cannot update its time: ") + std::strerror(errno));
  }
}

int64_t FileSystemNow(const std::string& dir) {
  const std::string probe =
      (fs::path(dir) / (".mvrecon-clock-" + std::to_string(::getpid()))).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(probe + ": cannot create: " + std::strerror(errno));
  struct stat st;
  const int rc = ::fstat(fd, &st);
  ::close(fd);
  ::unlink(probe.c_str());
  if (rc != 0) throw Error(probe + ": cannot stat: " + std::strerror(errno));
  return MtimeNs(st);
}

std::vector<StageOutputRecord> RecordStageOutputs(const std::string& output_dir, int64_t since_ns) {
  std::vector<StageOutputRecord> outputs;
  const fs::path root(output_dir);
  std::error_code ec;
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    const std::string name = p.filename().string();
    if (IsScratchName(name)) {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    struct stat st;
    if (::lstat(p.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    const std::string rel = p.lexically_relative(root).generic_string();
    if (rel == "stamp.json" || MtimeNs(st) < since_ns) continue;
    const FileDigest d = DigestFile(p.string());
    outputs.push_back({rel, d.size, d.hash});
  }
  if (ec) throw Error(output_dir + ": cannot list the stage's outputs: " + ec.message());
  std::sort(outputs.begin(), outputs.end(),
            [](const StageOutputRecord& a, const StageOutputRecord& b) { return a.path < b.path; });
  return outputs;
}

std::string CheckStageOutputs(const std::string& output_dir,
                              const std::vector<StageOutputRecord>& outputs,
                              const std::string& shown_from) {
  auto shown = [&](const fs::path& p) {
    const fs::path rel = p.lexically_relative(shown_from);
    return rel.empty() || *rel.begin() == ".." ? p.string() : rel.generic_string();
  };
  // Sizes first (cheap), digests only when every size is right.
  for (const StageOutputRecord& o : outputs) {
    const fs::path p = fs::path(output_dir) / o.path;
    struct stat st;
    if (::stat(p.c_str(), &st) != 0) return shown(p) + " is missing";
    if (!S_ISREG(st.st_mode)) return shown(p) + " is not a file";
    if (static_cast<uint64_t>(st.st_size) != o.size) {
      return fmt::format("{} has {} bytes, {} when the stage wrote it (truncated or changed)",
                         shown(p), st.st_size, o.size);
    }
  }
  for (const StageOutputRecord& o : outputs) {
    const fs::path p = fs::path(output_dir) / o.path;
    try {
      if (DigestFile(p.string()).hash != o.hash) {
        return shown(p) + " was changed after the stage wrote it";
      }
    } catch (const Error& e) {
      return shown(p) + " cannot be read: " + e.what();
    }
  }
  return "";
}

}  // namespace mvr
