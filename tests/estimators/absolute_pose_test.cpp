#include "mvr/estimators/absolute_pose.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "estimators/absolute_pose_cost.h"
#include "jacobian_check.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

struct PnPProblem {
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector2d> x;
  std::vector<Eigen::Vector3d> X;
  std::vector<char> inlier;
};

Rigid3d RandomPose(Rng* rng) {
  const Eigen::Vector3d axis =
      Eigen::Vector3d(rng->Normal(), rng->Normal(), rng->Normal()).normalized();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(rng->Uniform(-M_PI, M_PI), axis));
  const Eigen::Vector3d center(rng->Uniform(-5, 5), rng->Uniform(-5, 5), rng->Uniform(-5, 5));
  return Rigid3d(q, -(q * center));
}

// Points in front of the camera (depth 2..10) inside a 90-degree field of view.
PnPProblem MakeProblem(Rng* rng, int n, double noise = 0.0, double outliers = 0.0) {
  PnPProblem p;
  p.cam_from_world = RandomPose(rng);
  const Rigid3d world_from_cam = p.cam_from_world.Inverse();
  for (int i = 0; i < n; ++i) {
    const double depth = rng->Uniform(2, 10);
    const Eigen::Vector2d xn(rng->Uniform(-1, 1), rng->Uniform(-1, 1));
    const Eigen::Vector3d X = world_from_cam * (depth * xn.homogeneous());
    Eigen::Vector2d obs = xn + noise * Eigen::Vector2d(rng->Normal(), rng->Normal());
    const bool outlier = rng->Uniform() < outliers;
    if (outlier) obs = Eigen::Vector2d(rng->Uniform(-1, 1), rng->Uniform(-1, 1));
    p.x.push_back(obs);
    p.X.push_back(X);
    p.inlier.push_back(!outlier);
  }
  return p;
}

double PoseDistance(const Rigid3d& a, const Rigid3d& b) {
  return std::max(RotationDistanceDeg(a.rotation, b.rotation) * M_PI / 180.0,
                  (a.Center() - b.Center()).norm() / (1.0 + b.Center().norm()));
}

template <typename Estimator>
int CountSolved(int trials, uint64_t seed, int n) {
  Rng rng(seed);
  int solved = 0;
  for (int t = 0; t < trials; ++t) {
    const PnPProblem p = MakeProblem(&rng, n);
    std::vector<Rigid3d> models;
    Estimator::Estimate(p.x, p.X, &models);
    double best = 1e9;
    for (const Rigid3d& m : models) best = std::min(best, PoseDistance(m, p.cam_from_world));
    solved += best < 1e-6;
  }
  std::printf("[   info   ] solved to 1e-6: %d of %d\n", solved, trials);
  return solved;
}

TEST(AbsolutePose, P3PKneipSolvesNoiseFreeInstances) {
  // PoseLib-style stability check of the minimal solver alone: share of random noise-free
  // instances where one returned solution matches the truth to 1e-6.
  const int kTrials = 2000;
  const int solved = CountSolved<P3PKneipEstimator>(kTrials, 1, 3);
  EXPECT_GE(solved, 0.99 * kTrials) << solved << " of " << kTrials;
}

TEST(AbsolutePose, P3PGaoSolvesNoiseFreeInstances) {
  const int kTrials = 2000;
  const int solved = CountSolved<P3PGaoEstimator>(kTrials, 2, 3);
  EXPECT_GE(solved, 0.99 * kTrials) << solved << " of " << kTrials;
}

TEST(AbsolutePose, EPnPIsExactOnNoiseFreeData) {
  const int kTrials = 500;
  const int solved = CountSolved<EPnPEstimator>(kTrials, 3, 20);
  EXPECT_GE(solved, 0.99 * kTrials) << solved << " of " << kTrials;
}

