#include "mvr/estimators/fundamental_matrix.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "estimators/fundamental_matrix_cost.h"
#include "estimators/homography_matrix_cost.h"
#include "jacobian_check.h"
#include "mvr/estimators/essential_matrix.h"
#include "two_view_test_problem.h"

namespace mvr {
namespace {

using test::MakePixelProblem;
using test::ProjectiveDistance;
using test::SceneKind;

TEST(FundamentalMatrix, SevenPointSolvesNoiseFreeInstances) {
  // The minimal solver alone (PoseLib-style): share of random noise-free instances where one of
  // the returned solutions equals the true F to 1e-6 (unit Frobenius norm, up to sign).
  Rng rng(11);
  const int kTrials = 2000;
  int solved = 0;
  for (int t = 0; t < kTrials; ++t) {
    const auto p = MakePixelProblem(&rng, 7, SceneKind::kGeneral);
    std::vector<Eigen::Matrix3d> models;
    FundamentalMatrixSevenPointEstimator::Estimate(p.x1, p.x2, &models);
    EXPECT_LE(models.size(), 3u);
    double best = 1e9;
    for (const auto& F : models) best = std::min(best, ProjectiveDistance(F, TrueFundamental(p)));
    solved += best < 1e-6;
  }
  RecordProperty("share_solved", std::to_string(double(solved) / kTrials));
  std::printf("seven-point: %d of %d noise-free instances solved to 1e-6\n", solved, kTrials);
  EXPECT_GE(solved, 0.99 * kTrials);
}

TEST(FundamentalMatrix, SevenPointSolutionsAreRankTwoAndFitTheSample) {
  Rng rng(12);
  for (int t = 0; t < 200; ++t) {
    const auto p = MakePixelProblem(&rng, 7, SceneKind::kGeneral);
    std::vector<Eigen::Matrix3d> models;
    FundamentalMatrixSevenPointEstimator::Estimate(p.x1, p.x2, &models);
    ASSERT_GE(models.size(), 1u);
    for (const auto& F : models) {
      EXPECT_NEAR(F.norm(), 1.0, 1e-12);
      EXPECT_LT(std::abs(F.determinant()), 1e-10);
      std::vector<double> r;
      FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, F, &r);
      for (double v : r) EXPECT_LT(v, 1e-12);
    }
  }
}

TEST(FundamentalMatrix, EightPointSolvesNoiseFreeInstances) {
  Rng rng(13);
  const int kTrials = 1000;
  int solved = 0;
  for (int t = 0; t < kTrials; ++t) {
    const auto p = MakePixelProblem(&rng, 8 + t % 40, SceneKind::kGeneral);
    std::vector<Eigen::Matrix3d> models;
    FundamentalMatrixEightPointEstimator::Estimate(p.x1, p.x2, &models);
    solved += models.size() == 1 && ProjectiveDistance(models[0], TrueFundamental(p)) < 1e-6;
  }
  std::printf("eight-point: %d of %d noise-free instances solved to 1e-6\n", solved, kTrials);
  EXPECT_GE(solved, 0.99 * kTrials);
}

TEST(FundamentalMatrix, EightPointRejectsAPlanarScene) {
  // Points on one plane do not determine F (a family of solutions): no model rather than a guess.
  Rng rng(14);
  const auto p = MakePixelProblem(&rng, 40, SceneKind::kPlanar);
  std::vector<Eigen::Matrix3d> models;
  FundamentalMatrixEightPointEstimator::Estimate(p.x1, p.x2, &models);
  EXPECT_TRUE(models.empty());
}

TEST(FundamentalMatrix, DegenerateSamplesGiveNoModelAndNoNaN) {
  std::vector<Eigen::Vector2d> x1(7, Eigen::Vector2d(10, 20)), x2(7, Eigen::Vector2d(30, 40));
  std::vector<Eigen::Matrix3d> models;
  FundamentalMatrixSevenPointEstimator::Estimate(x1, x2, &models);
  for (const auto& F : models) EXPECT_TRUE(F.allFinite());
  FundamentalMatrixEightPointEstimator::Estimate(x1, x2, &models);
  for (const auto& F : models) EXPECT_TRUE(F.allFinite());
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  EXPECT_FALSE(RefineFundamentalMatrix(x1, x2, &F));  // 7 < 8 correspondences
}

TEST(FundamentalMatrix, RefineRecoversTheTruthFromAPerturbedStart) {
  Rng rng(15);
  for (int t = 0; t < 30; ++t) {
    const auto p = MakePixelProblem(&rng, 100, SceneKind::kGeneral);
    const Eigen::Matrix3d truth = TrueFundamental(p);
    // Perturb in normalised space and re-project to rank 2.
    Eigen::Matrix3d F =
        truth.cwiseProduct(Eigen::Matrix3d::Ones() + 1e-2 * Eigen::Matrix3d::Random());
    const Eigen::JacobiSVD<Eigen::Matrix3d> s(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
    F = s.matrixU() *
        Eigen::Vector3d(s.singularValues()(0), s.singularValues()(1), 0).asDiagonal() *
        s.matrixV().transpose();
    std::vector<double> r0, r1;
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, F, &r0);
    ASSERT_TRUE(RefineFundamentalMatrix(p.x1, p.x2, &F, 50, t % 2 == 1 ? 2.0 : 0.0));
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, F, &r1);
    double max_r = 0;
    for (double v : r1) max_r = std::max(max_r, v);
    EXPECT_LT(max_r, 1e-12) << "start " << *std::max_element(r0.begin(), r0.end());
    EXPECT_LT(ProjectiveDistance(F, truth), 1e-6);
    EXPECT_LT(std::abs(F.determinant()), 1e-12);
  }
}

