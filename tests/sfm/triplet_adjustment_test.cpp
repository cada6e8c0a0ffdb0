#include "mvr/sfm/triplet_adjustment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace mvr {
namespace {

double AngleDeg(const Eigen::Quaterniond& q) {
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())) * 180.0 / M_PI;
}

// Three cameras 20 degrees apart on a ring around a small object, seen with a long focal
// length (near-affine views, where two views leave the bas-relief ambiguity).
struct Scene {
  std::array<Rigid3d, 3> cam_from_world;
  TripletProblem problem;
};

Scene MakeScene(size_t num_points, uint64_t seed) {
  Scene s;
  const double f = 3000.0;
  for (int v = 0; v < 3; ++v) {
    const double a = (v * 20.0) * M_PI / 180.0;
    const Eigen::Vector3d center(10.0 * std::sin(a), 0.3 * v, -10.0 * std::cos(a));
    // Looking at the origin, y down.
    const Eigen::Vector3d z = -center.normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R << x.transpose(), y.transpose(), z.transpose();
    s.cam_from_world[v] = Rigid3d(Eigen::Quaterniond(R), -(R * center));
    s.problem.focal[v] = f;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> box(-1.0, 1.0);
  std::normal_distribution<double> pixel(0.0, 0.3);
  for (size_t n = 0; n < num_points; ++n) {
    const Eigen::Vector3d X(box(rng), box(rng), box(rng));
    std::array<Eigen::Vector2d, 3> obs;
    for (int v = 0; v < 3; ++v) {
      obs[v] =
          (s.cam_from_world[v] * X).hnormalized() + Eigen::Vector2d(pixel(rng), pixel(rng)) / f;
    }
    s.problem.points.push_back(obs);
  }
  int e = 0;
  for (const auto& [u, v] : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
    Rigid3d rel = s.cam_from_world[v] * s.cam_from_world[u].Inverse();
    rel.translation.normalize();
    s.problem.pair_poses[e++] = rel;
  }
  return s;
}

Eigen::Quaterniond TrueRelative(const Scene& s, int e) {
  const int u = e == 2 ? 1 : 0, v = e == 0 ? 1 : 2;
  return s.cam_from_world[v].rotation * s.cam_from_world[u].rotation.conjugate();
}

// A relief-like error: the pair's rotation turned about the image's vertical axis (the axis of
// the ring), as a two-view fit of near-affine views can be.
void CorruptPair(Scene* s, int e, double deg) {
  Rigid3d& p = s->problem.pair_poses[e];
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY())) *
               p.rotation;
}

TEST(TripletAdjustment, ARelief_likePairRotationIsCorrectedByTheThirdView) {
  for (const int bad : {0, 1, 2}) {
    Scene s = MakeScene(150, 1 + bad);
    CorruptPair(&s, bad, 15.0);
    ASSERT_GT(AngleDeg(s.problem.pair_poses[bad].rotation.conjugate() * TrueRelative(s, bad)),
              14.0);
    const TripletSolution r = AdjustTriplet(s.problem, {});
    ASSERT_TRUE(r.success) << bad;
    EXPECT_GE(r.num_inliers, 145u) << bad;
    EXPECT_LT(r.sigma_px, 0.6) << bad;  // the noise is 0.3 px
    for (int e = 0; e < 3; ++e) {
      EXPECT_LT(AngleDeg(r.rotations[e].conjugate() * TrueRelative(s, e)), 0.3)
          << "corrupted pair " << bad << ", pair " << e;
    }
  }
}

TEST(TripletAdjustment, APairMissingFromTheTriangleIsEstimatedToo) {
  Scene s = MakeScene(100, 7);
  s.problem.has_pair[1] = false;  // (0,2) not verified: chained through view 1
  s.problem.pair_poses[1] = Rigid3d();
  CorruptPair(&s, 0, 10.0);
  const TripletSolution r = AdjustTriplet(s.problem, {});
  ASSERT_TRUE(r.success);
  for (int e = 0; e < 3; ++e) {
    EXPECT_LT(AngleDeg(r.rotations[e].conjugate() * TrueRelative(s, e)), 0.3) << "pair " << e;
  }
}

TEST(TripletAdjustment, TooFewPointsIsNoSolution) {
  const Scene s = MakeScene(5, 3);
  TripletAdjustmentOptions o;
  o.min_tracks = 8;
  EXPECT_FALSE(AdjustTriplet(s.problem, o).success);
  o.min_tracks = 4;  // below the minimum the options allow
  EXPECT_THROW(AdjustTriplet(s.problem, o), std::exception);
}

}  // namespace
}  // namespace mvr