TEST(AbsolutePose, ResidualsAreZeroAtTheTruthAndFlagPointsBehind) {
  Rng rng(4);
  PnPProblem p = MakeProblem(&rng, 10);
  std::vector<double> r;
  AbsolutePoseResiduals(p.x, p.X, p.cam_from_world, &r);
  for (double e : r) EXPECT_LT(e, 1e-20);
  // Mirror one point through the camera centre: it projects to the same pixel but lies behind.
  const Eigen::Vector3d c = p.cam_from_world.Center();
  p.X[0] = c - (p.X[0] - c);
  AbsolutePoseResiduals(p.x, p.X, p.cam_from_world, &r);
  EXPECT_EQ(r[0], std::numeric_limits<double>::max());
}

TEST(AbsolutePose, RefinementReachesTheLeastSquaresOptimum) {
  Rng rng(5);
  double start_err = 0, refined_err = 0;
  for (int t = 0; t < 50; ++t) {
    const PnPProblem p = MakeProblem(&rng, 100, 1e-3);
    // Start 2 degrees and 5% of the distance off.
    Rigid3d start = p.cam_from_world;
    start.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d::UnitY())) *
        start.rotation;
    start.translation += 0.05 * Eigen::Vector3d(1, -1, 0.5);
    Rigid3d refined = start;
    ASSERT_TRUE(RefineAbsolutePose(p.x, p.X, &refined));
    start_err += PoseDistance(start, p.cam_from_world);
    refined_err += PoseDistance(refined, p.cam_from_world);
    // At the optimum the reprojection cost is at most the cost of the truth.
    std::vector<double> r_true, r_ref;
    AbsolutePoseResiduals(p.x, p.X, p.cam_from_world, &r_true);
    AbsolutePoseResiduals(p.x, p.X, refined, &r_ref);
    double c_true = 0, c_ref = 0;
    for (size_t i = 0; i < r_true.size(); ++i) {
      c_true += r_true[i];
      c_ref += r_ref[i];
    }
    EXPECT_LE(c_ref, c_true * (1 + 1e-9));
  }
  EXPECT_LT(refined_err, 0.01 * start_err);
}

TEST(AbsolutePose, RefinementConvergesInAFewIterationsWithARobustLoss) {
  // Gauss-Newton with the exact Jacobian converges fast; a wrong Jacobian (e.g. one that ignores
  // how a rotation step moves the translation) crawls and fails this.
  Rng rng(7);
  for (int t = 0; t < 20; ++t) {
    const PnPProblem p = MakeProblem(&rng, 300, 1e-3);
    Rigid3d start = p.cam_from_world;
    start.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * M_PI / 180,
                                                          Eigen::Vector3d(1, 1, 0).normalized())) *
                     start.rotation;
    start.translation += 0.03 * Eigen::Vector3d(-1, 0.5, 0.2);
    Rigid3d refined = start;
    ASSERT_TRUE(RefineAbsolutePose(p.x, p.X, &refined, 6, 4e-3));
    // The noise (1e-3) limits the accuracy to about 1e-4 rad.
    EXPECT_LT(RotationDistanceDeg(refined.rotation, p.cam_from_world.rotation), 0.02);
    EXPECT_LT((refined.Center() - p.cam_from_world.Center()).norm(), 2e-3);
  }
}

double ReprojectionCost(const PnPProblem& p, const Rigid3d& pose) {
  std::vector<double> r;
  AbsolutePoseResiduals(p.x, p.X, pose, &r);
  double c = 0;
  for (double v : r) c += v;
  return c;
}

TEST(AbsolutePose, RefinementRecoversTheTruthOnNoiseFreeData) {
  Rng rng(8);
  for (double cauchy_scale : {0.0, 1e-3}) {
    for (int t = 0; t < 20; ++t) {
      const PnPProblem p = MakeProblem(&rng, 50);
      Rigid3d start = p.cam_from_world;
      start.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
                           3.0 * M_PI / 180, Eigen::Vector3d(0, 1, 1).normalized())) *
                       start.rotation;
      start.translation += 0.1 * Eigen::Vector3d(0.5, -1, 1);
      Rigid3d refined = start;
      ASSERT_TRUE(RefineAbsolutePose(p.x, p.X, &refined, 30, cauchy_scale));
      EXPECT_LT(ReprojectionCost(p, refined), 1e-12 * ReprojectionCost(p, start));
      EXPECT_LT(PoseDistance(refined, p.cam_from_world), 1e-8);
    }
  }
}

