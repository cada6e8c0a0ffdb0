// mvrecon hull and mvrecon eval-hull end to end on an analytic scene written to disk: a COLMAP
// text model of the cameras, masks/NAME.png and the true mesh.
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "analytic_scenes.h"
#include "mvr/eval/mesh_metrics.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/ply.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string Mvrecon(const std::string& args) {
  return test::MvreconBinary() + " " + args;
}

// A sphere of radius 1 seen by `n` cameras; masks for all views except those in `no_mask`.
void WriteScene(const std::string& dir, int n, const std::vector<int>& no_mask = {}) {
  Reconstruction model;
  const Camera cam = Camera::Create(1, CameraModelId::kSimpleRadial, 220, 160, 160);
  model.AddCamera(cam);
  const auto centers = test::SphereCameraCenters(n, 4.0);
  fs::create_directories(dir + "/masks");
  fs::create_directories(dir + "/images");
  for (int i = 0; i < n; ++i) {
    Image im;
    im.image_id = i + 1;
    im.camera_id = 1;
    im.name = "view" + std::to_string(i) + ".png";
    model.AddImage(im);
    const Rigid3d pose = test::LookAtOrigin(centers[i]);
    model.RegisterImage(im.image_id, pose);
    const BitmapU8 mask = test::RenderSilhouette(cam, pose, test::SphereShape(1.0));
    if (std::find(no_mask.begin(), no_mask.end(), i) == no_mask.end())
      WriteBitmap(dir + "/masks/" + im.name + ".png", mask);
    // A red object on a grey background, for the colours.
    BitmapU8 rgb(cam.width, cam.height, 3, 90);
    for (int p = 0; p < cam.width * cam.height; ++p) {
      if (mask.data[p]) {
        rgb.data[3 * p] = 220;
        rgb.data[3 * p + 1] = 30;
        rgb.data[3 * p + 2] = 30;
      }
    }
    WriteBitmap(dir + "/images/" + im.name, rgb);
  }
  WriteColmapText(dir + "/model", model);
  WritePly(dir + "/object_mesh.ply", test::Icosphere(1.0, 4));
}

TEST(HullCli, CarvesScoresAndWritesOutputs) {
  test::TempDir dir;
  WriteScene(dir.path(), 12, {5});
  std::string out;
  ASSERT_EQ(test::RunCommand(Mvrecon("hull --model " + dir.File("model") + " --masks " +
                                     dir.File("masks") + " --images " + dir.File("images") +
                                     " --out " + dir.File("hull") + " --resolution 64 --truth " +
                                     dir.File("object_mesh.ply") + " --samples 20000"),
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("view5.png"), std::string::npos) << out;  // the skipped view is reported
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir.File("hull/hull.json")));
  EXPECT_EQ(j["num_images"], 12);
  EXPECT_EQ(j["num_views"], 11);
  EXPECT_EQ(j["resolution"], 64);
  EXPECT_FALSE(j["empty"].get<bool>());
  EXPECT_TRUE(j["mesh"]["watertight"].get<bool>());
  EXPECT_TRUE(j["mesh"]["manifold"].get<bool>());
  EXPECT_GT(j["levels"].size(), 3u);
  EXPECT_EQ(j["levels"].back()["cell_size"], 1);
  EXPECT_GT(j["bounding_box"]["max"][0].get<double>(), 1.0);
  EXPECT_LT(j["bounding_box"]["min"][0].get<double>(), -1.0);
  EXPECT_GT(j["mesh_volume"].get<double>(), 4.0 / 3.0 * M_PI);
  EXPECT_GE(j["evaluation"]["containment"].get<double>(), 0.999);
  EXPECT_GT(j["evaluation"]["iou"].get<double>(), 0.9);
  EXPECT_GT(j["time_s"]["total"].get<double>(), 0.0);
  ASSERT_GE(j["warnings"].size(), 1u);
  // The mesh: watertight, with normals and colours (red where the views see the object).
  const PlyData mesh = ReadPly(dir.File("hull/hull.ply"));
  EXPECT_TRUE(AnalyzeMeshTopology(mesh).IsWatertight());
  ASSERT_TRUE(mesh.HasColors());
  ASSERT_TRUE(mesh.HasNormals());
  size_t red = 0;
  for (const auto& c : mesh.colors) red += c[0] > 150 && c[1] < 80;
  EXPECT_GT(red, mesh.colors.size() * 9 / 10);

  // eval-hull on the files agrees with the run's own evaluation.
  ASSERT_EQ(test::RunCommand(Mvrecon("eval-hull --hull " + dir.File("hull/hull.ply") + " --truth " +
                                     dir.File("object_mesh.ply") + " --hull-json " +
                                     dir.File("hull/hull.json") + " --samples 20000 --json"),
                             &out),
            0)
      << out;
  const nlohmann::json e = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_NEAR(e["iou"].get<double>(), j["evaluation"]["iou"].get<double>(), 1e-9);
  EXPECT_NEAR(e["grid"]["voxel_size"].get<double>(), j["voxel_size"].get<double>(), 1e-12);
}

