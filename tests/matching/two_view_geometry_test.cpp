#include "mvr/matching/two_view_geometry.h"

#include <gtest/gtest.h>

#include "../estimators/two_view_test_problem.h"
#include "mvr/estimators/essential_matrix.h"
#include "mvr/estimators/homography_matrix.h"

namespace mvr {
namespace {

using test::MakePixelProblem;
using test::PixelTwoViewProblem;
using test::SceneKind;

struct PairInput {
  Camera camera1, camera2;
  std::vector<Keypoint> k1, k2;
  FeatureMatches matches;
};

Camera CameraFromK(const Eigen::Matrix3d& K) {
  Camera c = Camera::Create(1, CameraModelId::kPinhole, K(0, 0), 640, 480);
  c.params = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  return c;
}

PairInput ToInput(const PixelTwoViewProblem& p) {
  PairInput in;
  in.camera1 = CameraFromK(p.K1);
  in.camera2 = CameraFromK(p.K2);
  for (size_t i = 0; i < p.x1.size(); ++i) {
    Keypoint a, b;
    a.x = static_cast<float>(p.x1[i].x());
    a.y = static_cast<float>(p.x1[i].y());
    b.x = static_cast<float>(p.x2[i].x());
    b.y = static_cast<float>(p.x2[i].y());
    in.k1.push_back(a);
    in.k2.push_back(b);
    in.matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(i)});
  }
  return in;
}

double TranslationAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

TEST(TwoViewGeometry, GeneralSceneWithKnownIntrinsicsIsCalibrated) {
  Rng rng(1);
  for (int t = 0; t < 10; ++t) {
    const auto p = MakePixelProblem(&rng, 400, SceneKind::kGeneral, 0.5, 0.3);
    const PairInput in = ToInput(p);
    TwoViewGeometryOptions o;
    o.random_seed = t;
    TwoViewGeometryReport report;
    const TwoViewGeometry g =
        EstimateTwoViewGeometry(in.camera1, in.camera2, true, in.k1, in.k2, in.matches, o, &report);
    ASSERT_EQ(g.config, TwoViewConfig::kCalibrated)
        << report.num_inliers_F << " " << report.num_inliers_E << " " << report.num_inliers_H;
    // Compared with the oracle: the Sampson least-squares pose on the true inliers, started from
    // the truth.
    std::vector<Eigen::Vector2d> n1, n2;
    for (size_t i = 0; i < p.x1.size(); ++i) {
      if (!p.inlier[i]) continue;
      n1.push_back((p.K1.inverse() * p.x1[i].homogeneous()).hnormalized());
      n2.push_back((p.K2.inverse() * p.x2[i].homogeneous()).hnormalized());
    }
    Rigid3d oracle = p.cam2_from_cam1;
    ASSERT_TRUE(RefineRelativePose(n1, n2, &oracle, 50));
    const double oracle_rot = RotationDistanceDeg(oracle.rotation, p.cam2_from_cam1.rotation);
    const double oracle_t = TranslationAngleDeg(oracle.translation, p.cam2_from_cam1.translation);
    EXPECT_LT(RotationDistanceDeg(g.cam2_from_cam1.rotation, p.cam2_from_cam1.rotation),
              2.5 * oracle_rot + 0.15);
    EXPECT_LT(TranslationAngleDeg(g.cam2_from_cam1.translation, p.cam2_from_cam1.translation),
              2.5 * oracle_t + 1.0);
    EXPECT_NEAR(g.cam2_from_cam1.translation.norm(), 1.0, 1e-9);
    EXPECT_GT(g.tri_angle_deg, 1.0);
    int correct = 0;
    for (const FeatureMatch& m : g.inlier_matches) correct += p.inlier[m.idx1];
    EXPECT_GE(correct, static_cast<int>(g.inlier_matches.size()) - 3);
    EXPECT_GT(g.inlier_matches.size(), 0.8 * 0.7 * 400);
    EXPECT_EQ(g.num_raw_matches, 400);
  }
}

TEST(TwoViewGeometry, UnknownIntrinsicsGiveAnUncalibratedPair) {
  Rng rng(2);
  const auto p = MakePixelProblem(&rng, 300, SceneKind::kGeneral, 0.5, 0.2);
  const PairInput in = ToInput(p);
  const Camera guess = GuessCamera(640, 480);
  const TwoViewGeometry g = EstimateTwoViewGeometry(guess, guess, false, in.k1, in.k2, in.matches,
                                                    TwoViewGeometryOptions());
  EXPECT_EQ(g.config, TwoViewConfig::kUncalibrated);
  EXPECT_TRUE(g.E.isZero());
  EXPECT_FALSE(g.F.isZero());
}

