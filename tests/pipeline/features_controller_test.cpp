#include "mvr/pipeline/features_controller.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "feature_test_images.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_features.h"
#include "mvr/io/feature_file.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(FeaturesController, CorruptImageIsSkippedAndTheRunGoesOn) {
  test::TempDir dir;
  const std::string images = dir.File("images");
  std::filesystem::create_directories(images + "/sub");
  WriteBitmap(images + "/a.png", test::MakeBlobTexture(160, 120, 1));
  WriteBitmap(images + "/sub/b.png", test::MakeBlobTexture(160, 120, 2));
  std::ofstream(images + "/broken.png") << "not a png";
  const Workspace ws(dir.File("ws"), WorkspaceInput::Below(dir.path()));
  FeatureExtractionOptions o;
  o.export_colmap_dir = dir.File("colmap");
  o.debug_image = "a.png";
  o.num_threads = 2;
  const FeatureExtractionReport r = ExtractWorkspaceFeatures(ws, o);
  ASSERT_EQ(r.images.size(), 3u);
  EXPECT_EQ(r.num_succeeded, 2);
  EXPECT_EQ(r.num_failed, 1);
  EXPECT_EQ(r.images[1].name, "broken.png");
  EXPECT_FALSE(r.images[1].success);
  EXPECT_NE(r.images[1].error.find("broken.png"), std::string::npos) << r.images[1].error;
  for (const std::string name : {"a.png", "sub/b.png"}) {
    const FeatureSet f = ReadFeatureFile(dir.File("ws/features/" + name + ".feat"));
    EXPECT_GT(f.keypoints.size(), 20u);
    EXPECT_EQ(f.detector, "sift");
    const FeatureSet c = ReadColmapFeatureText(dir.File("colmap/" + name + ".txt"));
    ASSERT_EQ(c.keypoints.size(), f.keypoints.size());
    for (size_t i = 0; i < f.keypoints.size(); ++i) {
      EXPECT_FLOAT_EQ(c.keypoints[i].x, f.keypoints[i].x);
      EXPECT_FLOAT_EQ(c.keypoints[i].orientation, f.keypoints[i].orientation);
    }
    EXPECT_EQ(c.descriptors, f.descriptors);
  }
  const BitmapU8 debug = ReadBitmap(dir.File("ws/features/debug/a.png.png"));
  EXPECT_EQ(debug.channels, 3);
  EXPECT_EQ(debug.width, 160);
}

TEST(FeaturesController, SymlinkLoopAndOversizedImageAreSkippedImages) {
  test::TempDir dir;
  const std::string images = dir.File("images");
  std::filesystem::create_directories(images);
  WriteBitmap(images + "/a.png", test::MakeBlobTexture(160, 120, 1));
  WriteBitmap(images + "/big.png", test::MakeBlobTexture(200, 150, 2));
  std::filesystem::create_symlink("loop.png", images + "/loop.png");  // points at itself
  const Workspace ws(dir.File("ws"), WorkspaceInput::Below(dir.path()));
  FeatureExtractionOptions o;
  o.num_threads = 1;
  o.max_image_pixels = 160 * 120;  // a.png passes, big.png does not
  const FeatureExtractionReport r = ExtractWorkspaceFeatures(ws, o);
  ASSERT_EQ(r.images.size(), 3u);
  EXPECT_EQ(r.num_succeeded, 1);
  EXPECT_EQ(r.num_failed, 2);
  EXPECT_TRUE(r.images[0].success);
  EXPECT_EQ(r.images[1].name, "big.png");
  EXPECT_NE(r.images[1].error.find("over the limit of 19200 pixels"), std::string::npos)
      << r.images[1].error;
  EXPECT_EQ(r.images[2].name, "loop.png");
  EXPECT_NE(r.images[2].error.find("unreadable folder entry"), std::string::npos)
      << r.images[2].error;
  EXPECT_TRUE(std::filesystem::exists(dir.File("ws/features/a.png.feat")));
}

TEST(FeaturesController, NoImageFolderIsAnInputError) {
  test::TempDir dir;
  const Workspace ws(dir.File("ws"));
  EXPECT_THROW(ExtractWorkspaceFeatures(ws, FeatureExtractionOptions()), InputError);
}

}  // namespace
}  // namespace mvr
