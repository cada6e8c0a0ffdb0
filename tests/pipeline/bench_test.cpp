// `mvrecon bench --quick` on the stereo scene (SGM against the OpenCV matchers) and the smoke scene
// (its SfM sweep and its hull sweep):
// the table, JSON and Pareto page are written and hold the measured outcomes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "mvr/core/cpu.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(Bench, QuickRunWritesTableJsonAndParetoCharts) {
  test::TempDir dir;
  std::string out;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q bench --scenes stereo,smoke --quick " +
                                 "--no-colmap --threads 2 --out " + dir.File("b") + " 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json bench = nlohmann::json::parse(ReadFileToString(dir.File("b/bench.json")));
  EXPECT_EQ(bench.at("isa").get<std::string>(), IsaName(IsaInUse()));
  EXPECT_NE(bench.at("cpu").get<std::string>().find("kernels: "), std::string::npos);
  const nlohmann::json& rows = bench.at("rows");
  int sgm = 0, sgbm = 0, hull = 0, sfm = 0;
  double sgm_bad2 = 1, sgbm_bad2 = 0;
  for (const auto& r : rows) {
    const std::string task = r.at("task"), method = r.at("method"), scene = r.at("scene");
    if (task == "stereo" && method == "mvrecon sgm") {
      ++sgm;
      EXPECT_TRUE(r.at("ok").get<bool>());
      sgm_bad2 = std::min(sgm_bad2, r.at("error").get<double>());
    }
    if (task == "stereo" && method == "opencv-sgbm") {
      ++sgbm;
      sgbm_bad2 = r.at("error").get<double>();
    }
    if (task == "hull") {
      ++hull;
      EXPECT_EQ(scene, "smoke");
      EXPECT_TRUE(r.at("ok").get<bool>()) << r.dump();
      EXPECT_LT(r.at("error").get<double>(), 0.5) << "1 - IoU";
    }
    if (task == "sfm") {
      ++sfm;
      EXPECT_TRUE(r.at("ok").get<bool>()) << r.dump();
      EXPECT_LT(r.at("error").get<double>(), 1.0) << r.dump();
    }
  }
  EXPECT_GE(sgm, 2);
  EXPECT_EQ(sgbm, 1);
  EXPECT_GE(hull, 1);
  EXPECT_EQ(sfm, 2);
  EXPECT_LT(sgm_bad2, 0.05);
  EXPECT_LT(sgm_bad2, sgbm_bad2);
  const std::string md = ReadFileToString(dir.File("b/bench.md"));
  EXPECT_NE(md.find("| stereo | stereo | opencv-sgbm |"), std::string::npos) << md;
  const std::string html = ReadFileToString(dir.File("b/bench.html"));
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("Pareto front"), std::string::npos);
}

// `mvrecon bench --scaling` at the street family's smallest size, ordered: every view registered,
// the rotation error and the loop's drift small, the matching stage's pair count linear (the
// sequential window plus retrieval candidates, not all pairs), the report's table and charts.
TEST(Bench, ScalingSmallestStreetRegistersEveryView) {
  test::TempDir dir;
  std::string out;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() +
                                 " -q bench --scaling --scaling-views 50 --scaling-ordered-only " +
                                 "--threads 2 --out " + dir.File("s") + " 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json bench = nlohmann::json::parse(ReadFileToString(dir.File("s/bench.json")));
  EXPECT_EQ(bench.at("mode"), "scaling");
  const nlohmann::json& rows = bench.at("rows");
  ASSERT_EQ(rows.size(), 1u) << rows.dump();
  const nlohmann::json& r = rows[0];
  EXPECT_TRUE(r.at("ok").get<bool>()) << r.dump();
  EXPECT_EQ(r.at("views"), 50);
  EXPECT_EQ(r.at("order"), "ordered");
  EXPECT_EQ(r.at("registered"), 50) << r.dump();
  EXPECT_LT(r.at("rotation_error_deg_median").get<double>(), 0.05) << r.dump();
  EXPECT_GE(r.at("final_drift_rel").get<double>(), 0.0) << r.dump();
  EXPECT_LT(r.at("final_drift_rel").get<double>(), 1e-3) << r.dump();
  EXPECT_LT(r.at("pairs_tested").get<double>(), 50 * 49 / 2) << "not exhaustive";
  for (const char* stage : {"features", "matching", "sparse"}) {
    EXPECT_GT(r.at("seconds").at(stage).get<double>(), 0.0) << stage;
    EXPECT_GT(r.at("peak_memory_mb").at(stage).get<double>(), 10.0) << stage;
  }
  const std::string md = ReadFileToString(dir.File("s/bench.md"));
  EXPECT_NE(md.find("| 50 | ordered | mvrecon | yes |"), std::string::npos) << md;
  const std::string html = ReadFileToString(dir.File("s/bench.html"));
  EXPECT_NE(html.find("<svg"), std::string::npos);
}

}  // namespace
}  // namespace mvr
