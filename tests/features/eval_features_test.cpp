// `mvrecon eval-features` end to end on a dataset in the synth layout made from two views of a
// textured plane (images/, gt/ COLMAP model, gt/depth/STEM.pfm).
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/reconstruction.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "plane_pair.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(EvalFeatures, RunsEveryBackendSideBySide) {
  test::TempDir dir;
  const test::PlanePair p = test::MakePlanePair(10.0, Eigen::Vector3d(-0.5, 0.05, 0.25), 4);
  std::filesystem::create_directories(dir.File("images"));
  WriteBitmap(dir.File("images/0000.png"), p.image1);
  WriteBitmap(dir.File("images/0001.png"), p.image2);
  WritePfm(dir.File("gt/depth/0000.pfm"), p.depth1);
  WritePfm(dir.File("gt/depth/0001.pfm"), p.depth2);
  Reconstruction gt;
  gt.AddCamera(p.camera);
  for (image_t id : {1u, 2u}) {
    Image image;
    image.image_id = id;
    image.camera_id = p.camera.camera_id;
    image.name = id == 1 ? "0000.png" : "0001.png";
    gt.AddImage(image);
    gt.RegisterImage(id, id == 1 ? Rigid3d() : p.cam2_from_world);
  }
  WriteColmapText(dir.File("gt"), gt);
  std::string out;
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q eval-features " + dir.path() +
                                 " --detectors sift,opencv-sift,harris --json",
                             &out),
            0)
      << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  ASSERT_EQ(j["pairs"].size(), 1u);
  ASSERT_EQ(j["detectors"].size(), 3u);
  for (const auto& d : j["detectors"]) {
    EXPECT_GT(d["repeatability"].get<double>(), 0.75) << d["detector"];
    EXPECT_GT(d["matching_score"].get<double>(), 0.95) << d["detector"];
    EXPECT_GT(d["correct_matches"].get<double>(), 100) << d["detector"];
    EXPECT_GT(d["ms_per_image"].get<double>(), 0.0);
  }
  // The table form names every backend.
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() + " -q eval-features " + dir.path() +
                                 " --detectors sift,harris",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("harris"), std::string::npos) << out;
  EXPECT_NE(out.find("repeatability"), std::string::npos) << out;
}

}  // namespace
}  // namespace mvr
