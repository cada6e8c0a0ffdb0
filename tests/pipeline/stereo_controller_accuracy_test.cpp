// The stereo stage's controller on the rendered `stereo` scene (datasets-synthetic/stereo.json: 4
// rectified 640x480 pairs): the workspace's depth against the true depth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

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

TEST(StereoControllerAccuracy, GivenPairsAreScoredInMemoryAgainstTheirTrueDisparity) {
  const std::string scene = StereoScene();
  test::TempDir ws;
  for (const char* part : {"images", "gt", "stereo_pairs.txt"}) {
    fs::copy(fs::path(scene) / part, fs::path(ws.path()) / part, fs::copy_options::recursive);
  }
  // One pair's truth carries nothing to score: that pair is matched but not scored, with why.
  std::vector<std::string> stems;
  for (const auto& e : fs::directory_iterator(ws.File("gt/disparity"))) {
    stems.push_back(e.path().stem().string());
  }
  ASSERT_GE(stems.size(), 2u);
  std::sort(stems.begin(), stems.end());
  BitmapF empty = ReadPfm(ws.File("gt/disparity/" + stems[0] + ".pfm"));
  std::fill(empty.data.begin(), empty.data.end(), std::nanf(""));
  WritePfm(ws.File("gt/disparity/" + stems[0] + ".pfm"), empty);
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  o.fuse = false;
  const StereoWorkspaceSummary s = RunStereoWorkspace(Workspace(ws.path()), o);
  ASSERT_EQ(s.pairs.size(), 4u);
  size_t scored = 0;
  for (const StereoPairSummary& p : s.pairs) {
    const std::string stem = fs::path(p.left_path).stem().string();
    EXPECT_TRUE(p.success) << p.name;
    if (stem == stems[0]) {
      EXPECT_FALSE(p.scored) << p.name;
      EXPECT_NE(p.truth_error.find(stems[0] + ".pfm"), std::string::npos) << p.truth_error;
      continue;
    }
    ASSERT_TRUE(p.scored) << p.name << ": " << p.truth_error;
    ++scored;
    EXPECT_GT(p.truth.num_pixels, 100000u) << p.name;
    EXPECT_LT(p.truth.bad2, 0.05) << p.name;
    // The score of the disparity in memory is that of the file written.
    const DisparityMetrics again =
        EvaluateDisparity(ReadPfm(p.output_dir + "/disparity.pfm"),
                          ReadTrueDisparity(ws.File("gt/disparity/" + stem + ".pfm")));
    EXPECT_DOUBLE_EQ(again.bad2, p.truth.bad2) << p.name;
    EXPECT_DOUBLE_EQ(again.epe, p.truth.epe) << p.name;
  }
  EXPECT_EQ(scored, 3u);
}

}  // namespace
}  // namespace mvr
