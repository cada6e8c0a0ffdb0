#include "mvr/sfm/image_registration.h"

#include <gtest/gtest.h>

#include "mvr/sfm/initial_pair.h"
#include "mvr/sfm/next_view.h"
#include "mvr/sfm/triangulator.h"
#include "sfm_test_util.h"

namespace mvr {
namespace {

// Images 1..n-1 registered at their true poses and triangulated; image n left.
struct Partial {
  explicit Partial(int n, uint64_t seed)
      : f(test::MakeOrbitGroundTruth(n, 3000, 500, 640, 480, seed)) {
    Triangulator triangulator(f.graph, &f.rec, {});
    for (image_t id = 1; id < static_cast<image_t>(n); ++id) {
      f.RegisterAtTruth(id);
      triangulator.TriangulateImage(id);
    }
  }
  test::GraphFixture f;
};

TEST(ImageRegistration, RegistersAtTheTruePose) {
  Partial p(12, 1);
  const RegistrationReport r = RegisterImage(p.f.graph, 12, {}, 0, &p.f.rec);
  ASSERT_TRUE(r.success) << r.reason;
  EXPECT_GT(r.num_inliers, 100u);
  EXPECT_GE(r.num_correspondences, r.num_inliers);
  EXPECT_GT(r.num_observations_added, 100u);
  const Image& image = p.f.rec.GetImage(12);
  const Image& truth = p.f.input.gt.GetImage(12);
  EXPECT_TRUE(image.registered);
  EXPECT_LT(RotationDistanceDeg(image.cam_from_world.rotation, truth.cam_from_world.rotation), 0.1);
  EXPECT_LT((image.ProjectionCenter() - truth.ProjectionCenter()).norm(), 0.01);
  p.f.rec.Validate();
  // Registering it twice is a bug of the caller.
  EXPECT_THROW(RegisterImage(p.f.graph, 12, {}, 0, &p.f.rec), InternalError);
}

TEST(ImageRegistration, TooFewCorrespondencesIsAPlainFailure) {
  Partial p(12, 2);
  RegistrationOptions o;
  o.min_num_inliers = 100000;
  const RegistrationReport r = RegisterImage(p.f.graph, 12, o, 0, &p.f.rec);
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.reason.empty());
  EXPECT_FALSE(p.f.rec.GetImage(12).registered);
  EXPECT_EQ(p.f.rec.GetImage(12).NumPoints3D(), 0u);
}

TEST(NextView, PrefersImagesThatSeeManyPointsAllOver) {
  Partial p(12, 3);
  std::vector<char> excluded(13, 0);
  const std::vector<NextViewCandidate> c = RankNextViews(p.f.graph, p.f.rec, excluded, {});
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].image_id, 12u);
  EXPECT_GT(c[0].num_visible_points, 100u);
  excluded[12] = 1;
  EXPECT_TRUE(RankNextViews(p.f.graph, p.f.rec, excluded, {}).empty());
  // With only image 1 registered (and its points), its ring neighbours 2 and 12 come first.
  test::GraphFixture g(test::MakeOrbitGroundTruth(12, 3000, 500, 640, 480, 4));
  g.RegisterAtTruth(1);
  g.RegisterAtTruth(2);
  Triangulator t(g.graph, &g.rec, {});
  t.TriangulateImage(2);
  const std::vector<NextViewCandidate> d =
      RankNextViews(g.graph, g.rec, std::vector<char>(13, 0), {});
  ASSERT_GE(d.size(), 2u);
  EXPECT_TRUE(d[0].image_id == 3 || d[0].image_id == 12) << d[0].image_id;
  for (size_t k = 1; k < d.size(); ++k) EXPECT_GE(d[k - 1].score, d[k].score);
}

