#include "mvr/features/batch.h"

#include <gtest/gtest.h>

#include <fstream>

#include "mvr/core/random.h"
#include "mvr/io/colmap_features.h"
#include "test_support.h"

namespace mvr {
namespace {

// The share of pixels a keypoint mark changed.
double MarkedShare(const BitmapU8& before, const BitmapU8& after) {
  size_t marked = 0;
  for (int y = 0; y < after.height; ++y) {
    for (int x = 0; x < after.width; ++x) {
      if (after(x, y, 0) != before(x, y) || after(x, y, 1) != before(x, y)) ++marked;
    }
  }
  return static_cast<double>(marked) / (static_cast<double>(after.width) * after.height);
}

TEST(FeatureBatch, DrawKeypointsDrawsABoundedSeededSample) {
  const BitmapU8 image(640, 480, 1, 40);
  std::vector<Keypoint> keypoints;
  Rng rng(5);
  for (int i = 0; i < 6000; ++i) {
    Keypoint k;
    k.x = static_cast<float>(rng.Uniform(0, 640));
    k.y = static_cast<float>(rng.Uniform(0, 480));
    k.scale = static_cast<float>(rng.Uniform(1, 6));
    keypoints.push_back(k);
  }
  const BitmapU8 sampled = DrawKeypoints(image, keypoints);  // kDefaultMaxDrawnKeypoints
  const BitmapU8 all = DrawKeypoints(image, keypoints, 6000);
  ASSERT_EQ(sampled.channels, 3);
  // The sample marks a small part of the image, all 6,000 cover most of it.
  const double share = MarkedShare(image, sampled), all_share = MarkedShare(image, all);
  EXPECT_GT(share, 0.01);
  EXPECT_LT(share, 0.15);
  EXPECT_GT(all_share, 0.4);
  EXPECT_EQ(MarkedShare(image, DrawKeypoints(image, keypoints, 0)), 0.0);
  // Deterministic for a seed, another sample for another seed.
  EXPECT_EQ(DrawKeypoints(image, keypoints).data, sampled.data);
  EXPECT_NE(DrawKeypoints(image, keypoints, kDefaultMaxDrawnKeypoints, 1).data, sampled.data);
}

TEST(FeatureBatch, ColmapTextRejectsMalformedFiles) {
  test::TempDir dir;
  std::ofstream(dir.File("bad.txt")) << "2 64\n";
  EXPECT_THROW(ReadColmapFeatureText(dir.File("bad.txt")), InputError);
  std::ofstream(dir.File("short.txt")) << "1 128\n1 2 3 4 5\n";
  EXPECT_THROW(ReadColmapFeatureText(dir.File("short.txt")), InputError);
}

}  // namespace
}  // namespace mvr
