#include "mvr/pipeline/matching_controller.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "mvr/core/error.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/synth/random_model.h"
#include "test_support.h"

namespace mvr {
namespace {

struct Scene {
  Reconstruction model;
  SyntheticFeatures features;
};

Scene MakeScene(int num_images, int num_points, uint64_t seed) {
  RandomModelOptions ro;
  ro.num_images = num_images;
  ro.num_points3D = num_points;
  ro.camera_model = CameraModelId::kSimplePinhole;
  ro.random_seed = seed;
  Scene s;
  s.model = SynthesizeRandomModel(ro);
  SyntheticFeatureOptions fo;
  fo.keypoint_noise_px = 0.5;
  fo.random_seed = seed;
  s.features = SynthesizeFeatures(s.model, fo);
  return s;
}

TEST(MatchingController, WorkspaceRoundTripAndColmapExport) {
  const Scene s = MakeScene(4, 600, 6);
  test::TempDir dir;
  for (size_t i = 0; i < s.features.names.size(); ++i) {
    WriteFeatureFile(dir.File("features/" + s.features.names[i] + ".feat"), s.features.features[i]);
  }
  const Workspace ws(dir.path());
  EXPECT_EQ(ws.ListFeatureImages(), s.features.names);
  MatchWorkspaceOptions o;
  o.matching.show_progress = false;
  o.export_colmap_path = dir.File("colmap_matches.txt");
  const MatchingSummary summary = MatchWorkspace(ws, o);
  EXPECT_EQ(summary.num_pairs_matched, 6);
  const MatchSet m = ReadMatchFile(ws.MatchFilePath());
  EXPECT_EQ(m.image_names, s.features.names);
  EXPECT_EQ(m.pairs.size(), 6u);
  EXPECT_TRUE(std::filesystem::exists(dir.File("colmap_matches.txt")));
  EXPECT_TRUE(std::filesystem::exists(ws.MatchSummaryPath()));
  // Unknown debug pair names are an input error; no feature files are an error too.
  o.debug_pairs = {{"nope.png", s.features.names[0]}};
  EXPECT_THROW(MatchWorkspace(ws, o), InputError);
  test::TempDir empty;
  EXPECT_THROW(MatchWorkspace(Workspace(empty.path()), MatchWorkspaceOptions()), Error);
}

}  // namespace
}  // namespace mvr
