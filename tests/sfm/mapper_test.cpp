#include "mvr/sfm/incremental_mapper.h"

#include <gtest/gtest.h>

#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/mapping.h"
#include "sfm_test_scenes.h"

namespace mvr {
namespace {

MappingOptions KnownIntrinsics(const Reconstruction& gt) {
  MappingOptions o;
  const Camera& c = gt.Cameras().begin()->second;
  o.camera.model = c.ModelName();
  o.camera.params = c.params;
  o.num_threads = 2;
  return o;
}

TEST(Mapper, SmallOrbitRegistersEveryImageAccurately) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(12, 1500, 500, 640, 480, 1);
  test::SceneNoiseOptions noise;
  noise.random_seed = 2;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  const MappingResult result = RunMapping(input.matches, input.features, KnownIntrinsics(gt));
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  ASSERT_EQ(result.models.size(), 1u);
  const Reconstruction& model = result.models[0];
  model.Validate();
  EXPECT_EQ(model.NumRegImages(), 12u);
  const ModelComparison c = CompareModels(gt, model);
  EXPECT_LT(c.rotation_error_deg.median, 0.05) << FormatModelComparison(c, false);
  EXPECT_LT(c.center_error_rel.median, 1e-3) << FormatModelComparison(c, false);
  EXPECT_LT(model.ComputeMeanReprojectionError(), 0.5);
  std::printf("%s\n%s\n", result.summary.Brief().c_str(), FormatModelComparison(c, false).c_str());
}

}  // namespace
}  // namespace mvr
