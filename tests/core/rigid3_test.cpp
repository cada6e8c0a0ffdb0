#include "mvr/core/rigid3.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"

namespace mvr {
namespace {

Eigen::Quaterniond RandomRotation(Rng* rng) {
  Eigen::Quaterniond q(rng->Normal(), rng->Normal(), rng->Normal(), rng->Normal());
  return q.normalized();
}

TEST(Rigid3d, ComposeAndInverse) {
  Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    const Rigid3d a_from_b(RandomRotation(&rng), Eigen::Vector3d::Random());
    const Rigid3d b_from_c(RandomRotation(&rng), Eigen::Vector3d::Random());
    const Eigen::Vector3d p = Eigen::Vector3d::Random();
    EXPECT_LT(((a_from_b * b_from_c) * p - a_from_b * (b_from_c * p)).norm(), 1e-12);
    EXPECT_LT((a_from_b.Inverse() * (a_from_b * p) - p).norm(), 1e-12);
  }
}

TEST(Rigid3d, CenterIsMappedToOrigin) {
  Rng rng(2);
  const Rigid3d cam_from_world(RandomRotation(&rng), Eigen::Vector3d(1, -2, 3));
  EXPECT_LT((cam_from_world * cam_from_world.Center()).norm(), 1e-12);
}

TEST(Rigid3d, MatrixRoundTrip) {
  Rng rng(3);
  const Rigid3d t(RandomRotation(&rng), Eigen::Vector3d(0.1, 0.2, 0.3));
  const Rigid3d back = Rigid3d::FromMatrix(t.ToMatrix());
  EXPECT_LT(RotationDistanceDeg(t.rotation, back.rotation), 1e-10);
  EXPECT_LT((t.translation - back.translation).norm(), 1e-14);
}

TEST(Sim3d, ComposeInverseAndPoints) {
  Rng rng(4);
  const Sim3d a(2.5, RandomRotation(&rng), Eigen::Vector3d(1, 2, 3));
  const Sim3d b(0.3, RandomRotation(&rng), Eigen::Vector3d(-1, 0, 4));
  const Eigen::Vector3d p(0.5, -0.25, 2);
  EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
  EXPECT_LT((a.Inverse() * (a * p) - p).norm(), 1e-12);
}

TEST(Sim3d, TransformedCameraSeesTransformedPointAtSameDirection) {
  // A point and a camera moved by the same similarity: the point's direction in the camera (and
  // hence its projection) is unchanged, its depth scales by s, and the centre moves with the point.
  Rng rng(5);
  const Sim3d new_from_old(3.0, RandomRotation(&rng), Eigen::Vector3d(5, -1, 2));
  const Rigid3d cam_from_old(RandomRotation(&rng), Eigen::Vector3d(0.2, 0.1, 4));
  const Eigen::Vector3d p_old(0.3, -0.4, 1.0);
  const Rigid3d cam_from_new = new_from_old.TransformCamFromWorld(cam_from_old);
  const Eigen::Vector3d a = cam_from_old * p_old;
  const Eigen::Vector3d b = cam_from_new * (new_from_old * p_old);
  EXPECT_LT((b - 3.0 * a).norm(), 1e-12);
  EXPECT_LT((cam_from_new.Center() - new_from_old * cam_from_old.Center()).norm(), 1e-12);
}

TEST(Rotation, AngleIsAccurateForTinyAndLargeAngles) {
  for (double deg : {1e-7, 1e-3, 0.1, 45.0, 179.9}) {
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized()));
    EXPECT_NEAR(RotationAngleDeg(q), deg, 1e-9 * std::max(1.0, deg)) << deg;
    // q and -q are the same rotation.
    EXPECT_NEAR(RotationAngleDeg(Eigen::Quaterniond(-q.coeffs())), deg, 1e-9 * std::max(1.0, deg));
  }
}

}  // namespace
}  // namespace mvr
