#include "mvr/hull/silhouette.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "analytic_scenes.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

size_t CountObject(const BitmapU8& m) {
  size_t n = 0;
  for (uint8_t v : m.data) n += v != 0;
  return n;
}

TEST(Silhouette, ThresholdOnGrey) {
  BitmapU8 img(10, 4, 3, 0);
  for (int x = 5; x < 10; ++x)
    for (int y = 0; y < 4; ++y) img(x, y, 0) = img(x, y, 1) = img(x, y, 2) = 200;
  img(0, 0, 1) = 60;  // grey 0.138: below 0.19
  const BitmapU8 m = ThresholdSilhouette(img, 0.19, false);
  EXPECT_EQ(CountObject(m), 20u);
  EXPECT_EQ(m(0, 0), 0);
  EXPECT_EQ(m(7, 2), 255);
  EXPECT_EQ(CountObject(ThresholdSilhouette(img, 0.19, true)), 20u);
}

TEST(Silhouette, BackgroundSubtraction) {
  BitmapU8 bg(8, 8, 3, 100), img = bg;
  img(2, 3, 1) = 160;  // differs by 60/255 = 0.235
  img(5, 5, 0) = 110;  // 0.04: noise
  const BitmapU8 m = BackgroundSilhouette(img, bg, 0.1);
  EXPECT_EQ(CountObject(m), 1u);
  EXPECT_EQ(m(2, 3), 255);
}

TEST(Silhouette, MorphologyClosesGapsAndGrowsNetDilation) {
  // Two blocks separated by a 2-pixel gap: dilation 3 then erosion 2 bridges the gap and leaves
  // the outline one pixel larger (net dilation of 1).
  BitmapU8 m(40, 20, 1, 0);
  for (int y = 5; y < 15; ++y) {
    for (int x = 5; x < 15; ++x) m(x, y) = 255;
    for (int x = 17; x < 27; ++x) m(x, y) = 255;
  }
  CleanSilhouette(3, 2, &m);
  EXPECT_EQ(m(15, 10), 255);
  EXPECT_EQ(m(16, 10), 255);
  EXPECT_EQ(m(4, 10), 255);  // grown by one
  EXPECT_EQ(m(3, 10), 0);
  // An isolated speck disappears under erode > dilate.
  BitmapU8 s(20, 20, 1, 0);
  s(10, 10) = 255;
  CleanSilhouette(1, 3, &s);
  EXPECT_EQ(CountObject(s), 0u);
}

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
