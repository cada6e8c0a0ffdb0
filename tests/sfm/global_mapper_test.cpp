#include "mvr/sfm/global_mapper.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "mvr/core/rigid3.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/mapping.h"
#include "mvr/sfm/synthetic_view_graph.h"
#include "sfm_test_scenes.h"

namespace mvr {
namespace {

SyntheticViewGraph Graph(int n, double noise_deg, double outliers, uint64_t seed,
                         int ring_degree = 3) {
  SyntheticViewGraphOptions o;
  o.num_images = n;
  o.ring_degree = ring_degree;
  o.rotation_noise_deg = noise_deg;
  o.outlier_ratio = outliers;
  o.seed = seed;
  return MakeSyntheticViewGraph(o);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

TEST(RotationAveraging, ExactRelativeRotationsGiveTheTruth) {
  const SyntheticViewGraph g = Graph(20, 0.0, 0.0, 1);
  const RotationAveragingResult r = AverageRotations(g.pairs, {});
  ASSERT_EQ(r.cam_from_world.size(), 20u);
  EXPECT_TRUE(r.outlier_pairs.empty());
  for (double e : RotationErrorsDeg(g.cam_from_world, r.cam_from_world)) EXPECT_LT(e, 1e-6);
}

TEST(RotationAveraging, OutlierPairsAreFoundAndNoiseAveraged) {
  for (const double outliers : {0.1, 0.3}) {
    // Five ring neighbours each (plus random pairs): every image keeps inlier pairs.
    const SyntheticViewGraph g = Graph(40, 1.0, outliers, 2, 5);
    const RotationAveragingResult r = AverageRotations(g.pairs, {});
    ASSERT_EQ(r.cam_from_world.size(), 40u) << outliers;
    const std::vector<double> e = RotationErrorsDeg(g.cam_from_world, r.cam_from_world);
    // Averaging over several pairs per image beats the 1 degree noise of each pair.
    EXPECT_LT(Median(e), 1.0) << outliers;
    EXPECT_LT(*std::max_element(e.begin(), e.end()), 3.0) << outliers;
    // Every random pair is among the reported outliers (all of them are far off).
    const std::set<size_t> found(r.outlier_pairs.begin(), r.outlier_pairs.end());
    for (size_t k : g.outlier_pairs) EXPECT_TRUE(found.count(k)) << "pair " << k;
    EXPECT_LT(found.size(), g.outlier_pairs.size() + g.pairs.size() / 10);
  }
}

TEST(RotationAveraging, LargestComponentOnly) {
  SyntheticViewGraph a = Graph(10, 0.0, 0.0, 3);
  const SyntheticViewGraph b = Graph(5, 0.0, 0.0, 4);
  for (RotationAveragingPair p : b.pairs) {
    p.image_id1 += 100;
    p.image_id2 += 100;
    a.pairs.push_back(p);
  }
  const RotationAveragingResult r = AverageRotations(a.pairs, {});
  EXPECT_EQ(r.cam_from_world.size(), 10u);
  for (const auto& [id, q] : r.cam_from_world) EXPECT_LT(id, 100u);
}

TEST(RotationAveraging, PairReliabilityScalesInliersByTheTriangulationAngle) {
  EXPECT_DOUBLE_EQ(RotationPairReliability(200, 10.0, 2.0), 200.0);  // capped at the inliers
  EXPECT_DOUBLE_EQ(RotationPairReliability(200, 0.5, 2.0), 50.0);
  EXPECT_DOUBLE_EQ(RotationPairReliability(200, 0.0, 2.0), 2.0);    // floored
  EXPECT_DOUBLE_EQ(RotationPairReliability(200, 0.5, 0.0), 200.0);  // off: the inliers only
}

// A ring whose neighbour pairs are each in two triangles; every fourth neighbour pair has a
// rotation off by 15 degrees with many inliers that barely triangulate (a narrow-field-of-view
// pair on the wrong side of the bas-relief ambiguity). Ranked by inliers alone, the wrong pairs
// outvote the correct ones in their triangles; ranked by reliability, they are the ones blamed.
TEST(RotationAveraging, ReliabilityWeightsBlameTheWrongPairsOfBasReliefTriangles) {
  SyntheticViewGraphOptions o;
  o.num_images = 16;
  o.ring_degree = 2;
  o.num_random_pairs = 0;
  o.seed = 5;
  const SyntheticViewGraph g = MakeSyntheticViewGraph(o);
  auto averaged = [&](double reliable_tri_angle_deg, std::set<size_t>* wrong) {
    std::vector<RotationAveragingPair> pairs = g.pairs;
    for (size_t k = 0; k < pairs.size(); ++k) {
      RotationAveragingPair& p = pairs[k];
      const bool neighbours = p.image_id2 == p.image_id1 + 1;
      const bool corrupt = neighbours && p.image_id1 % 4 == 1;
      if (corrupt) {
        wrong->insert(k);
        p.cam2_from_cam1 =
            Eigen::Quaterniond(Eigen::AngleAxisd(15.0 * M_PI / 180, Eigen::Vector3d::UnitY())) *
            p.cam2_from_cam1;
      }
      p.weight = corrupt ? RotationPairReliability(300, 0.3, reliable_tri_angle_deg)
                         : RotationPairReliability(100, 12.0, reliable_tri_angle_deg);
    }
    return AverageRotations(pairs, {});
  };
  std::set<size_t> wrong;
  const RotationAveragingResult by_inliers = averaged(0.0, &wrong);
  ASSERT_EQ(wrong.size(), 4u);
  const std::vector<double> e0 = RotationErrorsDeg(g.cam_from_world, by_inliers.cam_from_world);
  EXPECT_GT(*std::max_element(e0.begin(), e0.end()), 2.0);

  wrong.clear();
  const RotationAveragingResult reliable = averaged(2.0, &wrong);
  ASSERT_EQ(reliable.cam_from_world.size(), 16u);
  const std::vector<double> e = RotationErrorsDeg(g.cam_from_world, reliable.cam_from_world);
  EXPECT_LT(*std::max_element(e.begin(), e.end()), 1e-3);
  const std::set<size_t> found(reliable.outlier_pairs.begin(), reliable.outlier_pairs.end());
  for (size_t k : wrong) EXPECT_TRUE(found.count(k)) << "pair " << k;
}

TEST(GlobalPositioning, RecoversCentresUpToASimilarityDespiteOutlierRays) {
  for (const double outliers : {0.0, 0.2}) {
    SyntheticViewGraphOptions o;
    o.num_images = 12;
    o.num_points = 300;
    o.ray_outlier_ratio = outliers;
    o.seed = 5;
    const SyntheticViewGraph g = MakeSyntheticViewGraph(o);
    const PositioningResult r = PositionCamerasAndPoints(g.rays, g.points.size(), {}, 7, 2);
    ASSERT_TRUE(r.success);
    ASSERT_EQ(r.centers.size(), g.centers.size());
    const std::vector<double> e = CenterDirectionErrorsDeg(g.centers, r.centers);
    EXPECT_LT(Median(e), outliers > 0 ? 1.0 : 0.1) << outliers;
    EXPECT_LT(*std::max_element(e.begin(), e.end()), outliers > 0 ? 5.0 : 0.5) << outliers;
  }
}

TEST(GlobalMapper, OrbitRegistersEveryViewAccurately) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(16, 4000, 500, 640, 480, 11);
  test::SceneNoiseOptions noise;
  noise.random_seed = 12;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  const MappingResult result =
      RunMapping(input.matches, input.features, test::KnownIntrinsics(gt, MapperType::kGlobal));
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  ASSERT_EQ(result.models.size(), 1u);
  EXPECT_EQ(result.summary.mapper_name, "global");
  const Reconstruction& model = result.models[0];
  model.Validate();
  EXPECT_EQ(model.NumRegImages(), 16u);
  const ModelComparison c = CompareModels(gt, model);
  const ModelComparison oracle = CompareModels(gt, test::OracleAdjustment(input));
  EXPECT_LT(c.rotation_error_deg.median, 1.5 * oracle.rotation_error_deg.median + 0.002)
      << FormatModelComparison(c, false);
  EXPECT_LT(model.ComputeMeanReprojectionError(), 0.5);
  for (const auto& [id, p] : model.Points3D()) ASSERT_TRUE(p.xyz.allFinite());
}

TEST(GlobalMapper, AutoKeepsTheIncrementalModelWhenItRegistersEverything) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 13);
  test::SceneNoiseOptions noise;
  noise.random_seed = 14;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  const MappingResult result =
      RunMapping(input.matches, input.features, test::KnownIntrinsics(gt, MapperType::kAuto));
  ASSERT_TRUE(result.summary.success);
  EXPECT_EQ(result.summary.mapper_name, "incremental");
  EXPECT_FALSE(result.summary.ran_global);
  EXPECT_EQ(result.models[0].NumRegImages(), 10u);
}

