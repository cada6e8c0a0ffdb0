// Feature metrics (eval/feature_metrics.h) on a textured plane seen by two cameras, where the
// true mapping is a known homography, and the repeatability of every backend on it.
#include "mvr/eval/feature_metrics.h"

#include <gtest/gtest.h>

#include <limits>

#include "feature_test_images.h"
#include "mvr/features/extraction.h"
#include "plane_pair.h"

namespace mvr {
namespace {

using test::MakePlanePair;
using test::PlanePair;

TEST(FeatureMetrics, TransferFollowsTheHomography) {
  const PlanePair p = MakePlanePair(8.0, Eigen::Vector3d(-0.4, 0.05, 0.3), 1);
  int checked = 0;
  for (double y = 10.5; y < 240; y += 23) {
    for (double x = 10.5; x < 320; x += 29) {
      Eigen::Vector2d t;
      double scale = 0;
      const Eigen::Vector2d h = test::ApplyH(p.H, x, y);
      const bool inside = h.x() >= 2 && h.y() >= 2 && h.x() < 318 && h.y() < 238;
      const bool ok = TransferPixel(p.v1, p.v2, Eigen::Vector2d(x, y), 0.02, &t, &scale);
      if (!inside) continue;
      ASSERT_TRUE(ok) << x << " " << y;
      EXPECT_LT((t - h).norm(), 1e-6);
      EXPECT_GT(scale, 0.8);
      EXPECT_LT(scale, 1.25);
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
  // Off the image, or onto a part of view 2 that sees something else: not covisible.
  BitmapF far_depth = p.depth2;
  for (float& d : far_depth.data) d = 20.f;  // view 2 sees a wall in front of the plane
  const FeatureEvalView occluded{p.camera, p.cam2_from_world, &far_depth};
  Eigen::Vector2d t;
  EXPECT_FALSE(TransferPixel(p.v1, occluded, Eigen::Vector2d(160, 120), 0.02, &t));
  EXPECT_FALSE(TransferPixel(p.v1, p.v2, Eigen::Vector2d(-5, 120), 0.02, &t));
}

TEST(FeatureMetrics, IdenticalViewsScorePerfectly) {
  const PlanePair p = MakePlanePair(0.0, Eigen::Vector3d::Zero(), 2);
  const FeatureSet f = ExtractFeatures(p.image1, FeatureOptions());
  ASSERT_GT(f.keypoints.size(), 100u);
  const FeaturePairMetrics m =
      EvaluateFeaturePair(f.keypoints, f.descriptors, p.v1, f.keypoints, f.descriptors, p.v1);
  EXPECT_EQ(m.num_covisible1, static_cast<int>(f.keypoints.size()));
  EXPECT_DOUBLE_EQ(m.repeatability, 1.0);
  EXPECT_GT(m.num_matches, 0.8 * f.keypoints.size());
  EXPECT_DOUBLE_EQ(m.matching_score, 1.0);
}

TEST(FeatureMetrics, ShuffledFeaturesScoreZero) {
  // The descriptors of view 2 are moved to random places: nothing repeats, nothing is correct.
  const PlanePair p = MakePlanePair(0.0, Eigen::Vector3d::Zero(), 3);
  const FeatureSet f = ExtractFeatures(p.image1, FeatureOptions());
  std::vector<Keypoint> moved = f.keypoints;
  for (Keypoint& k : moved) {
    k.x = std::fmod(k.x + 97.f, 320.f);
    k.y = std::fmod(k.y + 61.f, 240.f);
  }
  const FeaturePairMetrics m =
      EvaluateFeaturePair(f.keypoints, f.descriptors, p.v1, moved, f.descriptors, p.v1);
  EXPECT_LT(m.repeatability, 0.1);
  EXPECT_EQ(m.num_correct_matches, 0);
}

TEST(FeatureMetrics, RepeatabilityOnAPlaneAboveMeasuredLevels) {
  const PlanePair p = MakePlanePair(10.0, Eigen::Vector3d(-0.5, 0.05, 0.25), 4);
  // Thresholds from the measured values (repeatability / matching score: sift 0.900 / 0.998,
  // opencv-sift 0.846 / 0.989, harris 0.867 / 0.981), with margin.
  const struct {
    const char* detector;
    double repeatability, matching_score;
  } kCases[] = {{"sift", 0.75, 0.95}, {"opencv-sift", 0.75, 0.95}, {"harris", 0.75, 0.95}};
  for (const auto& c : kCases) {
    FeatureOptions o;
    o.detector = c.detector;
    const FeatureSet f1 = ExtractFeatures(p.image1, o);
    const FeatureSet f2 = ExtractFeatures(p.image2, o);
    const FeaturePairMetrics m =
        EvaluateFeaturePair(f1.keypoints, f1.descriptors, p.v1, f2.keypoints, f2.descriptors, p.v2);
    std::printf("%s: repeatability %.3f matching score %.3f correct %d (kp %d %d)\n", c.detector,
                m.repeatability, m.matching_score, m.num_correct_matches, m.num_keypoints1,
                m.num_keypoints2);
    EXPECT_GT(m.repeatability, c.repeatability) << c.detector;
    EXPECT_GT(m.matching_score, c.matching_score) << c.detector;
    EXPECT_GT(m.num_correct_matches, 100) << c.detector;
  }
}

}  // namespace
}  // namespace mvr
