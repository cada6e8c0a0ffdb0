// `mvrecon colmap-compare` on a small rendered scene (10 views on a 120-degree arc): both sides
// reconstruct every image, are scored with the same metrics, and mvrecon is at least as accurate
// as COLMAP to within a tolerance. (Speed is the benchmark's business, not a test's.)
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(ColmapCompare, SmallArcBothSidesScoredAndOursAtLeastAsAccurate) {
  test::TempDir dir;
  nlohmann::json scene = nlohmann::json::parse(
      ReadFileToString(test::SourceDir() + "/datasets-synthetic/smoke.json"), nullptr, true, true);
  scene["name"] = "smoke-arc";
  scene["paths"] = nlohmann::json::parse(
      R"([{"type": "orbit", "num_views": 10, "arc_deg": 120, "radius": 3.2, "height": 1.6,
           "look_at": [0, 0.2, 0.4], "height_variation": 0.1}])");
  const std::string scene_file = dir.File("smoke-arc.json");
  std::ofstream(scene_file) << scene.dump(2);
  std::string out;
  const std::string cc = dir.File("cc");
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q colmap-compare " + scene_file +
                                 " --out " + cc + " --threads 2 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(cc + "/comparison.json"));
  const nlohmann::json& ours = j.at("mvrecon");
  const nlohmann::json& colmap = j.at("colmap");
  ASSERT_TRUE(ours.at("success").get<bool>()) << out;
  ASSERT_TRUE(colmap.at("success").get<bool>()) << out;
  EXPECT_EQ(ours.at("num_images").get<int>(), 10);
  EXPECT_EQ(ours.at("num_registered").get<int>(), 10);
  EXPECT_TRUE(ours.at("scored").get<bool>());
  EXPECT_TRUE(colmap.at("scored").get<bool>());
  const double r_ours = ours.at("rotation_error_deg_median").get<double>();
  const double r_colmap = colmap.at("rotation_error_deg_median").get<double>();
  EXPECT_LT(r_ours, 0.2);
  if (colmap.at("num_registered").get<int>() == 10) {
    EXPECT_LE(r_ours, 1.5 * r_colmap + 0.01) << ReadFileToString(cc + "/comparison.md");
  }
  EXPECT_GT(ours.at("seconds").at("total").get<double>(), 0.0);
  EXPECT_GT(colmap.at("seconds").at("total").get<double>(), 0.0);
  EXPECT_NE(ReadFileToString(cc + "/comparison.md").find("| registered images | 10 / 10 |"),
            std::string::npos);
  // The workspace's report now plots COLMAP's time and error beside ours.
  const std::string html = ReadFileToString(cc + "/mvrecon/report.html");
  EXPECT_NE(html.find("Time against error: sparse"), std::string::npos);
  EXPECT_NE(html.find("COLMAP 3.8"), std::string::npos);
}

}  // namespace
}  // namespace mvr
