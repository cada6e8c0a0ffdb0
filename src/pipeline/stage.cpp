#include "mvr/pipeline/stage.h"

#include <ctime>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/io/atomic_file.h"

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

std::string ReadStageStamp(const std::string& output_dir) {
  const std::string path = (std::filesystem::path(output_dir) / "stamp.json").string();
  if (!std::filesystem::exists(path)) return "";
  try {
    const nlohmann::json j = nlohmann::json::parse(ReadFileToString(path));
    return j.value("key", "");
  } catch (const std::exception&) {
    return "";  // an unreadable stamp means "not done"
  }
}

void WriteStageStamp(const std::string& output_dir, const std::string& stage,
                     const std::string& key) {
  char when[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  const nlohmann::json j = {{"stage", stage}, {"key", key}, {"finished", when}};
  WriteStringAtomic((std::filesystem::path(output_dir) / "stamp.json").string(), j.dump(2) + "\n");
}

}  // namespace mvr