TEST(FundamentalMatrix, RefineLowersTheSampsonCostOfTheEightPointSolution) {
  Rng rng(16);
  for (int t = 0; t < 20; ++t) {
    const auto p = MakePixelProblem(&rng, 200, SceneKind::kGeneral, 1.0);
    std::vector<Eigen::Matrix3d> models;
    FundamentalMatrixEightPointEstimator::Estimate(p.x1, p.x2, &models);
    ASSERT_EQ(models.size(), 1u);
    Eigen::Matrix3d F = models[0];
    std::vector<double> r0, r1;
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, F, &r0);
    ASSERT_TRUE(RefineFundamentalMatrix(p.x1, p.x2, &F));
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, F, &r1);
    double c0 = 0, c1 = 0;
    for (size_t i = 0; i < r0.size(); ++i) c0 += r0[i], c1 += r1[i];
    EXPECT_LE(c1, c0);
    // The Sampson cost of the truth bounds how low a good fit goes (noise 1 px: about n / 2).
    std::vector<double> rt;
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, TrueFundamental(p), &rt);
    double ct = 0;
    for (double v : rt) ct += v;
    EXPECT_LE(c1, 1.0001 * ct);
  }
}

TEST(FundamentalMatrix, RansacFindsTheInliersUnderOutliers) {
  Rng rng(17);
  for (double outliers : {0.0, 0.3, 0.6}) {
    for (int trial = 0; trial < 10; ++trial) {
      const auto p = MakePixelProblem(&rng, 400, SceneKind::kGeneral, 0.5, outliers);
      RansacOptions o;
      o.max_error = 2.0;
      o.random_seed = trial;
      const auto report = EstimateFundamentalMatrix(p.x1, p.x2, o);
      ASSERT_TRUE(report.success);
      int tp = 0, fp = 0, num_inliers = 0;
      for (size_t i = 0; i < p.x1.size(); ++i) {
        num_inliers += p.inlier[i];
        if (report.inlier_mask[i]) (p.inlier[i] ? tp : fp)++;
      }
      EXPECT_GT(tp, 0.9 * num_inliers) << outliers;
      EXPECT_LT(fp, 0.05 * (p.x1.size() - num_inliers) + 2) << outliers;
      // The estimate explains the true inliers about as well as their noise allows.
      std::vector<double> r;
      FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, report.model, &r);
      double sum = 0;
      int cnt = 0;
      for (size_t i = 0; i < r.size(); ++i)
        if (p.inlier[i]) sum += r[i], ++cnt;
      EXPECT_LT(std::sqrt(sum / cnt), 1.0) << "RMS Sampson error of the true inliers, px";
    }
  }
}

TEST(FundamentalMatrix, AgreesWithTheEssentialMatrixOfTheTruePose) {
  Rng rng(18);
  const auto p = MakePixelProblem(&rng, 10, SceneKind::kGeneral);
  const Eigen::Matrix3d F =
      FundamentalFromEssentialMatrix(EssentialMatrixFromPose(p.cam2_from_cam1), p.K1, p.K2);
  EXPECT_LT(ProjectiveDistance(F, TrueFundamental(p)), 1e-12);
}

TEST(FundamentalMatrix, SampsonCostJacobianMatchesFiniteDifferences) {
  Rng rng(17);
  for (double s : {0.0, 2.0}) {
    const auto p = MakePixelProblem(&rng, 30, SceneKind::kGeneral, 1.0);
    const Eigen::Matrix3d T1 = internal::HartleyNormalization(p.x1);
    const Eigen::Matrix3d T2 = internal::HartleyNormalization(p.x2);
    const Eigen::Matrix3d U = internal::RotationFromAxisAngle(Eigen::Vector3d(0.3, -0.2, 0.1));
    const Eigen::Matrix3d V = internal::RotationFromAxisAngle(Eigen::Vector3d(-0.1, 0.4, 0.2));
    internal::FundamentalSampsonCost cost{p.x1, p.x2, T1, T2, U, V, 0.6, {}};
    cost.weights.s2 = s * s;
    Eigen::Matrix<double, 7, 1> x;
    x << 0.05, -0.1, 0.2, 0.1, 0.03, -0.07, 0.05;
    test::ExpectJacobianMatchesFiniteDifferences(cost, x);
  }
}

TEST(Homography, TransferCostJacobianMatchesFiniteDifferences) {
  Rng rng(25);
  for (bool symmetric : {false, true}) {
    for (double s : {0.0, 2.0}) {
      const auto p = MakePixelProblem(&rng, 30, SceneKind::kPlanar, 1.0);
      const Eigen::Matrix3d T1 = internal::HartleyNormalization(p.x1);
      const Eigen::Matrix3d T2 = internal::HartleyNormalization(p.x2);
      Eigen::Matrix3d Hn = T2 * TrueHomography(p) * internal::InverseNormalization(T1);
      Hn /= Hn.norm();
      internal::HomographyTransferCost cost{
          p.x1, p.x2, symmetric, T1, internal::InverseNormalization(T2), {}, {}, {}};
      cost.weights.s2 = s * s;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) cost.h0(3 * a + b) = Hn(a, b);
      const Eigen::HouseholderQR<Eigen::Matrix<double, 9, 1>> qr(cost.h0);
      const Eigen::Matrix<double, 9, 9> Q = qr.householderQ();
      cost.B = Q.rightCols<8>();
      Eigen::Matrix<double, 8, 1> x;
      x << 0.01, -0.02, 0.015, 0.0, 0.01, -0.005, 0.02, 0.01;
      test::ExpectJacobianMatchesFiniteDifferences(cost, x);
    }
  }
}

}  // namespace
}  // namespace mvr