TEST(InitialPair, TripletCheckDemotesAWrongTwoViewPose) {
  test::GraphFixture f(test::MakeOrbitGroundTruth(12, 3000, 500, 640, 480, 5));
  // Corrupt the stored rotation of the strongest pair.
  std::vector<char> allowed(13, 1);
  InitialPairOptions o;
  const std::vector<uint32_t> ranked = RankInitialPairs(f.graph, allowed, o, o.min_tri_angle_deg);
  ASSERT_FALSE(ranked.empty());
  const uint32_t best = ranked[0];
  int consistent, inconsistent;
  CheckPairTriplets(f.graph, best, o.triplet_max_rotation_error_deg, &consistent, &inconsistent);
  EXPECT_GT(consistent, 0);
  EXPECT_GE(consistent, inconsistent);

  std::vector<ImagePairMatches> pairs = f.input.matches.pairs;
  const CorrespondenceGraphPair& bp = f.graph.pairs()[best];
  for (ImagePairMatches& p : pairs) {
    if (p.image_id1 == bp.image_id1 && p.image_id2 == bp.image_id2) {
      p.geometry.cam2_from_cam1.rotation =
          Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())) *
          p.geometry.cam2_from_cam1.rotation;
    }
  }
  std::vector<uint32_t> counts;
  for (const FeatureSet& fs : f.input.features) counts.push_back(fs.keypoints.size());
  CorrespondenceGraph bad;
  bad.Build(counts, pairs, {});
  const int index = bad.PairIndex(bp.image_id1, bp.image_id2);
  CheckPairTriplets(bad, index, o.triplet_max_rotation_error_deg, &consistent, &inconsistent);
  EXPECT_EQ(consistent, 0);
  EXPECT_GT(inconsistent, 0);
  const std::vector<uint32_t> reranked = RankInitialPairs(bad, allowed, o, o.min_tri_angle_deg);
  EXPECT_NE(reranked[0], static_cast<uint32_t>(index));
}

TEST(InitialPair, InitializesWithTheRelativePoseAndPoints) {
  test::GraphFixture f(test::MakeOrbitGroundTruth(12, 3000, 500, 640, 480, 6));
  std::vector<char> allowed(13, 1);
  InitialPairOptions o;
  const std::vector<uint32_t> ranked = RankInitialPairs(f.graph, allowed, o, o.min_tri_angle_deg);
  ASSERT_FALSE(ranked.empty());
  const InitialPairReport r =
      InitializeFromPair(f.graph, ranked[0], o, {}, o.min_tri_angle_deg, 0, &f.rec);
  ASSERT_TRUE(r.success) << r.reason;
  EXPECT_GE(r.num_points, static_cast<size_t>(o.min_num_points));
  EXPECT_GE(r.median_tri_angle_deg, o.min_tri_angle_deg);
  EXPECT_EQ(f.rec.NumRegImages(), 2u);
  const Rigid3d est = f.rec.GetImage(r.image_id2).cam_from_world *
                      f.rec.GetImage(r.image_id1).cam_from_world.Inverse();
  const Rigid3d truth = f.input.gt.GetImage(r.image_id2).cam_from_world *
                        f.input.gt.GetImage(r.image_id1).cam_from_world.Inverse();
  EXPECT_LT(RotationDistanceDeg(est.rotation, truth.rotation), 0.3);
  EXPECT_LT(
      std::acos(std::min(1.0, est.translation.normalized().dot(truth.translation.normalized()))) *
          180 / M_PI,
      0.5);
  EXPECT_NEAR(est.translation.norm(), 1.0, 1e-9);  // unit baseline
  f.rec.Validate();
  // An impossible demand fails without touching the model.
  InitialPairOptions strict = o;
  strict.min_num_points = 100000;
  test::GraphFixture g(test::MakeOrbitGroundTruth(12, 3000, 500, 640, 480, 6));
  const InitialPairReport s =
      InitializeFromPair(g.graph, ranked[0], strict, {}, o.min_tri_angle_deg, 0, &g.rec);
  EXPECT_FALSE(s.success);
  EXPECT_EQ(g.rec.NumRegImages(), 0u);
  EXPECT_EQ(g.rec.NumPoints3D(), 0u);
}

}  // namespace
}  // namespace mvr