// A model of the given images on a ring, each rotated by `twist` about its optical axis.
Reconstruction RingModel(const std::vector<image_t>& ids, double twist_deg = 0.0) {
  Reconstruction r;
  Camera c;
  c.camera_id = 1;
  c.model_id = CameraModelId::kPinhole;
  c.width = 640;
  c.height = 480;
  c.params = {500, 500, 320, 240};
  r.AddCamera(c);
  for (image_t id : ids) {
    Image im;
    im.image_id = id;
    im.camera_id = 1;
    im.name = std::to_string(id) + ".png";
    r.AddImage(im);
    const double a = 0.3 * id;
    const Eigen::Quaterniond yaw(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()));
    const Eigen::Quaterniond roll(
        Eigen::AngleAxisd(twist_deg * M_PI / 180 * (id % 2 ? 1 : -1), Eigen::Vector3d::UnitZ()));
    r.RegisterImage(id, Rigid3d(roll * yaw, Eigen::Vector3d(0, 0, 4)));
  }
  return r;
}

TEST(GlobalModelChoice, TakesAGlobalModelThatExtendsAndAgreesWithTheIncrementalOne) {
  const std::vector<Reconstruction> inc = {RingModel({1, 2, 3, 4, 5, 6})};
  // The same views in another gauge, plus four more.
  Reconstruction global = RingModel({1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  global.Transform(Sim3d(2.0, Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX())),
                         Eigen::Vector3d(1, 2, 3)));
  const GlobalModelChoice c = ChooseGlobalModel({global}, inc);
  EXPECT_TRUE(c.take_global) << c.reason;
  EXPECT_NE(c.reason.find("10 against 6 views"), std::string::npos) << c.reason;
  // Nothing incremental to lose, nothing global to gain.
  EXPECT_TRUE(ChooseGlobalModel({global}, {}).take_global);
  EXPECT_FALSE(ChooseGlobalModel({}, inc).take_global);
  // Fewer views: the incremental model stays.
  EXPECT_FALSE(
      ChooseGlobalModel({RingModel({1, 2, 3, 4})}, {RingModel({1, 2, 3, 4, 5})}).take_global);
}

