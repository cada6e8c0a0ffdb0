// The exponent fit of `mvrecon bench --scaling` on data of known exponent.
#include <gtest/gtest.h>

#include <cmath>

#include "mvr/pipeline/bench.h"

namespace mvr {
namespace {

TEST(PowerLawFit, RecoversTheExponentOfExactAndNoisyData) {
  const std::vector<double> n = {50, 100, 200, 400, 800};
  std::vector<double> linear, superlinear, noisy;
  for (size_t i = 0; i < n.size(); ++i) {
    linear.push_back(0.4 * n[i]);
    superlinear.push_back(3e-3 * std::pow(n[i], 1.3));
    // A fixed, uneven multiplicative wobble of up to 10%: the fit moves by about 0.013.
    const double wobble[] = {1.1, 0.9, 1.0, 1.1, 0.95};
    noisy.push_back(2.0 * std::pow(n[i], 1.7) * wobble[i]);
  }
  const PowerLawFit a = FitPowerLaw(n, linear);
  ASSERT_TRUE(a.valid);
  EXPECT_EQ(a.num_points, 5);
  EXPECT_NEAR(a.exponent, 1.0, 1e-9);
  EXPECT_NEAR(a.scale, 0.4, 1e-9);
  const PowerLawFit b = FitPowerLaw(n, superlinear);
  EXPECT_NEAR(b.exponent, 1.3, 1e-9);
  EXPECT_NEAR(b.scale, 3e-3, 1e-12);
  const PowerLawFit c = FitPowerLaw(n, noisy);
  EXPECT_NEAR(c.exponent, 1.7 - 0.0133, 0.001);
}

TEST(PowerLawFit, LeavesOutNonPositivePointsAndNeedsTwoSizes) {
  const PowerLawFit one = FitPowerLaw({100}, {5});
  EXPECT_FALSE(one.valid);
  const PowerLawFit same = FitPowerLaw({100, 100, 100}, {5, 6, 7});
  EXPECT_FALSE(same.valid);
  // A failed size (0 s) and a zero count are left out, not taken as log(0).
  const PowerLawFit f = FitPowerLaw({0, 50, 100, 200}, {3, 0, 8, 32});
  ASSERT_TRUE(f.valid);
  EXPECT_EQ(f.num_points, 2);
  EXPECT_NEAR(f.exponent, 2.0, 1e-9);
}

}  // namespace
}  // namespace mvr
