#include "mvr/hull/silhouette.h"

#include <gtest/gtest.h>

#include "analytic_scenes.h"

namespace mvr {
namespace {

using test::CountObject;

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

}  // namespace
}  // namespace mvr
