#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#include <exiv2/exiv2.hpp>
#pragma GCC diagnostic pop

#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/ply.h"
#include "mvr/pipeline/sparse_controller.h"
#include "sfm_test_scenes.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

MapWorkspaceOptions Known() {
  MapWorkspaceOptions o;
  o.mapping.camera.model = "SIMPLE_RADIAL";
  o.mapping.camera.params = {500, 320, 240, 0};
  o.mapping.num_threads = 2;
  return o;
}

// A workspace of a small orbit, with plain-coloured images (image k has colour (10k, 100, 200)).
test::SyntheticSfmInput MakeWorkspace(const std::string& ws, bool with_images) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 11);
  test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  test::WriteSfmWorkspace(input, ws);
  if (with_images) {
    for (size_t k = 0; k < input.matches.image_names.size(); ++k) {
      BitmapU8 image(640, 480, 3);
      for (int y = 0; y < 480; ++y) {
        for (int x = 0; x < 640; ++x) {
          image(x, y, 0) = static_cast<uint8_t>(10 * k);
          image(x, y, 1) = 100;
          image(x, y, 2) = 200;
        }
      }
      WriteBitmap(ws + "/images/" + input.matches.image_names[k], image);
    }
  }
  return input;
}

TEST(SparseController, WritesModelsPointsAndSummary) {
  test::TempDir dir;
  const std::string ws = dir.path();
  MakeWorkspace(ws, true);
  // A file mvrecon did not write stays (models of an earlier run that a new run does not make
  // again are removed by the pipeline, which knows them: Pipeline.OnlyFilesMvreconWroteAreRemoved).
  WriteStringAtomic(ws + "/sparse/7/notes.txt", "mine");
  const MappingSummary s = MapWorkspace(Workspace(ws), Known());
  ASSERT_TRUE(s.success) << s.Brief();
  EXPECT_TRUE(fs::exists(ws + "/sparse/7/notes.txt"));
  const Reconstruction model = ReadColmapText(ws + "/sparse/0");
  EXPECT_EQ(model.NumRegImages(), 10u);
  EXPECT_GT(model.NumPoints3D(), 1000u);
  model.Validate();
  // The ERROR column holds each point's mean reprojection error (COLMAP's convention), as
  // recomputed from the model that was read back.
  Reconstruction recomputed = model;
  recomputed.UpdatePointErrors();
  for (const auto& [id, point] : model.Points3D()) {
    ASSERT_GE(point.error, 0.0) << "point " << id;
    EXPECT_NEAR(point.error, recomputed.GetPoint3D(id).error, 1e-9) << "point " << id;
  }
  // Coloured points: every image has green 100 and blue 200.
  const PlyData ply = ReadPly(ws + "/sparse/points.ply");
  ASSERT_TRUE(ply.HasColors());
  EXPECT_EQ(ply.vertices.size(), model.NumPoints3D());
  for (const auto& c : ply.colors) {
    EXPECT_EQ(c[1], 100);
    EXPECT_EQ(c[2], 200);
  }
  EXPECT_TRUE(fs::exists(ws + "/sparse/0/points.ply"));
  // The summary.
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(ws + "/sparse/summary.json"));
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_EQ(j["models"][0]["num_registered"].get<int>(), 10);
  EXPECT_EQ(j["models"][0]["registered"].size(), 10u);
  EXPECT_EQ(j["unregistered"].size(), 0u);
  EXPECT_GT(j["models"][0]["num_points"].get<int>(), 1000);
  EXPECT_GT(j["models"][0]["mean_track_length"].get<double>(), 2.0);
  EXPECT_LT(j["models"][0]["mean_reprojection_error_px"].get<double>(), 0.5);
  EXPECT_GT(j["seconds"]["mapping"].get<double>(), 0.0);
  EXPECT_GT(j["seconds"]["global_ba"].get<double>(), 0.0);
  EXPECT_GT(j["bundle_adjustment"]["runs"].size(), 5u);
  EXPECT_GT(j["bundle_adjustment"]["seconds_per_iteration"].get<double>(), 0.0);
  EXPECT_EQ(j["models"][0]["cameras"][0]["model"].get<std::string>(), "SIMPLE_RADIAL");
  // The workspace has ground truth (gt/): scored in the summary.
  ASSERT_TRUE(j.contains("ground_truth"));
  EXPECT_EQ(j["ground_truth"]["num_registered"].get<int>(), 10);
  EXPECT_LT(j["ground_truth"]["rotation_error_deg_median"].get<double>(), 0.1);
}