TEST(GlobalModelChoice, KeepsTheIncrementalModelAgainstADisjointOrDisagreeingGlobalOne) {
  const std::vector<Reconstruction> inc = {RingModel({1, 2, 3, 4, 5, 6})};
  // More views, but of another part of the view graph (the mirrored cluster of a near-affine ring).
  const GlobalModelChoice disjoint = ChooseGlobalModel({RingModel({7, 8, 9, 10, 11, 12, 13})}, inc);
  EXPECT_FALSE(disjoint.take_global);
  EXPECT_NE(disjoint.reason.find("only 0 of the incremental model's 6 views"), std::string::npos)
      << disjoint.reason;
  // More views holding the same ones, but turned about 10 degrees against each other there.
  const GlobalModelChoice twisted =
      ChooseGlobalModel({RingModel({1, 2, 3, 4, 5, 6, 7, 8}, 5.0)}, inc);
  EXPECT_FALSE(twisted.take_global);
  EXPECT_NE(twisted.reason.find("differ by"), std::string::npos) << twisted.reason;
  // Within the tolerance: taken.
  EXPECT_TRUE(ChooseGlobalModel({RingModel({1, 2, 3, 4, 5, 6, 7, 8}, 1.0)}, inc).take_global);
}

TEST(MapperType, NamesRoundTrip) {
  for (MapperType t : {MapperType::kIncremental, MapperType::kGlobal, MapperType::kAuto}) {
    MapperType back;
    ASSERT_TRUE(ParseMapperType(MapperTypeName(t), &back));
    EXPECT_EQ(back, t);
  }
  MapperType unused;
  EXPECT_FALSE(ParseMapperType("glomap", &unused));
}

}  // namespace
}  // namespace mvr
