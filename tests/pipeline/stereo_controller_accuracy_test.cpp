// The stereo stage's controller on the rendered `stereo` scene (datasets-synthetic/stereo.json: 4
// rectified 640x480 pairs): the workspace's depth against the true depth.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "mvr/io/pfm.h"
#include "mvr/pipeline/stereo_controller.h"
#include "mvr/synth/renderer.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string StereoScene() {
  return EnsureSceneRendered(test::SourceDir() + "/datasets-synthetic/stereo.json", 0,
                             test::FixtureCacheDir() + "/synth");
}

TEST(StereoControllerAccuracy, WorkspaceDepthMatchesTheTrueDepth) {
  const std::string scene = StereoScene();
  test::TempDir ws;
  for (const char* part : {"images", "gt", "stereo_pairs.txt"}) {
    fs::copy(fs::path(scene) / part, fs::path(ws.path()) / part, fs::copy_options::recursive);
  }
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  const StereoWorkspaceSummary s = RunStereoWorkspace(Workspace(ws.path()), o);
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
