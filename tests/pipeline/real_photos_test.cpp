// Real photographs in the test suite: 16 frames of the TUM RGB-D office sequence (committed under
// tests/data, CC BY 4.0) through `mvrecon reconstruct` with TUM's intrinsics, scored against the
// motion-capture poses. COLMAP 4.2 reaches 16/16 at 0.44 deg median rotation error on these
// frames (incremental; 0.49 deg global); the bound leaves room for the ground truth's own noise.
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/eval/pose_metrics.h"
#include "mvr/io/colmap_model.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(RealPhotos, TumOfficeFramesRegisterAsAccuratelyAsColmap) {
  const std::string data = test::SourceDir() + "/tests/data/tum-fr3-long-office";
  test::TempDir dir;
  const std::string ws = dir.File("ws");
  std::string log;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q reconstruct " + data + " --out " + ws +
                                 " --skip stereo,hull --threads 2 --camera-model PINHOLE "
                                 "--camera-params 535.4,539.2,320.1,247.6 2>&1",
                             &log),
            0)
      << log;
  // The images are read in place: nothing is written into the source folder.
  EXPECT_FALSE(std::filesystem::exists(data + "/sparse"));
  const Reconstruction gt = ReadColmapText(data + "/gt");
  const Reconstruction model = ReadColmapText(ws + "/sparse/0");
  const ModelComparison c = CompareModels(gt, model);
  std::printf("[ accuracy ] TUM office frames:\n%s\n", FormatModelComparison(c, false).c_str());
  EXPECT_EQ(c.num_registered, 16u);
  EXPECT_LT(c.rotation_error_deg.median, 0.55);
  EXPECT_LT(c.center_error_rel.median, 0.004);
  EXPECT_LT(model.ComputeMeanReprojectionError(), 0.6);
  // Points of three or more views only (two-view tracks are not triangulated, as in COLMAP,
  // which keeps about 1,800 points of 4.05 views here).
  EXPECT_GT(model.NumPoints3D(), 1400u);
  EXPECT_GT(model.ComputeMeanTrackLength(), 3.8);
}

}  // namespace
}  // namespace mvr
