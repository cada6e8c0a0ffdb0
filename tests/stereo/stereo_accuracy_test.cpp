// Accuracy on the rendered `stereo` scene (datasets-synthetic/stereo.json: 4 rectified 640x480
// pairs, disparities ~11..122 px, occlusions beside every object): this module's SGM against
// OpenCV's StereoSGBM (MODE_SGBM_3WAY), and the workspace mode's depth against the true depth.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "mvr/io/pfm.h"
#include "mvr/stereo/stereo_evaluation.h"
#include "mvr/stereo/stereo_pipeline.h"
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

TEST(StereoAccuracy, WorkspaceDepthMatchesTheTrueDepth) {
  const std::string scene = StereoScene();
  test::TempDir ws;
  for (const char* part : {"images", "gt", "stereo_pairs.txt"}) {
    fs::copy(fs::path(scene) / part, fs::path(ws.path()) / part, fs::copy_options::recursive);
  }
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  const StereoWorkspaceSummary s = RunStereoWorkspace(ws.path(), o);
  ASSERT_EQ(s.pairs.size(), 4u);
  EXPECT_EQ(s.num_failed, 0u);
  for (const StereoPairSummary& p : s.pairs) {
    EXPECT_TRUE(p.range_from_scene) << p.name;  // from the true points seen by both
    const std::string stem = fs::path(p.left_path).stem().string();
    const BitmapF z = ReadPfm(p.output_dir + "/depth.pfm");
    const BitmapF gt = ReadPfm(ws.File("gt/depth/" + stem + ".pfm"));
    size_t n = 0, good = 0;
    for (size_t i = 0; i < z.data.size(); ++i) {
      if (!std::isfinite(gt.data[i]) || !std::isfinite(z.data[i])) continue;
      ++n;
      good += std::abs(z.data[i] - gt.data[i]) < 0.02 * gt.data[i];
    }
    EXPECT_GT(n, 0.85 * z.data.size()) << p.name;
    EXPECT_GT(good, 0.9 * n) << p.name;
  }
  EXPECT_GT(s.fusion.num_output_points, 100000u);
  EXPECT_TRUE(fs::exists(ws.File("stereo/fused.ply")));
}

}  // namespace
}  // namespace mvr
