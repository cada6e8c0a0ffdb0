// The colmap-db export read by its consumer: COLMAP 3.8's mapper maps the exported database.db
// (ctest label colmap; skipped when the colmap command is not installed).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "mvr/eval/pose_metrics.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "sfm_test_scenes.h"
#include "test_support.h"

namespace mvr {
namespace {

std::string Colmap(const std::string& args) {
  return "QT_QPA_PLATFORM=offscreen colmap " + args;
}

TEST(ExportColmap, ColmapMapperRegistersEveryImageOfTheExportedDatabase) {
  std::string out;
  if (test::RunCommand(Colmap("help"), &out) != 0)
    GTEST_SKIP() << "the colmap command is not installed (scripts/setup.sh installs it)";
  test::TempDir dir;
  const std::string ws = dir.File("ws"), db = dir.File("db");
  const test::SyntheticSfmInput input =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 21), {});
  test::WriteSfmWorkspace(input, ws);
  for (const std::string& name : input.matches.image_names)
    WriteBitmap(ws + "/images/" + name, BitmapU8(640, 480, 3, 128));
  // Our own model first, whose camera goes into the database as the known intrinsics.
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " map --workspace " + ws +
                                 " --camera-model SIMPLE_RADIAL --camera-params 500,320,240,0 -q",
                             &out),
            0)
      << out;
  ASSERT_EQ(test::RunCommand(
                test::MvreconBinary() + " export " + ws + " --format colmap-db --out " + db + " -q",
                &out),
            0)
      << out;
  std::filesystem::create_directories(db + "/sparse");
  ASSERT_EQ(test::RunCommand(
                Colmap("mapper --database_path " + db + "/database.db" + " --image_path " + db +
                       "/images --output_path " + db + "/sparse --Mapper.num_threads 2"),
                &out),
            0)
      << out;
  const Reconstruction model = ReadColmapBinary(db + "/sparse/0");
  EXPECT_EQ(model.NumRegImages(), 10u);
  EXPECT_GT(model.NumPoints3D(), 1000u);
  // COLMAP's poses from our features and matches, against the truth.
  const ModelComparison c = CompareModels(input.gt, model);
  EXPECT_EQ(c.num_registered, 10u);
  ASSERT_TRUE(c.aligned);
  EXPECT_LT(c.rotation_error_deg.median, 0.5);
  std::printf(
      "colmap mapper on the export: %zu images registered, %zu points, rotation error "
      "median %.4f deg\n",
      model.NumRegImages(), model.NumPoints3D(), c.rotation_error_deg.median);
}

// The undistorted export against COLMAP's own undistorter kept at the same size and focal length
// (--blank_pixels 1 --min_scale 1 --max_scale 1): the same PINHOLE camera, the same 2-D points
// and the same pixels (within one grey level of rounding).
TEST(ExportColmap, UndistortedExportMatchesColmapsImageUndistorter) {
  std::string out;
  if (test::RunCommand(Colmap("help"), &out) != 0)
    GTEST_SKIP() << "the colmap command is not installed (scripts/setup.sh installs it)";
  test::TempDir dir;
  const std::string ws = dir.File("ws"), ours = dir.File("ours"), theirs = dir.File("theirs");
  Reconstruction model = test::MakeOrbitGroundTruth(3, 300, 500, 320, 240, 4);
  Camera& camera = model.GetCamera(model.Cameras().begin()->first);
  camera.model_id = CameraModelId::kOpenCV;
  camera.params = {300.0, 305.0, 161.0, 118.5, -0.15, 0.03, 1e-3, -5e-4};
  WriteColmapText(ws + "/sparse/0", model);
  for (image_t id : model.RegImageIds()) {
    BitmapU8 image(320, 240, 3);
    for (int y = 0; y < 240; ++y)
      for (int x = 0; x < 320; ++x)
        for (int c = 0; c < 3; ++c)
          image(x, y, c) = static_cast<uint8_t>(127.5 + 120 * std::sin(0.11 * x + 0.7 * c + id) *
                                                            std::cos(0.07 * y - 0.3 * c));
    WriteBitmap(ws + "/images/" + model.GetImage(id).name, image);
  }
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " export " + ws +
                                 " --format undistorted --out " + ours + " -q",
                             &out),
            0)
      << out;
  ASSERT_EQ(test::RunCommand(Colmap("image_undistorter --image_path " + ws + "/images" +
                                    " --input_path " + ws + "/sparse/0 --output_path " + theirs +
                                    " --blank_pixels 1 --min_scale 1 --max_scale 1"),
                             &out),
            0)
      << out;
  const Reconstruction a = ReadColmapBinary(ours + "/sparse/0");
  const Reconstruction b = ReadColmapBinary(theirs + "/sparse");
  ASSERT_EQ(a.NumCameras(), 1u);
  ASSERT_EQ(b.NumCameras(), 1u);
  const Camera& ca = a.Cameras().begin()->second;
  const Camera& cb = b.Cameras().begin()->second;
  EXPECT_EQ(ca.model_id, cb.model_id);
  EXPECT_EQ(ca.width, cb.width);
  ASSERT_EQ(ca.params.size(), cb.params.size());
  for (size_t i = 0; i < ca.params.size(); ++i) EXPECT_NEAR(ca.params[i], cb.params[i], 1e-9);
  for (image_t id : model.RegImageIds()) {
    const Image& ia = a.GetImage(id);
    const Image* ib = b.FindImageWithName(ia.name);
    ASSERT_NE(ib, nullptr);
    ASSERT_EQ(ia.points2D.size(), ib->points2D.size());
    for (size_t k = 0; k < ia.points2D.size(); ++k)
      EXPECT_LT((ia.points2D[k].xy - ib->points2D[k].xy).norm(), 1e-6);
    const BitmapU8 pa = ReadBitmap(ours + "/images/" + ia.name);
    const BitmapU8 pb = ReadBitmap(theirs + "/images/" + ia.name);
    ASSERT_EQ(pa.data.size(), pb.data.size());
    int largest = 0;
    for (size_t k = 0; k < pa.data.size(); ++k)
      largest = std::max(largest, std::abs(int(pa.data[k]) - int(pb.data[k])));
    EXPECT_LE(largest, 1) << ia.name;
  }
}

}  // namespace
}  // namespace mvr
