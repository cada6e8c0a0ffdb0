#include "mvr/estimators/triangulation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "estimators/triangulation_cost.h"
#include "mvr/core/random.h"
#include "mvr/core/rigid3.h"

namespace mvr {
namespace {

std::vector<Matrix3x4d> RingOfCameras(int n, double radius) {
  std::vector<Matrix3x4d> poses;
  for (int i = 0; i < n; ++i) {
    const double a = 0.3 * i;
    const Eigen::Vector3d c(radius * std::sin(a), 0, -radius * std::cos(a));
    // Look at the origin: camera z axis = -c / |c|.
    const Eigen::Vector3d z = (-c).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;
    Matrix3x4d P;
    P.leftCols<3>() = R;
    P.col(3) = -R * c;
    poses.push_back(P);
  }
  return poses;
}

TEST(Triangulation, DltIsExactWithoutNoise) {
  const auto poses = RingOfCameras(5, 10);
  const Eigen::Vector3d X(0.3, -0.2, 0.5);
  std::vector<Eigen::Vector2d> obs;
  for (const auto& P : poses) obs.push_back((P * X.homogeneous()).hnormalized());
  Eigen::Vector3d est;
  ASSERT_TRUE(TriangulatePointDLT(poses, obs, &est));
  EXPECT_LT((est - X).norm(), 1e-10);
  for (const auto& P : poses) EXPECT_GT(PointDepth(P, est), 0);
}

TEST(Triangulation, RefinementReducesReprojectionError) {
  Rng rng(1);
  const auto poses = RingOfCameras(6, 10);
  double dlt_err = 0, ref_err = 0;
  for (int t = 0; t < 100; ++t) {
    const Eigen::Vector3d X(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    std::vector<Eigen::Vector2d> obs;
    for (const auto& P : poses) {
      obs.push_back((P * X.homogeneous()).hnormalized() +
                    1e-3 * Eigen::Vector2d(rng.Normal(), rng.Normal()));
    }
    auto reproj = [&](const Eigen::Vector3d& p) {
      double e = 0;
      for (size_t i = 0; i < poses.size(); ++i)
        e += ((poses[i] * p.homogeneous()).hnormalized() - obs[i]).squaredNorm();
      return e;
    };
    Eigen::Vector3d est;
    ASSERT_TRUE(TriangulatePointDLT(poses, obs, &est));
    dlt_err += reproj(est);
    ASSERT_TRUE(RefinePoint(poses, obs, &est));
    ref_err += reproj(est);
    EXPECT_LT((est - X).norm(), 0.05);
  }
  EXPECT_LE(ref_err, dlt_err);
}

TEST(Triangulation, RefinementRecoversTheTruthOnNoiseFreeData) {
  const auto poses = RingOfCameras(4, 10);
  const std::vector<double> weights = {500, 800, 500, 1000};
  Rng rng(2);
  for (int t = 0; t < 50; ++t) {
    const Eigen::Vector3d X(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    std::vector<Eigen::Vector2d> obs;
    for (const auto& P : poses) obs.push_back((P * X.homogeneous()).hnormalized());
    auto cost = [&](const Eigen::Vector3d& p) {
      double e = 0;
      for (size_t i = 0; i < poses.size(); ++i)
        e += std::pow(weights[i], 2) *
             ((poses[i] * p.homogeneous()).hnormalized() - obs[i]).squaredNorm();
      return e;
    };
    const Eigen::Vector3d start = X + Eigen::Vector3d(0.2, -0.1, 0.15);
    Eigen::Vector3d est = start;
    ASSERT_TRUE(RefinePoint(poses, obs, &est, 20, &weights));
    EXPECT_LT(cost(est), 1e-12 * cost(start));
    EXPECT_LT((est - X).norm(), 1e-8);
  }
}

TEST(Triangulation, RefinementRejectsAPointBehindACamera) {
  const auto poses = RingOfCameras(3, 10);
  const Eigen::Vector3d X(0.1, 0.2, 0.3);
  std::vector<Eigen::Vector2d> obs;
  for (const auto& P : poses) obs.push_back((P * X.homogeneous()).hnormalized());
  Eigen::Vector3d behind = 3.0 * (-poses[0].leftCols<3>().transpose() * poses[0].col(3));
  behind -= 2.5 * X;  // beyond camera 0, opposite the point
  ASSERT_LT(PointDepth(poses[0], behind), 0);
  const Eigen::Vector3d before = behind;
  EXPECT_FALSE(RefinePoint(poses, obs, &behind));
  EXPECT_EQ(behind, before);
}

TEST(Triangulation, ReprojectionCostJacobianMatchesFiniteDifferences) {
  const auto poses = RingOfCameras(5, 10);
  const std::vector<double> weights = {1, 2, 3, 0.5, 1.5};
  Rng rng(3);
  for (int t = 0; t < 20; ++t) {
    std::vector<Eigen::Vector2d> obs;
    for (size_t i = 0; i < poses.size(); ++i)
      obs.emplace_back(rng.Uniform(-0.2, 0.2), rng.Uniform(-0.2, 0.2));
    const internal::PointReprojectionCost cost{poses, obs, t % 2 ? &weights : nullptr};
    const int m = cost.NumResiduals();
    const Eigen::Vector3d X(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    Eigen::VectorXd r(m), rp(m), rm(m);
    Eigen::MatrixXd J(m, 3);  // column-major, as TinySolver asks
    ASSERT_TRUE(cost(X.data(), r.data(), J.data()));
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-6;
      Eigen::Vector3d Xp = X, Xm = X;
      Xp[k] += h;
      Xm[k] -= h;
      cost(Xp.data(), rp.data(), nullptr);
      cost(Xm.data(), rm.data(), nullptr);
      const Eigen::VectorXd numeric = (rp - rm) / (2 * h);
      EXPECT_LT((J.col(k) - numeric).norm(), 1e-7 * (1 + numeric.norm())) << k;
    }
  }
}

TEST(Triangulation, DegenerateRaysAreRejectedOrFarAway) {
  // Two cameras at the same place: every point along the ray fits; DLT must not return garbage
  // silently as a confident nearby point... it returns false or a point with a tiny angle.
  auto poses = RingOfCameras(1, 10);
  poses.push_back(poses[0]);
  const Eigen::Vector3d X(0.1, 0.2, 0.3);
  const Eigen::Vector2d x = (poses[0] * X.homogeneous()).hnormalized();
  Eigen::Vector3d est;
  const bool ok = TriangulatePointDLT(poses, {x, x}, &est);
  if (ok) {
    const Eigen::Vector3d c = -poses[0].leftCols<3>().transpose() * poses[0].col(3);
    EXPECT_LT(TriangulationAngle(c, c, est), 1e-9);
  }
  EXPECT_FALSE(TriangulatePointDLT({poses[0]}, {x}, &est));
}

TEST(Triangulation, AngleOfKnownConfiguration) {
  const Eigen::Vector3d c1(-1, 0, 0), c2(1, 0, 0), p(0, 0, 1);
  EXPECT_NEAR(TriangulationAngle(c1, c2, p), M_PI / 2, 1e-12);
}

}  // namespace
}  // namespace mvr
