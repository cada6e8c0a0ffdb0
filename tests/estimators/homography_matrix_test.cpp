#include "mvr/estimators/homography_matrix.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "two_view_test_problem.h"

namespace mvr {
namespace {

using test::MakePixelProblem;
using test::ProjectiveDistance;
using test::SceneKind;

TEST(Homography, FourPointSolvesNoiseFreeInstances) {
  Rng rng(21);
  const int kTrials = 2000;
  int solved = 0;
  for (int t = 0; t < kTrials; ++t) {
    const auto p = MakePixelProblem(&rng, 4, t % 2 ? SceneKind::kPlanar : SceneKind::kRotation);
    std::vector<Eigen::Matrix3d> models;
    HomographyFourPointEstimator::Estimate(p.x1, p.x2, &models);
    solved += models.size() == 1 && ProjectiveDistance(models[0], TrueHomography(p)) < 1e-6;
  }
  std::printf("four-point: %d of %d noise-free instances solved to 1e-6\n", solved, kTrials);
  EXPECT_GE(solved, 0.99 * kTrials);
}

TEST(Homography, LeastSquaresIsExactOnNoiseFreeData) {
  Rng rng(22);
  for (int t = 0; t < 100; ++t) {
    const auto p = MakePixelProblem(&rng, 5 + t, SceneKind::kPlanar);
    std::vector<Eigen::Matrix3d> models;
    HomographyFourPointEstimator::Estimate(p.x1, p.x2, &models);
    ASSERT_EQ(models.size(), 1u);
    EXPECT_LT(ProjectiveDistance(models[0], TrueHomography(p)), 1e-8);
  }
}

TEST(Homography, CollinearMinimalSampleIsRejected) {
  std::vector<Eigen::Vector2d> x1 = {{0, 0}, {10, 10}, {20, 20}, {5, 40}};
  std::vector<Eigen::Vector2d> x2 = {{1, 2}, {30, 4}, {9, 60}, {70, 70}};
  std::vector<Eigen::Matrix3d> models;
  HomographyFourPointEstimator::Estimate(x1, x2, &models);
  EXPECT_TRUE(models.empty());
  HomographyFourPointEstimator::Estimate(x2, x1, &models);
  EXPECT_TRUE(models.empty());
}

TEST(Homography, SymmetricErrorAddsTheBackwardTransfer) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
  H(0, 2) = 3;                                                    // x2 = x1 + (3, 0)
  std::vector<Eigen::Vector2d> x1 = {{10, 10}}, x2 = {{14, 10}};  // 1 px off both ways
  std::vector<double> r1, r2;
  HomographyFourPointEstimator::Residuals(x1, x2, H, &r1);
  HomographySymmetricEstimator::Residuals(x1, x2, H, &r2);
  EXPECT_NEAR(r1[0], 1.0, 1e-12);
  EXPECT_NEAR(r2[0], 2.0, 1e-12);
}

TEST(Homography, RefineRecoversTheTruthFromAPerturbedStart) {
  Rng rng(23);
  for (bool symmetric : {false, true}) {
    for (int t = 0; t < 20; ++t) {
      const auto p = MakePixelProblem(&rng, 60, SceneKind::kPlanar);
      const Eigen::Matrix3d truth = TrueHomography(p);
      Eigen::Matrix3d H = truth;
      H(0, 2) *= 1.02;
      H(1, 0) += 1e-3 * truth.norm();
      std::vector<double> r0, r1;
      HomographySymmetricEstimator::Residuals(p.x1, p.x2, H, &r0);
      ASSERT_TRUE(RefineHomography(p.x1, p.x2, &H, symmetric, 50, t % 2 == 1 ? 2.0 : 0.0));
      HomographySymmetricEstimator::Residuals(p.x1, p.x2, H, &r1);
      double c0 = 0, c1 = 0;
      for (size_t i = 0; i < r0.size(); ++i) c0 += r0[i], c1 += r1[i];
      EXPECT_LT(c1, 1e-12 * c0) << symmetric;
      EXPECT_LT(ProjectiveDistance(H, truth), 1e-7) << symmetric;
    }
  }
}

TEST(Homography, RansacWithOutliersAndNoise) {
  Rng rng(24);
  for (double outliers : {0.0, 0.5, 0.8}) {
    for (int trial = 0; trial < 10; ++trial) {
      const auto p = MakePixelProblem(&rng, 300, SceneKind::kPlanar, 0.5, outliers);
      RansacOptions o;
      o.max_error = 2.0;
      o.random_seed = trial;
      const auto report = EstimateHomography(p.x1, p.x2, o, trial % 2 == 1);
      ASSERT_TRUE(report.success);
      // The oracle: true inliers within the threshold of the true H (noise in image 1 is magnified
      // by H, so not all of them are).
      std::vector<double> rt;
      HomographySymmetricEstimator::Residuals(p.x1, p.x2, TrueHomography(p), &rt);
      if (trial % 2 == 0)
        HomographyFourPointEstimator::Residuals(p.x1, p.x2, TrueHomography(p), &rt);
      int tp = 0, fp = 0, num_inliers = 0, num_oracle = 0;
      for (size_t i = 0; i < p.x1.size(); ++i) {
        num_inliers += p.inlier[i];
        num_oracle += p.inlier[i] && rt[i] <= 4.0;
        if (report.inlier_mask[i]) (p.inlier[i] ? tp : fp)++;
      }
      EXPECT_GT(tp, 0.9 * num_oracle) << outliers;
      EXPECT_LT(fp, 0.02 * (p.x1.size() - num_inliers) + 2) << outliers;
      // Transfer error against the noise-free truth on a grid, compared with the oracle (least
      // squares on the true inliers, started from the truth).
      std::vector<Eigen::Vector2d> i1, i2;
      for (size_t i = 0; i < p.x1.size(); ++i) {
        if (p.inlier[i]) i1.push_back(p.x1[i]), i2.push_back(p.x2[i]);
      }
      Eigen::Matrix3d oracle = TrueHomography(p);
      ASSERT_TRUE(RefineHomography(i1, i2, &oracle, trial % 2 == 1, 50));
      const Eigen::Matrix3d Ht = TrueHomography(p);
      double max_err = 0, max_oracle = 0;
      for (double x : {50.0, 320.0, 600.0}) {
        for (double y : {50.0, 240.0, 430.0}) {
          const Eigen::Vector2d b = (Ht * Eigen::Vector3d(x, y, 1)).hnormalized();
          const Eigen::Vector2d a = (report.model * Eigen::Vector3d(x, y, 1)).hnormalized();
          const Eigen::Vector2d o = (oracle * Eigen::Vector3d(x, y, 1)).hnormalized();
          max_err = std::max(max_err, (a - b).norm());
          max_oracle = std::max(max_oracle, (o - b).norm());
        }
      }
      EXPECT_LT(max_err, 3.0 * max_oracle + 0.5)
          << "px, outliers " << outliers << " trials " << report.num_trials << " inliers "
          << report.num_inliers << " of " << num_oracle;
    }
  }
}

TEST(Homography, DecompositionContainsTheTruePoseAndPlane) {
  Rng rng(25);
  for (int t = 0; t < 200; ++t) {
    const auto p = MakePixelProblem(&rng, 30, SceneKind::kPlanar);
    const Eigen::Matrix3d Hn = p.K2.inverse() * TrueHomography(p) * p.K1;
    const double scale = (t % 2 ? 1.0 : -1.0) * rng.Uniform(0.1, 10);
    const std::vector<HomographyDecomposition> decs =
        DecomposeHomographyMatrix(scale > 0 ? Hn * scale : Eigen::Matrix3d(Hn * -scale));
    ASSERT_EQ(decs.size(), 4u);
    const Eigen::Vector3d true_n = p.plane_normal.normalized();
    const Eigen::Vector3d true_t = p.cam2_from_cam1.translation * p.plane_normal.norm();
    bool found = false;
    for (const auto& d : decs) {
      EXPECT_NEAR(d.R.determinant(), 1.0, 1e-9);
      EXPECT_LT((d.R * d.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
      // Every decomposition reproduces Hn up to a positive scale.
      const Eigen::Matrix3d back = d.R + d.t * d.n.transpose();
      EXPECT_LT((back / back.norm() - Hn / Hn.norm()).norm(), 1e-9);
      found |= (d.R - p.cam2_from_cam1.rotation.toRotationMatrix()).norm() < 1e-8 &&
               (d.t - true_t).norm() < 1e-8 && (d.n - true_n).norm() < 1e-8;
    }
    EXPECT_TRUE(found) << t;
    // The correspondences single out a pose that puts all of them in front and explains Hn.
    std::vector<Eigen::Vector2d> n1, n2;
    for (size_t i = 0; i < p.x1.size(); ++i) {
      n1.push_back((p.K1.inverse() * p.x1[i].homogeneous()).hnormalized());
      n2.push_back((p.K2.inverse() * p.x2[i].homogeneous()).hnormalized());
    }
    Rigid3d pose;
    Eigen::Vector3d normal;
    EXPECT_EQ(PoseFromHomographyMatrix(Hn * scale, n1, n2, &pose, &normal), 30);
    const Eigen::Matrix3d back = HomographyFromPlane(pose, normal);
    EXPECT_LT(ProjectiveDistance(back, Hn), 1e-9);
  }
}

TEST(Homography, PureRotationHasNoTranslation) {
  Rng rng(26);
  const auto p = MakePixelProblem(&rng, 20, SceneKind::kRotation);
  const Eigen::Matrix3d Hn = p.K2.inverse() * TrueHomography(p) * p.K1;
  std::vector<Eigen::Vector2d> n1, n2;
  for (size_t i = 0; i < p.x1.size(); ++i) {
    n1.push_back((p.K1.inverse() * p.x1[i].homogeneous()).hnormalized());
    n2.push_back((p.K2.inverse() * p.x2[i].homogeneous()).hnormalized());
  }
  Rigid3d pose;
  EXPECT_EQ(PoseFromHomographyMatrix(Hn, n1, n2, &pose), 20);
  EXPECT_LT(pose.translation.norm(), 1e-6);
  EXPECT_LT(RotationDistanceDeg(pose.rotation, p.cam2_from_cam1.rotation), 1e-6);
}

}  // namespace
}  // namespace mvr
