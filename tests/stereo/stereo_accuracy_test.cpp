// Accuracy on the rendered `stereo` scene (datasets-synthetic/stereo.json: 4 rectified 640x480
// pairs, disparities ~11..122 px, occlusions beside every object): this module's SGM against
// OpenCV's StereoSGBM (MODE_SGBM_3WAY).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "mvr/pipeline/stereo_dataset.h"
#include "mvr/synth/renderer.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string StereoScene() {
  return EnsureSceneRendered(test::SourceDir() + "/datasets-synthetic/stereo.json", 0,
                             test::FixtureCacheDir() + "/synth");
}

TEST(StereoAccuracy, SgmBeatsOpenCvSgbmOnTheRenderedScene) {
  const std::string scene = StereoScene();
  StereoEvaluationOptions o;
  o.match.num_disparities = 128;
  o.match.num_threads = 2;
  o.repetitions = 1;
  for (const char* name : {"sgm", "opencv-sgbm"}) {
    StereoVariant v;
    ASSERT_TRUE(StereoVariantFromName(name, o.match.sgm, &v));
    o.variants.push_back(v);
  }
  const StereoEvaluation ev = EvaluateStereoDataset(scene, o);
  ASSERT_EQ(ev.pairs.size(), 4u);
  const DisparityMetrics& sgm = ev.mean[0].metrics;
  const DisparityMetrics& sgbm = ev.mean[1].metrics;
  // Measured when written: SGM bad-2 2.1%, coverage 98.1%, EPE 0.19; SGBM_3WAY bad-2 18.3%.
  EXPECT_LT(sgm.bad2, 0.04);
  EXPECT_LT(sgm.bad2, 0.5 * sgbm.bad2);
  EXPECT_GT(sgm.coverage, 0.95);
  EXPECT_LT(sgm.epe, 0.3);
  for (const StereoPairEvaluation& pe : ev.pairs) {
    EXPECT_LT(pe.results[0].metrics.bad2, pe.results[1].metrics.bad2) << pe.left;
  }
}

}  // namespace
}  // namespace mvr
