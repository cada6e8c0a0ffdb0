// Interoperability with COLMAP 3.8 (label colmap): our features are imported with
// `colmap feature_importer` from COLMAP's text feature format, our verified matches with
// `colmap matches_importer --match_type raw` from the list `mvrecon match --export-colmap` writes,
// and COLMAP's own verification of them is read back from its database.
#include <gtest/gtest.h>

#include <filesystem>

#include "mvr/io/bitmap_io.h"
#include "mvr/matching/matching.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/pipeline/colmap_matcher.h"
#include "mvr/synth/random_model.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(ColmapMatching, ColmapImportsAndVerifiesOurMatchList) {
  std::string out;
  ASSERT_EQ(test::RunCommand("QT_QPA_PLATFORM=offscreen colmap help", &out), 0)
      << "the colmap command is required for this test (scripts/setup.sh installs it): " << out;
  RandomModelOptions ro;
  ro.num_images = 10;
  ro.num_points3D = 2500;
  ro.camera_model = CameraModelId::kSimplePinhole;
  ro.random_seed = 3;
  const Reconstruction model = SynthesizeRandomModel(ro);
  SyntheticFeatureOptions fo;
  fo.keypoint_noise_px = 0.3;
  fo.random_seed = 3;
  const SyntheticFeatures f = SynthesizeFeatures(model, fo);
  test::TempDir dir;
  // COLMAP reads the images' sizes: plain grey pictures of the right size do.
  for (const std::string& name : f.names) {
    WriteBitmap(dir.File("images/" + name), BitmapU8(ro.width, ro.height, 1, 128));
  }
  MatchingOptions o;
  o.cameras = {model.GetCamera(1)};
  o.show_progress = false;
  MatchingSummary summary;
  const MatchSet ours = MatchFeatureSets(f.names, f.features, o, &summary);
  ASSERT_GE(summary.num_pairs_verified, 8);
  const std::string list = dir.File("matches.txt");
  const size_t exported = WriteColmapMatchList(list, ours, true);
  EXPECT_EQ(exported, static_cast<size_t>(summary.num_pairs_verified));

  ColmapMatcherOptions co;
  co.matcher = "raw";
  co.raw_match_list = list;
  co.camera_model = "SIMPLE_PINHOLE";
  co.camera_params = model.GetCamera(1).ParamsToString();
  const ColmapMatcherRun run =
      RunColmapMatcher(dir.File("images"), f.names, f.features, dir.File("colmap"), co);
  ASSERT_TRUE(run.success) << run.error;
  // COLMAP stored exactly the matches we gave it, and its own verification accepts (nearly) all
  // of our verified pairs and (nearly) all of their matches.
  size_t ours_inliers = 0, colmap_inliers = 0;
  int accepted = 0;
  for (const ImagePairMatches& p : ours.pairs) {
    if (p.geometry.inlier_matches.empty()) continue;
    ours_inliers += p.geometry.inlier_matches.size();
    const auto it = std::find_if(run.matches.pairs.begin(), run.matches.pairs.end(), [&](auto& q) {
      return q.image_id1 == p.image_id1 && q.image_id2 == p.image_id2;
    });
    ASSERT_NE(it, run.matches.pairs.end())
        << ours.ImageName(p.image_id1) << " " << ours.ImageName(p.image_id2) << " not imported";
    FeatureMatches a = p.geometry.inlier_matches, b = it->raw_matches;
    auto by_idx = [](const FeatureMatch& x, const FeatureMatch& y) {
      return x.idx1 != y.idx1 ? x.idx1 < y.idx1 : x.idx2 < y.idx2;
    };
    std::sort(a.begin(), a.end(), by_idx);
    std::sort(b.begin(), b.end(), by_idx);
    EXPECT_EQ(a, b);
    if (it->geometry.config != TwoViewConfig::kDegenerate) {
      ++accepted;
      colmap_inliers += it->geometry.inlier_matches.size();
    }
  }
  std::printf("COLMAP verified %d of our %d pairs, %zu of our %zu matches\n", accepted,
              summary.num_pairs_verified, colmap_inliers, ours_inliers);
  EXPECT_GE(accepted, summary.num_pairs_verified - 1);
  EXPECT_GE(colmap_inliers, 0.95 * ours_inliers);
  EXPECT_EQ(run.num_verified_pairs, accepted);
}

TEST(ColmapMatching, ColmapsOwnMatcherRunsOnOurFeatures) {
  std::string out;
  ASSERT_EQ(test::RunCommand("QT_QPA_PLATFORM=offscreen colmap help", &out), 0) << out;
  RandomModelOptions ro;
  ro.num_images = 6;
  ro.num_points3D = 2000;
  ro.camera_model = CameraModelId::kSimplePinhole;
  ro.random_seed = 4;
  const Reconstruction model = SynthesizeRandomModel(ro);
  SyntheticFeatureOptions fo;
  fo.random_seed = 4;
  const SyntheticFeatures f = SynthesizeFeatures(model, fo);
  test::TempDir dir;
  for (const std::string& name : f.names) {
    WriteBitmap(dir.File("images/" + name), BitmapU8(ro.width, ro.height, 1, 128));
  }
  ColmapMatcherOptions co;
  co.num_threads = 1;
  const ColmapMatcherRun run =
      RunColmapMatcher(dir.File("images"), f.names, f.features, dir.File("colmap"), co);
  ASSERT_TRUE(run.success) << run.error;
  EXPECT_EQ(run.matches.pairs.size(), 15u);
  EXPECT_GE(run.num_verified_pairs, 3);
  // Its matches are mostly the true correspondences.
  size_t correct = 0, total = 0;
  for (const ImagePairMatches& p : run.matches.pairs) {
    const FeatureMatches truth = TrueMatches(f, p.image_id1 - 1, p.image_id2 - 1);
    for (const FeatureMatch& m : p.geometry.inlier_matches) {
      ++total;
      correct += std::find(truth.begin(), truth.end(), m) != truth.end();
    }
  }
  ASSERT_GT(total, 100u);
  EXPECT_GT(double(correct) / total, 0.95);
}

}  // namespace
}  // namespace mvr
