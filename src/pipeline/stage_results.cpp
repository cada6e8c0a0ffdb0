#include "mvr/pipeline/stage_results.h"

#include <cmath>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "stage_results_json.h"

namespace mvr {
namespace {

template <class T>
constexpr ResultValue::Kind KindOf() {
  if constexpr (std::is_same_v<T, bool>) {
    return ResultValue::Kind::kFlag;
  } else if constexpr (std::is_integral_v<T>) {
    return ResultValue::Kind::kInteger;
  } else {
    static_assert(std::is_floating_point_v<T>, "result fields are integers, flags or reals");
    return ResultValue::Kind::kReal;
  }
}

struct ValueCollector {
  std::vector<ResultValue>* out;
  int found = 0;
  template <class T>
  void operator()(const char* name, ResultSection section, const T& value) {
    out->push_back({name, section, KindOf<T>(), static_cast<double>(value)});
  }
};

struct JsonWriter {
  nlohmann::json* counts;
  nlohmann::json* errors;
  int found = 0;
  template <class T>
  void operator()(const char* name, ResultSection section, const T& value) {
    (section == ResultSection::kCounts ? *counts : *errors)[name] = value;
  }
};

struct JsonReader {
  const std::string& stage;
  const nlohmann::json& counts;
  const nlohmann::json& errors;
  int found = 0;
  template <class T>
  void operator()(const char* name, ResultSection section, T& value) {
    const nlohmann::json& from = section == ResultSection::kCounts ? counts : errors;
    if (!from.is_object()) return;
    const auto it = from.find(name);
    if (it == from.end()) return;
    const char* where = section == ResultSection::kCounts ? "counts" : "errors";
    constexpr ResultValue::Kind kind = KindOf<T>();
    const bool ok = kind == ResultValue::Kind::kFlag      ? it->is_boolean()
                    : kind == ResultValue::Kind::kInteger ? it->is_number_integer()
                                                          : it->is_number();
    if (!ok) {
      throw Error(fmt::format("stage {}: {}.{}: expected {}, got {}", stage, where, name,
                              kind == ResultValue::Kind::kFlag      ? "true or false"
                              : kind == ResultValue::Kind::kInteger ? "an integer"
                                                                    : "a number",
                              it->dump()));
    }
    value = it->template get<T>();
    ++found;
  }
};

// The alternative of StageResult that a stage of this name reports.
StageResult EmptyResultOf(const std::string& stage) {
  if (stage == "render") return RenderResult{};
  if (stage == "features") return FeaturesResult{};
  if (stage == "matching") return MatchingResult{};
  if (stage == "sparse") return SparseResult{};
  if (stage == "stereo") return StereoResult{};
  if (stage == "hull") return HullResult{};
  return std::monostate{};
}

}  // namespace

std::vector<ResultValue> ResultValues(const StageResult& result) {
  std::vector<ResultValue> out;
  std::visit(
      [&](const auto& r) {
        using R = std::decay_t<decltype(r)>;
        if constexpr (!std::is_same_v<R, std::monostate>) {
          ValueCollector collect{&out};
          R::Fields(r, collect);
        }
      },
      result);
  return out;
}

std::string FormatResultValue(const ResultValue& v) {
  switch (v.kind) {
    case ResultValue::Kind::kFlag:
      return v.value != 0 ? "yes" : "no";
    case ResultValue::Kind::kInteger:
      return fmt::format("{}", static_cast<int64_t>(v.value));
    case ResultValue::Kind::kReal:
      break;
  }
  return fmt::format("{:.4g}", v.value);
}

namespace internal {

void StageResultToJson(const StageResult& result, nlohmann::json* counts, nlohmann::json* errors) {
  *counts = nlohmann::json::object();
  *errors = nlohmann::json::object();
  std::visit(
      [&](const auto& r) {
        using R = std::decay_t<decltype(r)>;
        if constexpr (!std::is_same_v<R, std::monostate>) {
          JsonWriter write{counts, errors};
          R::Fields(r, write);
        }
      },
      result);
}

StageResult StageResultFromJson(const std::string& stage, const nlohmann::json& entry) {
  StageResult result = EmptyResultOf(stage);
  static const nlohmann::json kNone = nlohmann::json::object();
  const nlohmann::json& counts = entry.contains("counts") ? entry.at("counts") : kNone;
  const nlohmann::json& errors = entry.contains("errors") ? entry.at("errors") : kNone;
  int found = 0;
  std::visit(
      [&](auto& r) {
        using R = std::decay_t<decltype(r)>;
        if constexpr (!std::is_same_v<R, std::monostate>) {
          JsonReader read{stage, counts, errors};
          R::Fields(r, read);
          found = read.found;
        }
      },
      result);
  // A stage that reported nothing (skipped, failed early) has no result.
  if (found == 0) return std::monostate{};
  return result;
}

nlohmann::json StageReportToJson(const StageReport& r) {
  nlohmann::json counts, errors;
  StageResultToJson(r.result, &counts, &errors);
  return {{"name", r.name},
          {"status", StageStatusName(r.status)},
          {"reason", r.reason},
          {"seconds", r.seconds},
          {"peak_memory_mb", r.peak_memory_mb},
          {"counts", counts},
          {"errors", errors},
          {"warnings", r.warnings}};
}

StageReport StageReportFromJson(const nlohmann::json& j) {
  StageReport r;
  try {
    r.name = j.at("name").get<std::string>();
    const std::string status = j.at("status").get<std::string>();
    bool known = false;
    for (StageStatus s : {StageStatus::kRan, StageStatus::kCached, StageStatus::kSkipped,
                          StageStatus::kKept, StageStatus::kFailed}) {
      if (status == StageStatusName(s)) {
        r.status = s;
        known = true;
      }
    }
    if (!known) throw Error("status: unknown status '" + status + "'");
    r.reason = j.value("reason", "");
    r.seconds = j.at("seconds").get<double>();
    r.peak_memory_mb = j.at("peak_memory_mb").get<double>();
    if (j.contains("warnings")) r.warnings = j.at("warnings").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("stage {}: {}", r.name.empty() ? "?" : r.name, e.what()));
  }
  r.result = StageResultFromJson(r.name, j);
  return r;
}

}  // namespace internal
}  // namespace mvr
