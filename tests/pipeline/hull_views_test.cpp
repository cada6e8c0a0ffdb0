// The hull stage's views read from mask and image files (pipeline/hull_views.h).
#include "mvr/pipeline/hull_views.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "../hull/analytic_scenes.h"
#include "mvr/core/error.h"
#include "mvr/io/bitmap_io.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

using test::CountObject;

class HullInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = Reconstruction();
    const Camera cam = Camera::Create(1, CameraModelId::kPinhole, 100, 64, 48);
    model_.AddCamera(cam);
    const auto centers = test::SphereCameraCenters(3, 4.0);
    for (int i = 0; i < 3; ++i) {
      Image im;
      im.image_id = i + 1;
      im.camera_id = 1;
      im.name = "img" + std::to_string(i) + ".jpg";
      model_.AddImage(im);
      model_.RegisterImage(im.image_id, test::LookAtOrigin(centers[i]));
    }
    fs::create_directories(dir_.File("masks"));
  }
  BitmapU8 Mask(int w = 64, int h = 48) {
    BitmapU8 m(w, h, 1, 0);
    m(30, 20) = 255;
    return m;
  }
  test::TempDir dir_;
  Reconstruction model_;
};

TEST_F(HullInputTest, MasksByNameOrNamePng) {
  WriteBitmap(dir_.File("masks/img0.jpg.png"), Mask());
  WriteBitmap(dir_.File("masks/img1.jpg.png"), Mask());
  // img2.jpg: exact name (written as PNG data under the image's own name).
  WriteBitmap(dir_.File("masks/img2.png"), Mask());
  fs::rename(dir_.File("masks/img2.png"), dir_.File("masks/img2.jpg"));
  EXPECT_EQ(FindMaskPath(dir_.File("masks"), "img0.jpg"), dir_.File("masks/img0.jpg.png"));
  EXPECT_EQ(FindMaskPath(dir_.File("masks"), "img2.jpg"), dir_.File("masks/img2.jpg"));
  EXPECT_EQ(FindMaskPath(dir_.File("masks"), "nothing.jpg"), "");
  std::vector<std::string> warnings;
  const auto views = LoadHullViews(model_, dir_.File("masks"), "", SilhouetteOptions(), &warnings);
  ASSERT_EQ(views.size(), 3u);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(views[1].name, "img1.jpg");
  EXPECT_EQ(CountObject(views[1].silhouette), 1u);
  EXPECT_EQ(views[1].camera.width, 64);
}

TEST_F(HullInputTest, MissingMaskIsSkippedWithWarning) {
  WriteBitmap(dir_.File("masks/img0.jpg.png"), Mask());
  WriteBitmap(dir_.File("masks/img2.jpg.png"), Mask());
  std::vector<std::string> warnings;
  const auto views = LoadHullViews(model_, dir_.File("masks"), "", SilhouetteOptions(), &warnings);
  ASSERT_EQ(views.size(), 2u);
  EXPECT_EQ(views[0].name, "img0.jpg");
  EXPECT_EQ(views[1].name, "img2.jpg");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("img1.jpg"), std::string::npos);
}

TEST_F(HullInputTest, WrongSizeMaskIsAnInputErrorNamingTheFile) {
  WriteBitmap(dir_.File("masks/img0.jpg.png"), Mask());
  WriteBitmap(dir_.File("masks/img1.jpg.png"), Mask(48, 64));
  WriteBitmap(dir_.File("masks/img2.jpg.png"), Mask());
  try {
    LoadHullViews(model_, dir_.File("masks"), "", SilhouetteOptions(), nullptr);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir_.File("masks/img1.jpg.png"));
    EXPECT_NE(std::string(e.what()).find("img1.jpg.png"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("48x64"), std::string::npos) << e.what();
  }
}

TEST_F(HullInputTest, SilhouettesFromImages) {
  fs::create_directories(dir_.File("images"));
  for (int i = 0; i < 3; ++i) {
    BitmapU8 img(64, 48, 3, 10);
    for (int y = 10; y < 30; ++y)
      for (int x = 20; x < 40; ++x) img(x, y, 0) = img(x, y, 1) = img(x, y, 2) = 220;
    if (i != 1) WriteBitmap(dir_.File("images/img" + std::to_string(i) + ".jpg.png"), img);
  }
  // The model's names end in .jpg: write the files under those names.
  for (int i : {0, 2})
    fs::rename(dir_.File("images/img" + std::to_string(i) + ".jpg.png"),
               dir_.File("images/img" + std::to_string(i) + ".jpg"));
  SilhouetteOptions o;
  o.source = SilhouetteSource::kThreshold;
  o.threshold = 0.5;
  o.dilate_px = 2;
  o.erode_px = 2;
  std::vector<std::string> warnings;
  const auto views = LoadHullViews(model_, "", dir_.File("images"), o, &warnings);
  ASSERT_EQ(views.size(), 2u);
  EXPECT_EQ(warnings.size(), 1u);
  // JPEG-free PNG data: the square survives exactly (closing does not change a convex blob).
  EXPECT_EQ(CountObject(views[0].silhouette), 400u);
}

}  // namespace
}  // namespace mvr
