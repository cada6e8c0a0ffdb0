#include "mvr/estimators/similarity.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"

namespace mvr {
namespace {

const Sim3d kTruth(2.5,
                   Eigen::Quaterniond(Eigen::AngleAxisd(0.8,
                                                        Eigen::Vector3d(1, -2, 0.5).normalized())),
                   Eigen::Vector3d(10, -3, 7));

TEST(Sim3, RecoversAKnownTransformFromNoisyPointsWithinTheNoise) {
  Rng rng(1);
  for (double noise : {0.0, 1e-3, 1e-2}) {
    std::vector<Eigen::Vector3d> src, dst;
    for (int i = 0; i < 200; ++i) {
      src.emplace_back(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-1, 1));
      dst.push_back(kTruth * src.back() +
                    noise * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()));
    }
    Sim3d est;
    ASSERT_TRUE(EstimateSim3(src, dst, &est));
    // Expected error of a least-squares fit over 200 points: about noise / sqrt(200).
    const double tol = 1e-9 + 5 * noise / std::sqrt(200.0);
    EXPECT_NEAR(est.scale, kTruth.scale, tol * kTruth.scale / 5.0 + 1e-12);
    EXPECT_LT(RotationDistanceDeg(est.rotation, kTruth.rotation) * M_PI / 180, tol);
    EXPECT_LT((est.translation - kTruth.translation).norm(), 10 * tol);
  }
}

TEST(Sim3, CollinearAndTooFewPointsAreRejected) {
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 10; ++i) {
    src.emplace_back(i, 2 * i, 3 * i);
    dst.push_back(kTruth * src.back());
  }
  Sim3d est;
  EXPECT_FALSE(EstimateSim3(src, dst, &est));
  EXPECT_FALSE(EstimateSim3({src[0], src[1]}, {dst[0], dst[1]}, &est));
}

TEST(Sim3, RobustAlignmentIgnoresOutlierPoints) {
  Rng rng(2);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 100; ++i) {
    src.emplace_back(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-5, 5));
    Eigen::Vector3d d = kTruth * src.back();
    if (i % 4 == 0) d += Eigen::Vector3d(rng.Uniform(5, 20), 0, 0);  // 25% gross outliers
    dst.push_back(d);
  }
  Sim3d plain;
  ASSERT_TRUE(EstimateSim3(src, dst, &plain));
  RansacOptions o;
  o.max_error = 0.01;
  const RansacReport<Sim3d> r = EstimateSim3Robust(src, dst, o);
  ASSERT_TRUE(r.success);
  EXPECT_EQ(r.num_inliers, 75u);
  EXPECT_NEAR(r.model.scale, kTruth.scale, 1e-9);
  EXPECT_GT(std::abs(plain.scale - kTruth.scale), 1e-3) << "the outliers do bend least squares";
}

}  // namespace
}  // namespace mvr
