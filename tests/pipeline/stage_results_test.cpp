// The typed stage results: one list of fields per stage writes report.json, reads it back and
// prints the summary, so what is written is what is read.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/pipeline/stage_results.h"
#include "stage_results_json.h"

namespace mvr {
namespace {

SparseResult FullSparse() {
  SparseResult r;
  r.known_poses = false;
  r.images = 36;
  r.models = 2;
  r.loop_closing = true;
  r.mapper_global = false;
  r.ran_global_mapper = true;
  r.loops_closed = 3;
  r.model = SparseResult::Model{34, 12904, 4.25, 0.61};
  r.truth = SparseResult::Truth{34.0 / 36, 0.0645, 1.5e-4, 0.97, 2e-5};
  return r;
}

TEST(StageResults, EveryStageRoundTripsThroughReportJson) {
  StageReport sparse;
  sparse.name = "sparse";
  sparse.status = StageStatus::kRan;
  sparse.seconds = 1.25;
  sparse.peak_memory_mb = 410;
  sparse.warnings = {"not registered: a.png"};
  sparse.result = FullSparse();
  // Through text, as the bench reads a child's report.json.
  const nlohmann::json text = nlohmann::json::parse(internal::StageReportToJson(sparse).dump());
  const StageReport back = internal::StageReportFromJson(text);
  EXPECT_EQ(back.name, "sparse");
  EXPECT_EQ(back.status, StageStatus::kRan);
  EXPECT_EQ(back.seconds, 1.25);
  EXPECT_EQ(back.warnings, sparse.warnings);
  const auto* s = std::get_if<SparseResult>(&back.result);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->images, 36);
  EXPECT_EQ(s->models, 2);
  EXPECT_TRUE(s->loop_closing);
  EXPECT_FALSE(s->mapper_global);
  EXPECT_TRUE(s->ran_global_mapper);
  EXPECT_EQ(s->loops_closed, 3);
  ASSERT_TRUE(s->model && s->truth);
  EXPECT_EQ(s->model->points3D, 12904);
  EXPECT_EQ(s->model->mean_track_length, 4.25);
  EXPECT_EQ(s->truth->rotation_error_deg_median, 0.0645);
  EXPECT_EQ(s->truth->final_drift_rel, 2e-5);
  // Flags are JSON booleans, counts integers, errors in their own section.
  EXPECT_TRUE(text.at("counts").at("loop_closing").is_boolean());
  EXPECT_TRUE(text.at("counts").at("points3D").is_number_integer());
  EXPECT_TRUE(text.at("errors").contains("rotation_error_deg_median"));
  EXPECT_FALSE(text.at("counts").contains("rotation_error_deg_median"));

  const std::vector<StageResult> others = {
      RenderResult{16, 5000, 2000, 0.3},
      FeaturesResult{15, 1, 72000, 4800.0},
      MatchingResult{16, 120, 80, 9000, true, false, MatchingResult::Prescreen{100, 7, 60}, 4},
      StereoResult{6, 1, 250000, StereoResult::Matched{0.8, 40.5}, StereoResult::Truth{0.02, 0.19}},
      HullResult{16, 4000, true, 0.7, 0.93, HullResult::Truth{0.91, 0.004, 0.9995}},
  };
  const char* names[] = {"render", "features", "matching", "stereo", "hull"};
  for (size_t i = 0; i < others.size(); ++i) {
    nlohmann::json entry;
    internal::StageResultToJson(others[i], &entry["counts"], &entry["errors"]);
    const StageResult r =
        internal::StageResultFromJson(names[i], nlohmann::json::parse(entry.dump()));
    EXPECT_EQ(r.index(), others[i].index()) << names[i];
    // Same values, field by field, in the same order.
    const std::vector<ResultValue> a = ResultValues(others[i]), b = ResultValues(r);
    ASSERT_EQ(a.size(), b.size()) << names[i];
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].name, b[k].name);
      EXPECT_EQ(a[k].value, b[k].value) << names[i] << "." << a[k].name;
    }
  }
}

TEST(StageResults, FieldsARunDoesNotHaveAreLeftOutAndReadBackAsAbsent) {
  SparseResult r = FullSparse();
  r.model.reset();
  r.truth.reset();
  nlohmann::json counts, errors;
  internal::StageResultToJson(r, &counts, &errors);
  EXPECT_TRUE(errors.empty());
  EXPECT_FALSE(counts.contains("registered"));
  nlohmann::json entry = {{"counts", counts}, {"errors", errors}};
  const auto back = std::get<SparseResult>(internal::StageResultFromJson("sparse", entry));
  EXPECT_FALSE(back.model.has_value());
  EXPECT_FALSE(back.truth.has_value());
  // A stage that reported nothing, or one this build does not know, has no result.
  EXPECT_TRUE(std::holds_alternative<std::monostate>(
      internal::StageResultFromJson("sparse", nlohmann::json::object())));
  EXPECT_TRUE(std::holds_alternative<std::monostate>(
      internal::StageResultFromJson("densify", {{"counts", {{"points", 3}}}})));
}

TEST(StageResults, AnIllTypedValueIsAnErrorNamingStageSectionAndField) {
  const nlohmann::json entry = {{"counts", {{"images", 16}, {"watertight", 1}}}};
  try {
    internal::StageResultFromJson("hull", entry);
    FAIL() << "accepted a number for a flag";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("stage hull: counts.watertight: expected true or false"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(internal::StageResultFromJson("features", {{"counts", {{"images", 1.5}}}}), Error);
  EXPECT_THROW(
      internal::StageReportFromJson(
          {{"name", "sparse"}, {"status", "exploded"}, {"seconds", 1}, {"peak_memory_mb", 1}}),
      Error);
}

TEST(StageResults, ValuesPrintAsTheirKind) {
  const std::vector<ResultValue> v = ResultValues(FullSparse());
  std::map<std::string, std::string> shown;
  for (const ResultValue& x : v) shown[x.name] = FormatResultValue(x);
  EXPECT_EQ(shown.at("points3D"), "12904");  // not 1.29e+04
  EXPECT_EQ(shown.at("loop_closing"), "yes");
  EXPECT_EQ(shown.at("mapper_global"), "no");
  EXPECT_EQ(shown.at("rotation_error_deg_median"), "0.0645");
  EXPECT_TRUE(ResultValues(StageResult{}).empty());
}

}  // namespace
}  // namespace mvr
