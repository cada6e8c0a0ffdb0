#include "mvr/estimators/essential_matrix.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "estimators/essential_matrix_cost.h"
#include "jacobian_check.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

struct TwoViewProblem {
  Rigid3d cam2_from_cam1;
  std::vector<Eigen::Vector2d> x1, x2;
  std::vector<char> inlier;
};

// Points in front of both cameras; camera 2 displaced by a unit-ish baseline and rotated.
TwoViewProblem MakeProblem(Rng* rng, int n, double noise = 0.0, double outliers = 0.0) {
  TwoViewProblem p;
  const Eigen::Vector3d axis =
      Eigen::Vector3d(rng->Normal(), rng->Normal(), rng->Normal()).normalized();
  p.cam2_from_cam1.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(rng->Uniform(-0.5, 0.5), axis));
  // Baseline 0.3 to 1 (points at depth 4 to 8), mostly sideways.
  const Eigen::Vector3d dir =
      Eigen::Vector3d(rng->Uniform(-1, 1), rng->Uniform(-0.3, 0.3), rng->Uniform(-0.3, 0.3))
          .normalized();
  p.cam2_from_cam1.translation = rng->Uniform(0.3, 1.0) * dir;
  while (static_cast<int>(p.x1.size()) < n) {
    const Eigen::Vector3d X(rng->Uniform(-2, 2), rng->Uniform(-2, 2), rng->Uniform(4, 8));
    const Eigen::Vector3d X2 = p.cam2_from_cam1 * X;
    if (X2.z() < 0.5) continue;
    Eigen::Vector2d a = X.hnormalized(), b = X2.hnormalized();
    a += noise * Eigen::Vector2d(rng->Normal(), rng->Normal());
    b += noise * Eigen::Vector2d(rng->Normal(), rng->Normal());
    const bool outlier = rng->Uniform() < outliers;
    if (outlier) b = Eigen::Vector2d(rng->Uniform(-0.5, 0.5), rng->Uniform(-0.5, 0.5));
    p.inlier.push_back(!outlier);
    p.x1.push_back(a);
    p.x2.push_back(b);
  }
  return p;
}

double EssentialDistance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d an = a / a.norm(), bn = b / b.norm();
  return std::min((an - bn).norm(), (an + bn).norm());
}

TEST(EssentialMatrix, FivePointSolvesNoiseFreeInstances) {
  // PoseLib-style check of the minimal solver alone: share of random instances where one of the
  // returned solutions matches the truth to 1e-6.
  Rng rng(1);
  int solved = 0;
  const int kTrials = 500;
  for (int t = 0; t < kTrials; ++t) {
    const TwoViewProblem p = MakeProblem(&rng, 5);
    std::vector<Eigen::Matrix3d> models;
    EssentialMatrixFivePointEstimator::Estimate(p.x1, p.x2, &models);
    const Eigen::Matrix3d truth = EssentialMatrixFromPose(p.cam2_from_cam1);
    double best = 1e9;
    for (const auto& E : models) best = std::min(best, EssentialDistance(E, truth));
    solved += best < 1e-6;
  }
  EXPECT_GE(solved, 0.98 * kTrials) << solved << " of " << kTrials;
}

TEST(EssentialMatrix, EightPointIsExactOnNoiseFreeData) {
  Rng rng(2);
  const TwoViewProblem p = MakeProblem(&rng, 50);
  std::vector<Eigen::Matrix3d> models;
  EssentialMatrixEightPointEstimator::Estimate(p.x1, p.x2, &models);
  ASSERT_EQ(models.size(), 1u);
  EXPECT_LT(EssentialDistance(models[0], EssentialMatrixFromPose(p.cam2_from_cam1)), 1e-9);
}

TEST(EssentialMatrix, PoseDecompositionPicksTheCameraInFront) {
  Rng rng(3);
  for (int t = 0; t < 50; ++t) {
    const TwoViewProblem p = MakeProblem(&rng, 30);
    Rigid3d pose;
    std::vector<char> in_front;
    const int n = PoseFromEssentialMatrix(EssentialMatrixFromPose(p.cam2_from_cam1), p.x1, p.x2,
                                          &pose, &in_front);
    EXPECT_EQ(n, 30);
    EXPECT_LT(RotationDistanceDeg(pose.rotation, p.cam2_from_cam1.rotation), 1e-7);
    EXPECT_LT((pose.translation - p.cam2_from_cam1.translation.normalized()).norm(), 1e-9);
  }
}

double TranslationAngleDeg(const Rigid3d& a, const Rigid3d& b) {
  return std::acos(
             std::clamp(a.translation.normalized().dot(b.translation.normalized()), -1.0, 1.0)) *
         180 / M_PI;
}

