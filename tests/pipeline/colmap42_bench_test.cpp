// `mvrecon bench --datasets` on a small rendered arc (10 views on 120 degrees of the smoke scene,
// rendered here: no shared data): mvrecon and COLMAP 4.2 (pycolmap 4.2.1 in the venv of
// scripts/setup-colmap42.sh, incremental and global mappers) reconstruct it with the intrinsics
// of gt/cameras.txt held fixed, every side is scored, and the table has its rows and columns.
// COLMAP 3.8 is left out (--no-colmap) to keep the test short. With --ablation, the stage swaps
// too: mvrecon's features and matches into COLMAP 4.2, COLMAP 4.2's into mvrecon. Skipped when
// the venv is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

// Renders the 10-view arc into dir/arc (a dataset folder: images/ + gt/); returns its path.
std::string RenderArc(const test::TempDir& dir) {
  nlohmann::json scene = nlohmann::json::parse(
      ReadFileToString(test::SourceDir() + "/datasets-synthetic/smoke.json"), nullptr, true, true);
  scene["name"] = "smoke-arc";
  scene["paths"] = nlohmann::json::parse(
      R"([{"type": "orbit", "num_views": 10, "arc_deg": 120, "radius": 3.2, "height": 1.6,
           "look_at": [0, 0.2, 0.4], "height_variation": 0.1}])");
  const std::string scene_file = dir.File("smoke-arc.json");
  std::ofstream(scene_file) << scene.dump(2);
  const std::string arc = dir.File("arc");
  std::string out;
  EXPECT_EQ(
      test::RunCommand(
          test::MvreconBinary() + " -q render " + scene_file + " --out " + arc + " 2>&1", &out),
      0)
      << out;
  return arc;
}

// The venv's python, or empty when there is no COLMAP 4.2 venv.
std::string Colmap42Python() {
  std::string python;
  const std::string setup = test::SourceDir() + "/scripts/setup-colmap42.sh";
  if (test::RunCommand("bash '" + setup + "' --check 2>/dev/null", &python) != 0) return "";
  while (!python.empty() && (python.back() == '\n' || python.back() == '\r')) python.pop_back();
  return python.substr(python.find_last_of('\n') + 1);
}

