#include "mvr/estimators/ransac.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "mvr/core/random.h"

namespace mvr {
namespace {

// 2-D line y = a x + b: minimal sample of two points; the local estimator is least squares.
struct LineEstimator {
  using X = double;
  using Y = double;
  using M = Eigen::Vector2d;
  static constexpr int kMinNumSamples = 2;
  static void Estimate(const std::vector<X>& x, const std::vector<Y>& y, std::vector<M>* models) {
    Eigen::MatrixXd A(x.size(), 2);
    Eigen::VectorXd b(x.size());
    for (size_t i = 0; i < x.size(); ++i) {
      A(i, 0) = x[i];
      A(i, 1) = 1;
      b[i] = y[i];
    }
    if (x.size() == 2 && std::abs(x[0] - x[1]) < 1e-12) return;  // degenerate sample
    models->push_back(A.colPivHouseholderQr().solve(b));
  }
  static void Residuals(const std::vector<X>& x, const std::vector<Y>& y, const M& m,
                        std::vector<double>* r) {
    r->resize(x.size());
    for (size_t i = 0; i < x.size(); ++i) {
      const double e = y[i] - (m[0] * x[i] + m[1]);
      (*r)[i] = e * e;
    }
  }
};

void MakeData(double outlier_ratio, int n, uint64_t seed, std::vector<double>* x,
              std::vector<double>* y, std::vector<char>* is_inlier) {
  Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    const double xi = rng.Uniform(-10, 10);
    const bool inlier = rng.Uniform() >= outlier_ratio;
    x->push_back(xi);
    y->push_back(inlier ? 2.0 * xi - 1.0 + rng.Normal(0, 0.05) : rng.Uniform(-50, 50));
    is_inlier->push_back(inlier);
  }
}

TEST(Ransac, FindsTheLineUnderHeavyOutliers) {
  for (double ratio : {0.0, 0.3, 0.6, 0.8}) {
    std::vector<double> x, y;
    std::vector<char> truth;
    MakeData(ratio, 500, 1, &x, &y, &truth);
    RansacOptions o;
    o.max_error = 0.3;
    const RansacReport<Eigen::Vector2d> r = Ransac<LineEstimator>(o).Estimate(x, y);
    ASSERT_TRUE(r.success) << ratio;
    EXPECT_NEAR(r.model[0], 2.0, 0.01) << ratio;
    EXPECT_NEAR(r.model[1], -1.0, 0.02) << ratio;
    int agree = 0;
    for (size_t i = 0; i < x.size(); ++i) agree += (r.inlier_mask[i] != 0) == (truth[i] != 0);
    EXPECT_GT(agree, 490) << ratio;
  }
}

TEST(Ransac, AdaptiveTrialCountFollowsTheInlierRatio) {
  std::vector<double> x, y;
  std::vector<char> truth;
  MakeData(0.0, 200, 2, &x, &y, &truth);
  RansacOptions o;
  o.max_error = 0.3;
  const auto clean = Ransac<LineEstimator>(o).Estimate(x, y);
  EXPECT_LT(clean.num_trials, 20);
  x.clear(), y.clear(), truth.clear();
  MakeData(0.7, 200, 2, &x, &y, &truth);
  const auto dirty = Ransac<LineEstimator>(o).Estimate(x, y);
  EXPECT_GT(dirty.num_trials, clean.num_trials);
  EXPECT_LE(dirty.num_trials, RansacRequiredTrials(0.25, 2, o.confidence, o.max_num_trials));
  EXPECT_EQ(RansacRequiredTrials(1.0, 5, 0.99, 1000), 1);
  EXPECT_EQ(RansacRequiredTrials(0.0, 5, 0.99, 1000), 1000);
}

TEST(Ransac, SameSeedSameResultAndTooFewPointsFails) {
  std::vector<double> x, y;
  std::vector<char> truth;
  MakeData(0.5, 300, 3, &x, &y, &truth);
  RansacOptions o;
  o.max_error = 0.3;
  o.random_seed = 9;
  const auto a = Ransac<LineEstimator>(o).Estimate(x, y);
  const auto b = Ransac<LineEstimator>(o).Estimate(x, y);
  EXPECT_EQ(a.model, b.model);
  EXPECT_EQ(a.num_trials, b.num_trials);
  EXPECT_FALSE(Ransac<LineEstimator>(o).Estimate({1.0}, {2.0}).success);
  // All points identical in x: every sample is degenerate; no model, no crash.
  EXPECT_FALSE(Ransac<LineEstimator>(o).Estimate({1, 1, 1}, {1, 2, 3}).success);
}

TEST(RansacOptions, CheckNamesTheField) {
  RansacOptions o;
  o.confidence = 1.5;
  try {
    o.Check();
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "ransac.confidence");
  }
}

}  // namespace
}  // namespace mvr
