#include "mvr/sfm/global_mapper.h"

#include <gtest/gtest.h>

#include <random>

#include "mvr/core/rigid3.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/mapping.h"
#include "sfm_test_scenes.h"

namespace mvr {
namespace {

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * 180.0 / M_PI;
}

Eigen::Quaterniond RandomRotation(std::mt19937_64* rng, double max_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_deg * M_PI / 180.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(*rng), n(*rng), n(*rng)).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(u(*rng), axis));
}

// A view graph of n images where each image is paired with its next `degree` neighbours on a
// ring; relative rotations with noise, and `outliers` of them replaced by random rotations.
struct ViewGraph {
  std::map<image_t, Eigen::Quaterniond> truth;
  std::vector<RotationAveragingPair> pairs;
  std::set<size_t> outliers;
};

ViewGraph MakeViewGraph(int n, int degree, double noise_deg, double outlier_ratio, uint64_t seed) {
  std::mt19937_64 rng(seed);
  ViewGraph g;
  for (int i = 1; i <= n; ++i) g.truth[i] = RandomRotation(&rng, 180.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 1; i <= n; ++i) {
    for (int d = 1; d <= degree; ++d) {
      const image_t j = static_cast<image_t>((i - 1 + d) % n + 1);
      RotationAveragingPair p;
      p.image_id1 = std::min<image_t>(i, j);
      p.image_id2 = std::max<image_t>(i, j);
      p.cam2_from_cam1 = g.truth[p.image_id2] * g.truth[p.image_id1].conjugate();
      p.cam2_from_cam1 = RandomRotation(&rng, noise_deg) * p.cam2_from_cam1;
      if (u(rng) < outlier_ratio) {
        p.cam2_from_cam1 = RandomRotation(&rng, 180.0);
        g.outliers.insert(g.pairs.size());
      }
      p.weight = 100;
      g.pairs.push_back(p);
    }
  }
  return g;
}

// Rotation errors after the best global rotation (the gauge): fixed on the first image.
std::vector<double> Errors(const ViewGraph& g, const RotationAveragingResult& r) {
  const image_t first = r.cam_from_world.begin()->first;
  const Eigen::Quaterniond align = r.cam_from_world.at(first).conjugate() * g.truth.at(first);
  std::vector<double> errors;
  for (const auto& [id, q] : r.cam_from_world)
    errors.push_back(AngleDeg(q * align, g.truth.at(id)));
  return errors;
}

TEST(RotationAveraging, ExactRelativeRotationsGiveTheTruth) {
  const ViewGraph g = MakeViewGraph(20, 3, 0.0, 0.0, 1);
  const RotationAveragingResult r = AverageRotations(g.pairs, {});
  ASSERT_EQ(r.cam_from_world.size(), 20u);
  EXPECT_TRUE(r.outlier_pairs.empty());
  for (double e : Errors(g, r)) EXPECT_LT(e, 1e-6);
}

TEST(RotationAveraging, OutlierPairsAreFoundAndNoiseAveraged) {
  for (const double outliers : {0.1, 0.3}) {
    const ViewGraph g = MakeViewGraph(40, 5, 1.0, outliers, 2);
    const RotationAveragingResult r = AverageRotations(g.pairs, {});
    ASSERT_EQ(r.cam_from_world.size(), 40u) << outliers;
    std::vector<double> e = Errors(g, r);
    std::sort(e.begin(), e.end());
    // Averaging over five pairs per image beats the 1 degree noise of each pair.
    EXPECT_LT(e[e.size() / 2], 1.0) << outliers;
    EXPECT_LT(e.back(), 3.0) << outliers;
    // Every random pair is among the reported outliers (all of them are far off).
    const std::set<size_t> found(r.outlier_pairs.begin(), r.outlier_pairs.end());
    for (size_t k : g.outliers) EXPECT_TRUE(found.count(k)) << "pair " << k;
    EXPECT_LT(found.size(), g.outliers.size() + g.pairs.size() / 10);
  }
}

TEST(RotationAveraging, LargestComponentOnly) {
  ViewGraph a = MakeViewGraph(10, 2, 0.0, 0.0, 3);
  const ViewGraph b = MakeViewGraph(5, 2, 0.0, 0.0, 4);
  for (RotationAveragingPair p : b.pairs) {
    p.image_id1 += 100;
    p.image_id2 += 100;
    a.pairs.push_back(p);
  }
  const RotationAveragingResult r = AverageRotations(a.pairs, {});
  EXPECT_EQ(r.cam_from_world.size(), 10u);
  for (const auto& [id, q] : r.cam_from_world) EXPECT_LT(id, 100u);
}

TEST(GlobalPositioning, RecoversCentresAndPointsUpToASimilarity) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::map<image_t, Eigen::Vector3d> centers;
  for (image_t i = 1; i <= 8; ++i) centers[i] = Eigen::Vector3d(u(rng), u(rng), u(rng) - 20.0);
  std::vector<Eigen::Vector3d> points(300);
  for (auto& p : points) p = Eigen::Vector3d(u(rng), u(rng), u(rng));
  std::vector<PositioningRay> rays;
  for (uint32_t k = 0; k < points.size(); ++k) {
    for (const auto& [id, c] : centers) rays.push_back({id, k, (points[k] - c).normalized()});
  }
  const PositioningResult r = PositionCamerasAndPoints(rays, points.size(), {}, 7, 2);
  ASSERT_TRUE(r.success);
  ASSERT_EQ(r.centers.size(), centers.size());
  // Relative geometry: the direction from every camera to every other one.
  for (const auto& [a, ca] : centers) {
    for (const auto& [b, cb] : centers) {
      if (a >= b) continue;
      const Eigen::Vector3d truth = (cb - ca).normalized();
      const Eigen::Vector3d est = (r.centers.at(b) - r.centers.at(a)).normalized();
      EXPECT_LT(std::acos(std::min(1.0, truth.dot(est))) * 180 / M_PI, 0.5) << a << " " << b;
    }
  }
}

MappingOptions KnownIntrinsics(const Reconstruction& gt, MapperType type) {
  MappingOptions o;
  const Camera& c = gt.Cameras().begin()->second;
  o.camera.model = c.ModelName();
  o.camera.params = c.params;
  o.num_threads = 2;
  o.mapper_type = type;
  return o;
}

TEST(GlobalMapper, OrbitRegistersEveryViewAccurately) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(16, 4000, 500, 640, 480, 11);
  test::SceneNoiseOptions noise;
  noise.random_seed = 12;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  const MappingResult result =
      RunMapping(input.matches, input.features, KnownIntrinsics(gt, MapperType::kGlobal));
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
      RunMapping(input.matches, input.features, KnownIntrinsics(gt, MapperType::kAuto));
  ASSERT_TRUE(result.summary.success);
  EXPECT_EQ(result.summary.mapper_name, "incremental");
  EXPECT_FALSE(result.summary.ran_global);
  EXPECT_EQ(result.models[0].NumRegImages(), 10u);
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
