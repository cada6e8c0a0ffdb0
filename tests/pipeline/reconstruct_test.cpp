// End to end: the README's main job, `mvrecon reconstruct default` (render, features, matching,
// SfM, stereo on pairs of the model, hull), scored against the scene's ground truth, then re-run
// (nothing recomputed) and re-planned after an option change.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

nlohmann::json StageOf(const nlohmann::json& report, const std::string& name) {
  for (const auto& s : report.at("stages")) {
    if (s.at("name") == name) return s;
  }
  ADD_FAILURE() << "no stage " << name << " in report.json";
  return nlohmann::json::object();
}

TEST(Reconstruct, DefaultSceneEndToEnd) {
  test::TempDir dir;
  const std::string ws = dir.File("ws");
  std::string out;
  const std::string cmd = test::MvreconBinary() + " -q reconstruct default --out " + ws +
                          " --config " + test::SourceDir() +
                          "/datasets-synthetic/default.config.json" + " --threads 2 2>&1";
  ASSERT_EQ(test::RunCommand(cmd, &out), 0) << out;
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(ws + "/report.json"));
  EXPECT_NE(report.at("machine").at("cpu").get<std::string>().find("kernels: "), std::string::npos);
  const char* kStages[] = {"render", "features", "matching", "sparse", "stereo", "hull"};
  for (const char* s : kStages) {
    EXPECT_EQ(StageOf(report, s).at("status"), "ran") << s << "\n" << out;
  }
  const nlohmann::json sparse = StageOf(report, "sparse");
  EXPECT_EQ(sparse.at("errors").at("registered_share").get<double>(), 1.0);
  EXPECT_LT(sparse.at("errors").at("rotation_error_deg_median").get<double>(), 0.1);
  EXPECT_LT(sparse.at("errors").at("center_error_rel_median").get<double>(), 0.001);
  const nlohmann::json stereo = StageOf(report, "stereo");
  EXPECT_EQ(stereo.at("counts").at("failed_pairs").get<double>(), 0.0);
  EXPECT_GT(stereo.at("counts").at("valid_fraction").get<double>(), 0.5);
  EXPECT_GT(stereo.at("counts").at("fused_points").get<double>(), 1e5);
  const nlohmann::json hull = StageOf(report, "hull");
  EXPECT_GT(hull.at("errors").at("containment").get<double>(), 0.999);
  EXPECT_GT(hull.at("errors").at("iou").get<double>(), 0.5);
  EXPECT_LT(hull.at("errors").at("chamfer_mean_rel").get<double>(), 0.02);
  EXPECT_TRUE(hull.at("counts").at("watertight").get<bool>());
  // The outputs: a COLMAP model, the hull mesh, report.html with its pictures inlined.
  const Reconstruction model = ReadColmapText(ws + "/sparse/0");
  EXPECT_EQ(model.NumRegImages(), 24u);
  EXPECT_TRUE(fs::exists(ws + "/stereo/fused.ply"));
  EXPECT_TRUE(fs::exists(ws + "/hull/hull.ply"));
  const std::string html = ReadFileToString(ws + "/report.html");
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("the sparse cloud ("), std::string::npos);
  EXPECT_NE(html.find("<img src=\"data:image/"), std::string::npos);
  EXPECT_NE(html.find("Time against error: sparse"), std::string::npos);
  EXPECT_NE(html.find("Time against error: hull"), std::string::npos);

  // A second run finds everything up to date.
  ASSERT_EQ(test::RunCommand(cmd, &out), 0) << out;
  const nlohmann::json again = nlohmann::json::parse(ReadFileToString(ws + "/report.json"));
  for (const char* s : kStages) {
    EXPECT_EQ(StageOf(again, s).at("status"), "cached") << s;
  }
  // A changed hull option re-runs the hull only.
  const std::string config = dir.File("c.json");
  std::ofstream(config) << R"({"stereo": {"pairs": "model", "max_pairs": 6},
                               "hull": {"resolution": 96}})";
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q plan default --out " + ws + " --config " +
                                 config + " 2>&1",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("hull         run"), std::string::npos) << out;
  EXPECT_NE(out.find("sparse       cached"), std::string::npos) << out;
  EXPECT_NE(out.find("stereo       cached"), std::string::npos) << out;
}