TEST(EssentialMatrix, RansacIsAsAccurateAsTheKnownInlierOptimum) {
  // 0.5 px noise at f = 500, 2 px threshold, 60 random problems per outlier ratio. The reference
  // is the oracle: the Sampson least-squares pose on the true inliers, started from the truth.
  // RANSAC (which knows neither) must come close to it in the median and never fail badly.
  Rng rng(4);
  for (double outliers : {0.0, 0.3, 0.6}) {
    std::vector<double> rot, trans, oracle_rot, oracle_trans;
    for (int trial = 0; trial < 60; ++trial) {
      const TwoViewProblem p = MakeProblem(&rng, 300, 0.5 / 500.0, outliers);
      RansacOptions o;
      o.max_error = 2.0 / 500.0;
      o.random_seed = trial;
      const auto report = EstimateEssentialMatrix(p.x1, p.x2, o);
      ASSERT_TRUE(report.success) << outliers;
      EXPECT_GT(report.num_inliers, 300 * (1 - outliers) * 0.8);
      Rigid3d pose;
      PoseFromEssentialMatrix(report.model, p.x1, p.x2, &pose);
      rot.push_back(RotationDistanceDeg(pose.rotation, p.cam2_from_cam1.rotation));
      trans.push_back(TranslationAngleDeg(pose, p.cam2_from_cam1));
      std::vector<Eigen::Vector2d> i1, i2;
      for (size_t i = 0; i < p.x1.size(); ++i) {
        if (p.inlier[i]) i1.push_back(p.x1[i]), i2.push_back(p.x2[i]);
      }
      Rigid3d oracle = p.cam2_from_cam1;
      ASSERT_TRUE(RefineRelativePose(i1, i2, &oracle, 50));
      oracle_rot.push_back(RotationDistanceDeg(oracle.rotation, p.cam2_from_cam1.rotation));
      oracle_trans.push_back(TranslationAngleDeg(oracle, p.cam2_from_cam1));
    }
    for (auto* v : {&rot, &trans, &oracle_rot, &oracle_trans}) std::sort(v->begin(), v->end());
    EXPECT_LT(rot[30], 2.0 * oracle_rot[30] + 0.01)
        << "median rotation error, outliers " << outliers;
    EXPECT_LT(trans[30], 2.5 * oracle_trans[30] + 0.1)
        << "median translation error, outliers " << outliers;
    EXPECT_LT(rot.back(), 5 * oracle_rot.back() + 0.1)
        << "worst rotation error, outliers " << outliers;
    EXPECT_LT(oracle_rot[30], 0.2);
  }
}

double SampsonCost(const TwoViewProblem& p, const Rigid3d& pose) {
  const Eigen::Matrix3d E = EssentialMatrixFromPose(pose);
  double c = 0;
  for (size_t i = 0; i < p.x1.size(); ++i) c += SquaredSampsonError(E, p.x1[i], p.x2[i]);
  return c;
}

TEST(EssentialMatrix, RefineRelativePoseRecoversTheTruthFromAPerturbedStart) {
  Rng rng(41);
  // The robust scale is of the start's residuals: with a scale far below them the Cauchy cost is
  // not convex there and another minimum may be nearer.
  for (double cauchy_scale : {0.0, 2e-2}) {
    for (int t = 0; t < 20; ++t) {
      const TwoViewProblem p = MakeProblem(&rng, 80);
      Rigid3d start = p.cam2_from_cam1;
      start.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
                           2.0 * M_PI / 180, Eigen::Vector3d(1, 2, 0).normalized())) *
                       start.rotation;
      start.translation =
          (start.translation.normalized() + Eigen::Vector3d(0.05, -0.05, 0.1)).normalized();
      Rigid3d refined = start;
      ASSERT_TRUE(RefineRelativePose(p.x1, p.x2, &refined, 50, cauchy_scale));
      EXPECT_LT(SampsonCost(p, refined), 1e-6 * SampsonCost(p, start));
      EXPECT_LT(RotationDistanceDeg(refined.rotation, p.cam2_from_cam1.rotation), 1e-6)
          << cauchy_scale;
      EXPECT_LT(TranslationAngleDeg(refined, p.cam2_from_cam1), 1e-5);
      EXPECT_NEAR(refined.translation.norm(), 1.0, 1e-12);
    }
  }
}

TEST(EssentialMatrix, RefineRelativePoseRejectsADegenerateStart) {
  Rng rng(42);
  const TwoViewProblem p = MakeProblem(&rng, 20);
  Rigid3d pose = p.cam2_from_cam1;
  pose.translation.setZero();
  EXPECT_FALSE(RefineRelativePose(p.x1, p.x2, &pose));
  pose = p.cam2_from_cam1;
  const std::vector<Eigen::Vector2d> four(p.x1.begin(), p.x1.begin() + 4);
  EXPECT_FALSE(RefineRelativePose(four, four, &pose));
}

TEST(EssentialMatrix, SampsonErrorOfAnExactMatchIsZero) {
  Rng rng(5);
  const TwoViewProblem p = MakeProblem(&rng, 10);
  const Eigen::Matrix3d E = EssentialMatrixFromPose(p.cam2_from_cam1);
  for (size_t i = 0; i < p.x1.size(); ++i)
    EXPECT_LT(SquaredSampsonError(E, p.x1[i], p.x2[i]), 1e-20);
  // Moving one point off its epipolar line by d gives a Sampson distance of about d (it is a
  // first-order approximation of the geometric error; here d is tiny).
  const Eigen::Vector3d line = E * p.x1[0].homogeneous();
  const Eigen::Vector2d normal = line.head<2>().normalized();
  const double d = 1e-4;
  const double s = std::sqrt(SquaredSampsonError(E, p.x1[0], p.x2[0] + d * normal));
  EXPECT_GT(s, 0.3 * d);
  EXPECT_LT(s, 1.01 * d);
}

TEST(EssentialMatrix, SampsonCostJacobianMatchesFiniteDifferences) {
  Rng rng(29);
  for (double s : {0.0, 2e-3}) {
    const TwoViewProblem p = MakeProblem(&rng, 40, 1e-3, 0.2);
    internal::RelativePoseSampsonCost cost{p.x1,
                                           p.x2,
                                           p.cam2_from_cam1.rotation.toRotationMatrix(),
                                           p.cam2_from_cam1.translation.normalized(),
                                           {},
                                           {},
                                           {}};
    cost.weights.s2 = s * s;
    internal::TangentBasis(cost.t0, &cost.b1, &cost.b2);
    Eigen::Matrix<double, 5, 1> x;
    x << 0.05, -0.1, 0.08, 0.1, -0.07;
    test::ExpectJacobianMatchesFiniteDifferences(cost, x);
  }
}

}  // namespace
}  // namespace mvr