TEST(Colmap42Bench, SmallArcRegisteredByMvreconAndBothColmap42Mappers) {
  const std::string python = Colmap42Python();
  if (python.empty()) {
    GTEST_SKIP() << "no COLMAP 4.2 venv: run scripts/setup-colmap42.sh (MVR_COLMAP42_VENV)";
  }
  test::TempDir dir;
  const std::string arc = RenderArc(dir);
  const std::string b = dir.File("b");
  std::string out;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q bench --datasets " + arc +
                                 " --no-colmap --ablation --threads 2 --colmap42-python " + python +
                                 " --out " + b + " 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(b + "/bench.json"));
  EXPECT_EQ(j.at("intrinsics").get<std::string>(), "known");
  ASSERT_EQ(j.at("datasets").size(), 1u);
  const nlohmann::json& d = j.at("datasets")[0];
  EXPECT_EQ(d.at("name").get<std::string>(), "arc");
  EXPECT_EQ(d.at("num_images").get<int>(), 10);
  const nlohmann::json& runs = d.at("runs");
  ASSERT_EQ(runs.size(), 9u);
  const std::string md = ReadFileToString(b + "/bench.md");
  for (int i : {0, 1, 2, 4, 5, 6, 7, 8}) {
    const nlohmann::json& r = runs[i];
    SCOPED_TRACE(r.at("name").get<std::string>());
    ASSERT_TRUE(r.at("success").get<bool>()) << r.dump(2) << "\n" << md;
    EXPECT_EQ(r.at("num_registered").get<int>(), 10);
    EXPECT_TRUE(r.at("scored").get<bool>());
    EXPECT_LT(r.at("rotation_error_deg_median").get<double>(), 0.3);
    EXPECT_LT(r.at("rotation_error_deg_max").get<double>(), 1.0);
    EXPECT_GT(r.at("auc_5deg").get<double>(), 0.8);
    EXPECT_GT(r.at("num_points3D").get<int>(), 100);
    EXPECT_GT(r.at("seconds").at("total").get<double>(), 0.0);
  }
  EXPECT_EQ(runs[0].at("name").get<std::string>(), "mvrecon");
  EXPECT_EQ(runs[1].at("name").get<std::string>(), "colmap42-incremental");
  EXPECT_EQ(runs[2].at("name").get<std::string>(), "colmap42-global");
  EXPECT_EQ(runs[3].at("name").get<std::string>(), "colmap38");
  EXPECT_FALSE(runs[3].at("ran").get<bool>());
  const char* swaps[] = {"mvrecon-features+colmap42-incremental",
                         "mvrecon-matches+colmap42-incremental", "mvrecon-matches+colmap42-global",
                         "colmap42-features+mvrecon", "colmap42-matches+mvrecon"};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(runs[4 + i].at("name").get<std::string>(), swaps[i]);
  // COLMAP took mvrecon's features (and matches) instead of extracting (and matching) its own.
  for (const char* swap :
       {"mvrecon-features+colmap42-incremental", "mvrecon-matches+colmap42-global"}) {
    const nlohmann::json s = nlohmann::json::parse(
        ReadFileToString(b + "/runs/arc/ablation/" + swap + "/timings.json"))["settings"];
    EXPECT_NE(s.at("features_from").get<std::string>(), "") << swap;
    EXPECT_EQ(s.at("matches_from").get<std::string>() != "",
              std::string(swap).find("matches") != std::string::npos)
        << swap;
  }
  // mvrecon's mapper ran on COLMAP's keypoints: its feature files say who detected them.
  EXPECT_NE(ReadFileToString(b + "/runs/arc/ablation/colmap42-matches+mvrecon/features/" +
                             "0000.png.feat")
                .find("colmap"),
            std::string::npos);
  EXPECT_TRUE(d.at("speed_ratio_mvrecon_over_peer").contains("colmap42-global"));

  // COLMAP 4.2 was given the intrinsics of gt/cameras.txt and held them.
  const nlohmann::json t =
      nlohmann::json::parse(ReadFileToString(b + "/runs/arc/colmap42-incremental/timings.json"));
  EXPECT_EQ(t.at("pycolmap_version").get<std::string>(), "4.2.1");
  const std::vector<double> params = t.at("camera").at("params").get<std::vector<double>>();
  ASSERT_EQ(params.size(), 4u);  // SIMPLE_RADIAL f, cx, cy, k
  EXPECT_DOUBLE_EQ(params[0], 280.0);

  for (const char* row :
       {"| | mvrecon | COLMAP 4.2 incremental | COLMAP 4.2 global | COLMAP 3.8 |",
        "| status | ok | ok | ok | not run |",
        "| registered images | 10 / 10 | 10 / 10 | 10 / 10 |", "| rotation error, max [deg] |",
        "| relative pose AUC@1deg |", "| mean track length |", "| total [s] |",
        "| speed ratio mvrecon / this | 1 |",
        "| mvrecon features, COLMAP 4.2 matching + inc. | mvrecon matches, COLMAP 4.2 inc. | "
        "mvrecon matches, COLMAP 4.2 global | COLMAP 4.2 features, mvrecon matching + mapper | "
        "COLMAP 4.2 matches, mvrecon mapper |"}) {
    EXPECT_NE(md.find(row), std::string::npos) << row << "\n" << md;
  }
}

TEST(Colmap42Bench, WithoutTheVenvItsColumnsSaySoAndMvreconStillRuns) {
  test::TempDir dir;
  const std::string arc = RenderArc(dir);
  const std::string b = dir.File("b");
  std::string out;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q bench --datasets " + arc +
                                 " --no-colmap --threads 2 --colmap42-python " +
                                 dir.File("no-such-python") + " --out " + b + " 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json runs =
      nlohmann::json::parse(ReadFileToString(b + "/bench.json")).at("datasets")[0].at("runs");
  EXPECT_TRUE(runs[0].at("success").get<bool>());
  EXPECT_EQ(runs[0].at("num_registered").get<int>(), 10);
  for (int i = 1; i < 4; ++i) EXPECT_FALSE(runs[i].at("ran").get<bool>()) << runs[i].dump();
  EXPECT_NE(runs[1].at("error").get<std::string>().find("cannot import pycolmap"),
            std::string::npos);
  const std::string md = ReadFileToString(b + "/bench.md");
  EXPECT_NE(md.find("| status | ok | not run | not run | not run |"), std::string::npos) << md;
}

}  // namespace
}  // namespace mvr