// A folder of the user's images (no ground truth, no manifest) with one corrupt file and
// intrinsics given on the command line: the corrupt image is reported and left out, the rest is
// reconstructed.
// The smoke scene's objects seen by 10 views on a 120-degree arc, rendered into `out`.
void RenderArc(const test::TempDir& dir, const std::string& out) {
  nlohmann::json scene = nlohmann::json::parse(
      ReadFileToString(test::SourceDir() + "/datasets-synthetic/smoke.json"), nullptr, true, true);
  scene["paths"] = nlohmann::json::parse(
      R"([{"type": "orbit", "num_views": 10, "arc_deg": 120, "radius": 3.2, "height": 1.6,
           "look_at": [0, 0.2, 0.4], "height_variation": 0.1}])");
  const std::string scene_file = dir.File("arc.json");
  std::ofstream(scene_file) << scene.dump(2);
  std::string log;
  ASSERT_EQ(
      test::RunCommand(
          test::MvreconBinary() + " -q render " + scene_file + " --out " + out + " 2>&1", &log),
      0)
      << log;
}

TEST(Reconstruct, FolderWithACorruptImage) {
  test::TempDir dir;
  RenderArc(dir, dir.File("render"));
  std::string out;
  const std::string photos = dir.File("photos");
  fs::create_directories(photos);
  // Half of the images are symbolic links (to files outside the folder): their names must stay
  // the link names, and nothing may be written beside their targets.
  int k = 0;
  for (const auto& e : fs::directory_iterator(dir.File("render/images"))) {
    const std::string to = photos + "/" + e.path().filename().string();
    if (k++ % 2) {
      fs::create_symlink(fs::absolute(e.path()), to);
    } else {
      fs::copy_file(e.path(), to);
    }
  }
  std::ofstream(photos + "/0004b.png") << "not a PNG at all";
  const std::string ws = dir.File("ws");
  const int rc =
      test::RunCommand(test::MvreconBinary() + " reconstruct " + photos + " --out " + ws +
                           " --camera-model SIMPLE_RADIAL --camera-params "
                           "280,160,120,-0.02 --threads 2 2>&1",
                       &out);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("0004b.png"), std::string::npos) << "the corrupt file is named\n" << out;
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(ws + "/report.json"));
  const nlohmann::json features = StageOf(report, "features");
  EXPECT_EQ(features.at("counts").at("failed_images").get<double>(), 1.0);
  EXPECT_EQ(features.at("counts").at("images").get<double>(), 10.0);
  EXPECT_EQ(StageOf(report, "sparse").at("status"), "ran");
  EXPECT_EQ(StageOf(report, "render").at("status"), "skipped");
  EXPECT_EQ(StageOf(report, "hull").at("status"), "skipped");
  const Reconstruction model = ReadColmapText(ws + "/sparse/0");
  EXPECT_EQ(model.NumRegImages(), 10u);
  for (const auto& e : fs::directory_iterator(dir.File("render/images"))) {
    EXPECT_EQ(e.path().extension(), ".png") << "written beside a link target: " << e.path();
  }
  for (const auto& [id, image] : model.Images()) {
    EXPECT_EQ(image.name.find('/'), std::string::npos) << image.name;
  }
  // Scored afterwards against the true cameras of the render (any frame, any scale).
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " compare-models " + dir.File("render/gt") +
                                 " " + ws + "/sparse/0 --json 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json c = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_LT(c.at("rotation_error_deg").at("median").get<double>(), 0.2) << out;
}