TEST(TwoViewGeometry, PlanarSceneIsPlanarAndPureRotationIsPanoramic) {
  Rng rng(3);
  for (bool calibrated : {true, false}) {
    for (int t = 0; t < 5; ++t) {
      const auto plane = MakePixelProblem(&rng, 300, SceneKind::kPlanar, 0.5, 0.2, 1.0);
      PairInput in = ToInput(plane);
      if (!calibrated) in.camera1 = in.camera2 = GuessCamera(640, 480);
      const TwoViewGeometry g = EstimateTwoViewGeometry(
          in.camera1, in.camera2, calibrated, in.k1, in.k2, in.matches, TwoViewGeometryOptions());
      if (calibrated) {
        EXPECT_EQ(g.config, TwoViewConfig::kPlanar);
      } else {
        // Unknown focal lengths can read a plane seen with little parallax as a rotation.
        EXPECT_TRUE(g.config == TwoViewConfig::kPlanar || g.config == TwoViewConfig::kPanoramic)
            << TwoViewConfigName(g.config);
      }
      if (calibrated) {
        // Two views of a plane have two readings (the twofold ambiguity): the pose must be close
        // to one of the true homography's decompositions that put the points in front.
        const Eigen::Matrix3d Hn = plane.K2.inverse() * TrueHomography(plane) * plane.K1;
        double best = 1e9;
        for (const HomographyDecomposition& d : DecomposeHomographyMatrix(Hn)) {
          best = std::min(best,
                          RotationDistanceDeg(g.cam2_from_cam1.rotation, Eigen::Quaterniond(d.R)));
        }
        EXPECT_LT(best, 1.5);
        EXPECT_LT(RotationDistanceDeg(g.cam2_from_cam1.rotation, plane.cam2_from_cam1.rotation),
                  15.0);
      }
      const auto rot = MakePixelProblem(&rng, 300, SceneKind::kRotation, 0.5, 0.2);
      in = ToInput(rot);
      if (!calibrated) in.camera1 = in.camera2 = GuessCamera(640, 480);
      const TwoViewGeometry r = EstimateTwoViewGeometry(
          in.camera1, in.camera2, calibrated, in.k1, in.k2, in.matches, TwoViewGeometryOptions());
      EXPECT_EQ(r.config, TwoViewConfig::kPanoramic) << calibrated;
      EXPECT_EQ(r.tri_angle_deg, 0.0);
      if (calibrated) {
        EXPECT_LT(RotationDistanceDeg(r.cam2_from_cam1.rotation, rot.cam2_from_cam1.rotation), 0.3);
      }
    }
  }
}

TEST(TwoViewGeometry, TooFewOrRandomMatchesAreDegenerate) {
  Rng rng(4);
  const auto few = MakePixelProblem(&rng, 10, SceneKind::kGeneral);
  PairInput in = ToInput(few);
  TwoViewGeometry g = EstimateTwoViewGeometry(in.camera1, in.camera2, true, in.k1, in.k2,
                                              in.matches, TwoViewGeometryOptions());
  EXPECT_EQ(g.config, TwoViewConfig::kDegenerate);
  EXPECT_TRUE(g.inlier_matches.empty());
  const auto random = MakePixelProblem(&rng, 200, SceneKind::kGeneral, 0.0, 1.0);
  in = ToInput(random);
  g = EstimateTwoViewGeometry(in.camera1, in.camera2, true, in.k1, in.k2, in.matches,
                              TwoViewGeometryOptions());
  EXPECT_EQ(g.config, TwoViewConfig::kDegenerate);
  // No matches at all.
  g = EstimateTwoViewGeometry(in.camera1, in.camera2, true, in.k1, in.k2, {},
                              TwoViewGeometryOptions());
  EXPECT_EQ(g.config, TwoViewConfig::kDegenerate);
  EXPECT_EQ(g.num_raw_matches, 0);
}

TEST(TwoViewGeometry, SameSeedSameResult) {
  Rng rng(5);
  const auto p = MakePixelProblem(&rng, 300, SceneKind::kGeneral, 1.0, 0.4);
  const PairInput in = ToInput(p);
  TwoViewGeometryOptions o;
  o.random_seed = 42;
  const TwoViewGeometry a =
      EstimateTwoViewGeometry(in.camera1, in.camera2, true, in.k1, in.k2, in.matches, o);
  const TwoViewGeometry b =
      EstimateTwoViewGeometry(in.camera1, in.camera2, true, in.k1, in.k2, in.matches, o);
  EXPECT_EQ(a.inlier_matches, b.inlier_matches);
  EXPECT_EQ(a.E, b.E);
  EXPECT_EQ(a.cam2_from_cam1.translation, b.cam2_from_cam1.translation);
}

TEST(TwoViewGeometry, MedianTriangulationAngle) {
  // Two cameras 1 apart looking at points at depth 10 straight ahead: angle ~ 2 atan(0.05).
  Rigid3d pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-1, 0, 0));
  std::vector<Eigen::Vector2d> x1, x2;
  for (double dx : {-0.2, 0.0, 0.2}) {
    const Eigen::Vector3d X(0.5 + dx, 0, 10);
    x1.push_back(X.hnormalized());
    x2.push_back((pose * X).hnormalized());
  }
  EXPECT_NEAR(MedianTriangulationAngleDeg(pose, x1, x2), 2 * std::atan(0.05) * 180 / M_PI, 0.01);
  EXPECT_EQ(MedianTriangulationAngleDeg(Rigid3d(), x1, x2), 0.0);
}

}  // namespace
}  // namespace mvr
