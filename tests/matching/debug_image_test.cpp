#include "mvr/matching/debug_image.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"

namespace mvr {
namespace {

// Pixels whose colour is that of the inlier lines (green well above red and blue) and that of the
// outlier lines (red well above green and blue); the grey background is neither.
void CountLineColours(const BitmapU8& img, size_t* green, size_t* red) {
  *green = *red = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const int r = img(x, y, 0), g = img(x, y, 1), b = img(x, y, 2);
      if (g - r > 60 && g - b > 60) ++*green;
      if (r - g > 60 && r - b > 60) ++*red;
    }
  }
}

struct PairWithOutliers {
  BitmapU8 image1{400, 300, 1, 128}, image2{400, 300, 1, 128};
  std::vector<Keypoint> k1, k2;
  FeatureMatches raw, inliers;
  PairWithOutliers(int num_matches, int num_inliers) {
    Rng rng(3);
    for (int i = 0; i < num_matches; ++i) {
      Keypoint a, b;
      a.x = static_cast<float>(rng.Uniform(0, 400));
      a.y = static_cast<float>(rng.Uniform(0, 300));
      b.x = static_cast<float>(rng.Uniform(0, 400));
      b.y = static_cast<float>(rng.Uniform(0, 300));
      k1.push_back(a);
      k2.push_back(b);
      FeatureMatch m;
      m.idx1 = m.idx2 = static_cast<point2D_t>(i);
      raw.push_back(m);
      if (i < num_inliers) inliers.push_back(m);
    }
  }
};

TEST(DrawMatches, SamplesAtMostMaxLinesInTwoColours) {
  // 6,000 putative matches, 4,500 of them inliers: a sample of 200 lines, both kinds drawn.
  const PairWithOutliers pair(6000, 4500);
  MatchDrawingOptions options;
  options.max_lines = 200;
  const MatchPicture p =
      DrawMatches(pair.image1, pair.image2, pair.k1, pair.k2, pair.raw, pair.inliers, options);
  EXPECT_EQ(p.num_inliers, 4500);
  EXPECT_EQ(p.num_outliers, 1500);
  EXPECT_EQ(p.drawn_inliers + p.drawn_outliers, 200);
  EXPECT_EQ(p.drawn_outliers, 50);  // in proportion
  ASSERT_EQ(p.image.width, 800);
  ASSERT_EQ(p.image.height, 300);
  size_t green = 0, red = 0;
  CountLineColours(p.image, &green, &red);
  EXPECT_GT(green, 1000u);
  EXPECT_GT(red, 500u);
  // Readable: a sample of lines leaves most of the picture as it was; all 6,000 would not.
  const size_t pixels = static_cast<size_t>(p.image.width) * p.image.height;
  EXPECT_LT(green + red, pixels / 3);
  options.max_lines = 6000;
  const MatchPicture all =
      DrawMatches(pair.image1, pair.image2, pair.k1, pair.k2, pair.raw, pair.inliers, options);
  EXPECT_EQ(all.drawn_inliers + all.drawn_outliers, 6000);
  size_t all_green = 0, all_red = 0;
  CountLineColours(all.image, &all_green, &all_red);
  EXPECT_GT(all_green + all_red, 2 * (green + red));

  // Seeded: the same seed draws the same picture, another seed another one.
  options.max_lines = 200;
  EXPECT_EQ(DrawMatches(pair.image1, pair.image2, pair.k1, pair.k2, pair.raw, pair.inliers, options)
                .image.data,
            p.image.data);
  options.seed = 9;
  EXPECT_NE(DrawMatches(pair.image1, pair.image2, pair.k1, pair.k2, pair.raw, pair.inliers, options)
                .image.data,
            p.image.data);
}

TEST(DrawMatches, FewOutliersStillShowAndNoneDrawNoRed) {
  // 20 outliers among 5,000 matches: a tenth of the lines is theirs to take (all 20 here).
  const PairWithOutliers few(5000, 4980);
  const MatchPicture p =
      DrawMatches(few.image1, few.image2, few.k1, few.k2, few.raw, few.inliers, {});
  EXPECT_EQ(p.num_outliers, 20);
  EXPECT_EQ(p.drawn_outliers, 20);
  EXPECT_EQ(p.drawn_inliers, 180);
  size_t green = 0, red = 0;
  CountLineColours(p.image, &green, &red);
  EXPECT_GT(red, 0u);
  // Only inliers: no red pixel; only outliers (verification failed): no green one.
  const PairWithOutliers clean(300, 300);
  CountLineColours(
      DrawMatches(clean.image1, clean.image2, clean.k1, clean.k2, clean.raw, clean.inliers, {})
          .image,
      &green, &red);
  EXPECT_GT(green, 0u);
  EXPECT_EQ(red, 0u);
  const MatchPicture failed =
      DrawMatches(clean.image1, clean.image2, clean.k1, clean.k2, clean.raw, {}, {});
  EXPECT_EQ(failed.drawn_outliers, 200);
  CountLineColours(failed.image, &green, &red);
  EXPECT_EQ(green, 0u);
  EXPECT_GT(red, 0u);
}

}  // namespace
}  // namespace mvr
