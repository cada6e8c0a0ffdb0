// The models `mvrecon map` writes are read by COLMAP 3.8 itself (ctest label colmap).
#include <gtest/gtest.h>

#include <filesystem>

#include "mvr/io/colmap_model.h"
#include "mvr/sfm/mapping.h"
#include "sfm_test_scenes.h"
#include "test_support.h"

namespace mvr {
namespace {

std::string Colmap(const std::string& args) {
  return "QT_QPA_PLATFORM=offscreen colmap " + args;
}

TEST(SfmColmap, ColmapReadsTheMappedModel) {
  std::string out;
  ASSERT_EQ(test::RunCommand(Colmap("help"), &out), 0)
      << "the colmap command is required for this test (scripts/setup.sh installs it): " << out;
  test::TempDir dir;
  const std::string ws = dir.path();
  const test::SyntheticSfmInput input =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 21), {});
  test::WriteSfmWorkspace(input, ws);
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " map --workspace " + ws +
                                 " --camera-model SIMPLE_RADIAL --camera-params 500,320,240,0 -q",
                             &out),
            0)
      << out;
  const Reconstruction ours = ReadColmapText(ws + "/sparse/0");
  // COLMAP converts our text model to binary and analyses it; we read its binary back.
  const std::string bin = dir.File("bin");
  std::filesystem::create_directories(bin);
  ASSERT_EQ(test::RunCommand(Colmap("model_converter --input_path " + ws + "/sparse/0 " +
                                    "--output_path " + bin + " --output_type BIN"),
                             &out),
            0)
      << out;
  ASSERT_EQ(test::RunCommand(Colmap("model_analyzer --path " + bin), &out), 0) << out;
  EXPECT_NE(out.find("Registered images: 10"), std::string::npos) << out;
  EXPECT_NE(out.find("Points: " + std::to_string(ours.NumPoints3D())), std::string::npos) << out;
  const Reconstruction back = ReadColmapBinary(bin);
  ASSERT_EQ(back.NumRegImages(), ours.NumRegImages());
  ASSERT_EQ(back.NumPoints3D(), ours.NumPoints3D());
  for (image_t id : ours.RegImageIds()) {
    EXPECT_LT((back.GetImage(id).ProjectionCenter() - ours.GetImage(id).ProjectionCenter()).norm(),
              1e-9);
  }
  EXPECT_NEAR(back.ComputeMeanReprojectionError(), ours.ComputeMeanReprojectionError(), 1e-9);
}

}  // namespace
}  // namespace mvr