// The per-stage tools are the pipeline's stages: features -> match -> map on one workspace and
// reconstruct on another give byte-identical sparse models, and reconstruct on the first
// workspace reuses everything the tools made.
TEST(Reconstruct, PerStageToolsAreThePipelinesStages) {
  test::TempDir dir;
  std::string out;
  const std::string bin = test::MvreconBinary() + " -q ";
  const std::string data = dir.File("arc");
  RenderArc(dir, data);
  const std::string chain = dir.File("chain"), batch = dir.File("batch");
  ASSERT_EQ(test::RunCommand(
                bin + "features --images " + data + " --out " + chain + " --threads 2 2>&1", &out),
            0)
      << out;
  ASSERT_EQ(test::RunCommand(bin + "match --workspace " + chain + " --threads 2 2>&1", &out), 0)
      << out;
  ASSERT_EQ(test::RunCommand(bin + "map --workspace " + chain + " --threads 2 2>&1", &out), 0)
      << out;
  ASSERT_EQ(test::RunCommand(bin + "reconstruct " + data + " --out " + batch +
                                 " --skip stereo,hull --threads 2 2>&1",
                             &out),
            0)
      << out;
  for (const char* file : {"cameras.txt", "images.txt", "points3D.txt", "points.ply"}) {
    const std::string a = ReadFileToString(chain + "/sparse/0/" + file);
    const std::string b = ReadFileToString(batch + "/sparse/0/" + file);
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_TRUE(a == b) << file << " differs between the per-stage tools and reconstruct";
  }
  // reconstruct on the tools' workspace: nothing to redo.
  ASSERT_EQ(test::RunCommand(bin + "reconstruct " + data + " --out " + chain +
                                 " --skip stereo,hull --threads 2 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(chain + "/report.json"));
  for (const char* s : {"features", "matching", "sparse"}) {
    EXPECT_EQ(StageOf(report, s).at("status"), "cached") << s;
  }
  // And a per-stage tool after reconstruct: up to date; a changed option runs it again.
  ASSERT_EQ(test::RunCommand(
                test::MvreconBinary() + " map --workspace " + batch + " --threads 2 2>&1", &out),
            0)
      << out;
  EXPECT_NE(out.find("up to date"), std::string::npos) << out;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " map --workspace " + batch +
                                 " --threads 2 --local-ba local_images 2>&1",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("sparse: ran"), std::string::npos) << out;
  // stereo --workspace is the stereo stage too: reconstruct with the same options reuses it.
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " stereo --workspace " + batch +
                                 " --pairs model --max-pairs 2 --threads 2 2>&1",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("stereo: ran"), std::string::npos) << out;
  // And so is hull --workspace.
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " hull --workspace " + batch +
                                 " --resolution 48 --threads 2 2>&1",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("hull: ran"), std::string::npos) << out;
  const std::string config = dir.File("stages.json");
  std::ofstream(config) << R"({"stereo": {"pairs": "model", "max_pairs": 2},
                               "sparse": {"local_ba": "local_images"},
                               "hull": {"resolution": 48}})";
  ASSERT_EQ(test::RunCommand(bin + "reconstruct " + data + " --out " + batch + " --config " +
                                 config + " --threads 2 2>&1",
                             &out),
            0)
      << out;
  const nlohmann::json again = nlohmann::json::parse(ReadFileToString(batch + "/report.json"));
  for (const char* s : {"features", "matching", "sparse", "stereo", "hull"}) {
    EXPECT_EQ(StageOf(again, s).at("status"), "cached") << s;
  }
}

TEST(Reconstruct, UnknownConfigFieldIsNamed) {
  test::TempDir dir;
  const std::string config = dir.File("c.json");
  std::ofstream(config) << R"({"matching": {"max_ratioo": 0.8}})";
  std::string out;
  EXPECT_NE(test::RunCommand(test::MvreconBinary() + " plan smoke --out " + dir.File("ws") +
                                 " --config " + config + " 2>&1",
                             &out),
            0);
  EXPECT_NE(out.find("matching.max_ratioo"), std::string::npos) << out;
  EXPECT_NE(out.find(config), std::string::npos) << out;
}

}  // namespace
}  // namespace mvr
