// The analytic Jacobian of a TinySolver cost against central differences, shared by the
// estimators' tests.
#pragma once

#include <gtest/gtest.h>
#include <Eigen/Core>

namespace mvr {
namespace test {

// Evaluate at a point off the chart's centre, so that the chart's own derivative is exercised
// too. Robust weights are those of the point of the Jacobian, which the differences' evaluations
// keep. Every parameter must move the residuals (a column of zeros would hide a missing term).
template <typename Cost, int P>
void ExpectJacobianMatchesFiniteDifferences(const Cost& cost,
                                            const Eigen::Matrix<double, P, 1>& x) {
  const int m = cost.NumResiduals();
  Eigen::VectorXd r(m), rp(m), rm(m);
  Eigen::MatrixXd J(m, P);
  ASSERT_TRUE(cost(x.data(), r.data(), J.data()));
  ASSERT_TRUE(r.allFinite());
  for (int k = 0; k < P; ++k) {
    const double h = 1e-6;
    Eigen::Matrix<double, P, 1> xp = x, xm = x;
    xp[k] += h;
    xm[k] -= h;
    cost(xp.data(), rp.data(), nullptr);
    cost(xm.data(), rm.data(), nullptr);
    const Eigen::VectorXd numeric = (rp - rm) / (2 * h);
    EXPECT_GT(numeric.norm(), 1e-3) << "parameter " << k;
    EXPECT_LT((J.col(k) - numeric).norm(), 1e-5 * (1 + numeric.norm())) << "parameter " << k;
  }
}

}  // namespace test
}  // namespace mvr
