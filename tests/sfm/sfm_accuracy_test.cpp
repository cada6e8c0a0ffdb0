// End-to-end accuracy of the mapper against ground truth (ctest label accuracy).
//
// Inputs are made the way the features and matching stages make them (sfm_test_scenes.h):
// keypoints with 0.5 px RMS noise and clutter, verified pairs with injected outlier matches. The
// scenes are synthetic (an orbit around an object, a walk around a closed loop) and the rendered
// scenes of the synth module (orbit, turntable, walk; their ground-truth points carry the true
// visibility, occlusions included).
#include <gtest/gtest.h>

#include "mvr/eval/pose_metrics.h"
#include "mvr/eval/sfm_metrics.h"
#include "mvr/io/colmap_model.h"
#include "mvr/sfm/mapping.h"
#include "mvr/synth/renderer.h"
#include "sfm_test_scenes.h"
#include "test_support.h"

namespace mvr {
namespace {

// The acceptance thresholds: every image registered; after Sim(3) alignment median
// rotation error <= 0.05 deg and median centre error <= 0.1% of the scene extent; mean
// reprojection error <= 0.5 px.
void ExpectAccurate(const Reconstruction& gt, const MappingResult& result,
                    const std::string& what) {
  ASSERT_TRUE(result.summary.success) << what << ": " << result.summary.Brief();
  ASSERT_EQ(result.models.size(), 1u) << what << ": " << result.summary.Brief();
  const Reconstruction& model = result.models[0];
  const ModelComparison c = CompareModels(gt, model);
  EXPECT_EQ(c.num_registered, c.num_gt_images) << what;
  EXPECT_LE(c.rotation_error_deg.median, 0.05) << what << "\n" << FormatModelComparison(c, false);
  EXPECT_LE(c.center_error_rel.median, 1e-3) << what << "\n" << FormatModelComparison(c, false);
  EXPECT_LE(model.ComputeMeanReprojectionError(), 0.5) << what;
  std::printf("[ accuracy ] %s: %s\n%s\n", what.c_str(), result.summary.Brief().c_str(),
              FormatModelComparison(c, false).c_str());
}

TEST(SfmAccuracy, Orbit36) {
  // 36 views, about 2,000 keypoints each.
  const Reconstruction gt = test::MakeOrbitGroundTruth(36, 9000, 500, 640, 480, 3);
  test::SceneNoiseOptions noise;
  noise.random_seed = 4;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  ExpectAccurate(gt, RunMapping(input.matches, input.features, test::KnownIntrinsics(gt)),
                 "orbit36 known intrinsics");
  MappingOptions estimated;
  estimated.num_threads = 2;
  ExpectAccurate(gt, RunMapping(input.matches, input.features, estimated),
                 "orbit36 estimated intrinsics");
}

TEST(SfmAccuracy, WalkLoopClosingRemovesTheDrift) {
  const Reconstruction gt = test::MakeWalkGroundTruth(60, 20000, 500, 640, 480, 5);
  test::SceneNoiseOptions noise;
  noise.random_seed = 6;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  MappingOptions o = test::KnownIntrinsics(gt);
  o.loop_closing = false;
  const MappingResult open = RunMapping(input.matches, input.features, o);
  o.loop_closing = true;
  const MappingResult closed = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(open.summary.success && closed.summary.success);
  EXPECT_EQ(open.models[0].NumRegImages(), 60u);
  ExpectAccurate(gt, closed, "walk60 with loop closing");
  const TrajectoryDrift without = ComputeTrajectoryDrift(gt, open.models[0]);
  const TrajectoryDrift with = ComputeTrajectoryDrift(gt, closed.models[0]);
  ASSERT_TRUE(without.valid && with.valid);
  EXPECT_LE(with.final_center_error_rel, 0.2 * without.final_center_error_rel)
      << "without: " << FormatTrajectoryDrift(without) << "\nwith: " << FormatTrajectoryDrift(with);
  std::printf("[ accuracy ] walk60 without loop closing: %s\n[ accuracy ] walk60 with: %s\n",
              FormatTrajectoryDrift(without).c_str(), FormatTrajectoryDrift(with).c_str());
}

// The partitioned mapper on a walk of 90 views in clusters of at most 30: every view in one
// merged model, as accurate as the mapper on the whole walk.
TEST(PartitionedMapper, WalkInThreeClustersMatchesTheWholeMapper) {
  const Reconstruction gt = test::MakeWalkGroundTruth(90, 20000, 500, 640, 480, 11);
  test::SceneNoiseOptions noise;
  noise.random_seed = 12;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  MappingOptions o = test::KnownIntrinsics(gt, MapperType::kIncremental);
  o.partition = PartitionMode::kOff;
  const MappingResult whole = RunMapping(input.matches, input.features, o);
  o.partition = PartitionMode::kOn;
  o.partitioned.partition.max_cluster_views = 30;
  const MappingResult part = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(whole.summary.success && part.summary.success) << part.summary.Brief();
  EXPECT_TRUE(part.summary.partitioned);
  EXPECT_GE(part.summary.partition.clusters.size(), 3u);
  EXPECT_EQ(part.summary.partition.num_refused, 0u);
  for (const auto& m : part.summary.partition.merges) {
    EXPECT_TRUE(m.alignment.success) << m.alignment.reason;
    EXPECT_LT(m.alignment.rotation_error_deg_median, 0.5);
  }
  ASSERT_EQ(part.models.size(), 1u);
  const ModelComparison cw = CompareModels(gt, whole.models[0]);
  const ModelComparison cp = CompareModels(gt, part.models[0]);
  EXPECT_EQ(cp.num_registered, 90u);
  EXPECT_LE(cp.rotation_error_deg.median, 1.5 * cw.rotation_error_deg.median + 1e-3)
      << "partitioned:\n"
      << FormatModelComparison(cp, false) << "\nwhole:\n"
      << FormatModelComparison(cw, false);
  EXPECT_LE(part.models[0].ComputeMeanReprojectionError(), 0.6);
  std::printf("[ partition ] whole: %s\n[ partition ] partitioned: %s\n",
              FormatModelComparison(cw, false).c_str(), FormatModelComparison(cp, false).c_str());
}

// The rendered scenes of the synth module: their ground-truth tracks turned into keypoints and
// verified matches (until the matching stage's own output is used).
// Dense ground truth (orbit, walk) is thinned to about 2,000 keypoints per image; in the walk,
// features live for at most max_track_run consecutive views (the ground truth follows a facade
// point along the whole street, no detector does).
void CheckRenderedScene(const std::string& scene, bool walk, double keep_ratio,
                        int max_track_run = 0, MapperType mapper = MapperType::kAuto) {
  const std::string dir =
      EnsureSceneRendered(ResolveSceneFile(scene), 0, test::FixtureCacheDir() + "/synth");
  const Reconstruction gt = ReadColmapText(dir + "/gt");
  test::SceneNoiseOptions noise;
  noise.random_seed = 7;
  noise.point_keep_ratio = keep_ratio;
  noise.max_track_run = max_track_run;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  MappingOptions options = test::KnownIntrinsics(gt);
  options.mapper_type = mapper;
  const MappingResult result = RunMapping(input.matches, input.features, options);
  ExpectAccurate(gt, result, "rendered " + scene + " (" + MapperTypeName(mapper) + " mapper)");
  if (walk) {
    MappingOptions o = test::KnownIntrinsics(gt);
    o.loop_closing = false;
    const MappingResult open = RunMapping(input.matches, input.features, o);
    ASSERT_TRUE(open.summary.success);
    const TrajectoryDrift without = ComputeTrajectoryDrift(gt, open.models[0]);
    const TrajectoryDrift with = ComputeTrajectoryDrift(gt, result.models[0]);
    EXPECT_LE(with.final_center_error_rel, 0.2 * without.final_center_error_rel)
        << "without: " << FormatTrajectoryDrift(without)
        << "\nwith: " << FormatTrajectoryDrift(with);
    std::printf("[ accuracy ] rendered %s without loop closing: %s\n[ accuracy ] with: %s\n",
                scene.c_str(), FormatTrajectoryDrift(without).c_str(),
                FormatTrajectoryDrift(with).c_str());
  }
}

TEST(SfmAccuracy, RenderedOrbit) {
  CheckRenderedScene("orbit", false, 0.25);
}
TEST(SfmAccuracy, RenderedTurntable) {
  CheckRenderedScene("turntable", false, 1.0);
}
TEST(SfmAccuracy, RenderedTurntableGlobalMapper) {
  CheckRenderedScene("turntable", false, 1.0, 0, MapperType::kGlobal);
}
TEST(SfmAccuracy, RenderedTurntableFewFeaturesAuto) {
  CheckRenderedScene("turntable", false, 0.15, 0, MapperType::kAuto);
}
TEST(SfmAccuracy, RenderedWalk) {
  CheckRenderedScene("walk", true, 0.5, 6);
}

}  // namespace
}  // namespace mvr