TEST(HullCli, SilhouettesByBackgroundSubtraction) {
  test::TempDir dir;
  WriteScene(dir.path(), 10);
  WriteBitmap(dir.File("background.png"), BitmapU8(160, 160, 3, 90));
  std::string out;
  ASSERT_EQ(test::RunCommand(
                Mvrecon("hull --model " + dir.File("model") + " --images " + dir.File("images") +
                        " --silhouettes background --background " + dir.File("background.png") +
                        " --threshold 0.2 --out " + dir.File("hull") + " --resolution 48 --truth " +
                        dir.File("object_mesh.ply") + " --samples 20000 --no-check"),
                &out),
            0)
      << out;
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir.File("hull/hull.json")));
  EXPECT_EQ(j["num_views"], 10);
  EXPECT_FALSE(j.contains("silhouettes"));
  EXPECT_GE(j["evaluation"]["containment"].get<double>(), 0.999);
  EXPECT_GT(j["evaluation"]["iou"].get<double>(), 0.85);
}

TEST(HullCli, WrongSizeMaskFailsNamingTheFile) {
  test::TempDir dir;
  WriteScene(dir.path(), 4);
  WriteBitmap(dir.File("masks/view2.png.png"), BitmapU8(100, 80, 1, 255));
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("hull --model " + dir.File("model") + " --masks " +
                                     dir.File("masks") + " --out " + dir.File("hull")),
                             &out),
            1)
      << out;
  EXPECT_NE(out.find(dir.File("masks/view2.png.png")), std::string::npos) << out;
  EXPECT_NE(out.find("100x80"), std::string::npos) << out;
}

TEST(HullCli, EmptyMaskGivesEmptyHullAndFails) {
  test::TempDir dir;
  WriteScene(dir.path(), 4);
  WriteBitmap(dir.File("masks/view1.png.png"), BitmapU8(160, 160, 1, 0));
  std::string out;
  EXPECT_EQ(test::RunCommand(
                Mvrecon("hull --model " + dir.File("model") + " --masks " + dir.File("masks") +
                        " --out " + dir.File("hull") + " --resolution 32"),
                &out),
            1)
      << out;
  EXPECT_NE(out.find("view1.png"), std::string::npos) << out;
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir.File("hull/hull.json")));
  EXPECT_TRUE(j["empty"].get<bool>());
  EXPECT_EQ(ReadPly(dir.File("hull/hull.ply")).faces.size(), 0u);
}

TEST(HullCli, UsageErrors) {
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("hull --masks x"), &out), 2) << out;  // --model missing
  EXPECT_EQ(test::RunCommand(Mvrecon("hull --model a --out b --silhouettes nonsense"), &out), 2);
  EXPECT_EQ(test::RunCommand(Mvrecon("hull --help"), &out), 0);
  EXPECT_NE(out.find("--resolution"), std::string::npos);
  EXPECT_EQ(test::RunCommand(Mvrecon("eval-hull --hull a.ply"), &out), 2) << out;
}

}  // namespace
}  // namespace mvr