TEST(AbsolutePose, RefinementRejectsAStartWithPointsBehindTheCamera) {
  Rng rng(9);
  const PnPProblem p = MakeProblem(&rng, 20);
  Rigid3d flipped = p.cam_from_world;
  flipped.translation += Eigen::Vector3d(0, 0, -100);  // every point now behind the camera
  const Rigid3d before = flipped;
  EXPECT_FALSE(RefineAbsolutePose(p.x, p.X, &flipped));
  EXPECT_EQ(flipped.translation, before.translation);
}

TEST(AbsolutePose, RansacFindsThePoseAmongOutliers) {
  Rng rng(6);
  for (const P3PSolver solver : {P3PSolver::kKneip, P3PSolver::kGao}) {
    for (int t = 0; t < 10; ++t) {
      const PnPProblem p = MakeProblem(&rng, 200, 1e-3, 0.5);
      RansacOptions options;
      options.max_error = 4e-3;
      options.random_seed = t;
      const RansacReport<Rigid3d> report = EstimateAbsolutePose(p.x, p.X, options, solver);
      ASSERT_TRUE(report.success);
      EXPECT_LT(RotationDistanceDeg(report.model.rotation, p.cam_from_world.rotation), 0.2);
      EXPECT_LT((report.model.Center() - p.cam_from_world.Center()).norm(), 0.05);
      int wrong = 0;
      for (size_t i = 0; i < p.x.size(); ++i) wrong += report.inlier_mask[i] && !p.inlier[i];
      // An outlier can fall within the threshold by chance, but only rarely.
      EXPECT_LE(wrong, 5);
      int found = 0, total = 0;
      for (size_t i = 0; i < p.x.size(); ++i) {
        total += p.inlier[i];
        found += report.inlier_mask[i] && p.inlier[i];
      }
      EXPECT_GE(found, 0.95 * total);
    }
  }
}

TEST(AbsolutePose, DegenerateInputGivesNoNonFinitePose) {
  // All points on one ray: no pose can be determined; whatever RANSAC returns must be finite.
  std::vector<Eigen::Vector2d> x(20, Eigen::Vector2d(0.1, 0.2));
  std::vector<Eigen::Vector3d> X;
  for (int i = 0; i < 20; ++i) X.push_back((2.0 + i) * Eigen::Vector3d(0.1, 0.2, 1.0));
  RansacOptions options;
  options.max_error = 1e-3;
  options.max_num_trials = 200;
  const RansacReport<Rigid3d> report = EstimateAbsolutePose(x, X, options);
  if (report.success) {
    // If a model is returned it must at least be finite.
    EXPECT_TRUE(report.model.translation.allFinite());
    EXPECT_TRUE(report.model.rotation.coeffs().allFinite());
  }
}

TEST(AbsolutePose, ReprojectionCostJacobianMatchesFiniteDifferences) {
  Rng rng(31);
  for (double s : {0.0, 1e-2}) {
    const PnPProblem p = MakeProblem(&rng, 30, 1e-3, 0.2);
    internal::ReprojectionCost cost{
        p.x, p.X, p.cam_from_world.rotation.toRotationMatrix(), p.cam_from_world.translation, {}};
    cost.weights.s2 = s * s;
    Eigen::Matrix<double, 6, 1> x;
    x << 0.02, -0.03, 0.01, 0.05, -0.04, 0.03;
    test::ExpectJacobianMatchesFiniteDifferences(cost, x);
  }
}

}  // namespace
}  // namespace mvr
