// report.json's form of the stage reports and their results (include/mvr/pipeline/stage_results.h),
// in one place.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "mvr/pipeline/stage.h"
#include "mvr/pipeline/stage_results.h"

namespace mvr::internal {

// The stage's "counts" and "errors" objects (each an object, maybe empty).
void StageResultToJson(const StageResult& result, nlohmann::json* counts, nlohmann::json* errors);
// The result of the stage named `stage` from its report.json entry (an object with "counts" and
// "errors"). A stage this build does not know gives std::monostate. Throws Error naming the stage
// and field when a value has the wrong type.
StageResult StageResultFromJson(const std::string& stage, const nlohmann::json& entry);

// A stage's entry in report.json's "stages", and back (throws Error naming the field that is
// missing or ill-typed).
nlohmann::json StageReportToJson(const StageReport& report);
StageReport StageReportFromJson(const nlohmann::json& entry);

}  // namespace mvr::internal