TEST(SparseController, ExifFocalLengthsArePriorsAndGroupTheCameras) {
  test::TempDir dir;
  const std::string ws = dir.path();
  const test::SyntheticSfmInput input = MakeWorkspace(ws, true);
  // Focal 500 px at 640 px wide is 28.1 mm in 35 mm terms; two camera bodies, five images each.
  for (size_t k = 0; k < input.matches.image_names.size(); ++k) {
    auto image = Exiv2::ImageFactory::open(ws + "/images/" + input.matches.image_names[k]);
    image->readMetadata();
    Exiv2::ExifData data;
    data["Exif.Image.Make"] = k < 5 ? "A" : "B";
    data["Exif.Image.Model"] = "Cam";
    data["Exif.Photo.FocalLengthIn35mmFilm"] = "28";
    image->setExifData(data);
    image->writeMetadata();
  }
  MapWorkspaceOptions o;
  o.mapping.num_threads = 2;
  const MappingSummary s = MapWorkspace(Workspace(ws), o);
  ASSERT_TRUE(s.success) << s.Brief();
  ASSERT_EQ(s.models[0].num_registered, 10u);
  ASSERT_EQ(s.models[0].cameras.size(), 2u);  // one per body
  for (const Camera& c : s.models[0].cameras) {
    EXPECT_NEAR(c.MeanFocalLength() / 500.0, 1.0, 0.01);
  }
  // Without EXIF use, one camera for the one image size.
  o.mapping.camera.use_exif = false;
  const MappingSummary plain = MapWorkspace(Workspace(ws), o);
  ASSERT_TRUE(plain.success);
  EXPECT_EQ(plain.models[0].cameras.size(), 1u);
}

TEST(SparseController, AnUnreadableFeatureFileLeavesThatImageOut) {
  test::TempDir dir;
  const std::string ws = dir.path();
  const test::SyntheticSfmInput input = MakeWorkspace(ws, false);
  const std::string victim = input.matches.image_names[4];
  WriteStringAtomic(ws + "/features/" + victim + ".feat", "not a feature file");
  const MappingSummary s = MapWorkspace(Workspace(ws), Known());
  ASSERT_TRUE(s.success) << s.Brief();
  ASSERT_EQ(s.unregistered.size(), 1u);
  EXPECT_EQ(s.unregistered[0], victim);
  EXPECT_EQ(s.models[0].num_registered, 9u);
  bool mentioned = false;
  for (const std::string& m : s.messages) mentioned |= m.find(victim) != std::string::npos;
  EXPECT_TRUE(mentioned);
  // No images folder: points are written uncoloured.
  EXPECT_TRUE(fs::exists(ws + "/sparse/points.ply"));
}

TEST(SparseController, MissingMatchesIsAnInputError) {
  test::TempDir dir;
  try {
    MapWorkspace(Workspace(dir.path()), Known());
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("matches.bin"), std::string::npos);
  }
}

TEST(MapCommand, RunsOnAWorkspaceAndReportsErrors) {
  test::TempDir dir;
  const std::string ws = dir.path();
  MakeWorkspace(ws, false);
  std::string out;
  const std::string bin = test::MvreconBinary();
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + ws +
                                 " --camera-model SIMPLE_RADIAL --camera-params 500,320,240,0 "
                                 "--threads 2 --seed 3",
                             &out),
            0)
      << out;
  EXPECT_TRUE(fs::exists(ws + "/sparse/0/images.txt"));
  EXPECT_NE(out.find("10 of 10 images"), std::string::npos) << out;
  // The same options again: the stage is up to date.
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + ws +
                                 " --camera-model SIMPLE_RADIAL --camera-params 500,320,240,0 "
                                 "--threads 2 --seed 3",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("up to date"), std::string::npos) << out;
  // Loop closing off and intrinsics estimated also run (the flags are the config keys).
  EXPECT_EQ(
      test::RunCommand(
          bin + " map --workspace " + ws + " --loop-closing off --local-ba local_images -q", &out),
      0)
      << out;
  // Usage errors: a wrong parameter count, a malformed number, an unknown model, params
  // without a model, a value not among the choices.
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + ws +
                                 " --camera-model SIMPLE_RADIAL --camera-params 500,320",
                             &out),
            2);
  EXPECT_NE(out.find("camera_params"), std::string::npos) << out;
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + ws +
                                 " --camera-model SIMPLE_RADIAL --camera-params 500,x,1,0",
                             &out),
            2);
  EXPECT_EQ(test::RunCommand(
                bin + " map --workspace " + ws + " --camera-model FOO --camera-params 1", &out),
            2);
  EXPECT_EQ(
      test::RunCommand(bin + " map --workspace " + ws + " --camera-params 500,320,240,0", &out), 2);
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + ws + " --local-ba new-image", &out), 2);
  // An empty workspace: a failure with a message, not a crash.
  test::TempDir empty;
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + empty.path(), &out), 1);
  EXPECT_NE(out.find("fewer than 2 images"), std::string::npos) << out;
  // A workspace where nothing can be mapped: exit 1, the summary still written.
  test::TempDir none;
  test::SyntheticSfmInput input =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(4, 300, 500, 640, 480, 1), {});
  input.matches.pairs.clear();
  test::WriteSfmWorkspace(input, none.path());
  EXPECT_EQ(test::RunCommand(bin + " map --workspace " + none.path(), &out), 1);
  EXPECT_TRUE(fs::exists(none.path() + "/sparse/summary.json"));
  EXPECT_NE(out.find("no verified image pair"), std::string::npos) << out;
}

}  // namespace
}  // namespace mvr
