// The scenes of datasets-synthetic/, rendered once (seed 0) into build/fixtures/synth, and their
// ground truth checked from the files alone: what the manifest promises, exact projections,
// depths on the mesh, photometric consistency of neighbouring views with the true poses, stereo
// disparities, and masks covering the object mesh.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "gt_checks.h"
#include "mvr/synth/renderer.h"
#include "test_support.h"

namespace mvr {
namespace {

std::string Rendered(const std::string& name) {
  return EnsureSceneRendered(test::SourceDir() + "/datasets-synthetic/" + name + ".json", 0,
                             test::FixtureCacheDir() + "/synth");
}

nlohmann::json Manifest(const std::string& dir) {
  return nlohmann::json::parse(test::ReadManifestText(dir));
}

// The checks every scene must pass; `pairs` are neighbouring views for the photometric check.
void CheckGroundTruth(const std::string& dir, const std::vector<std::pair<int, int>>& pairs,
                      double max_mean_color_error) {
  const test::ProjectionCheck p = test::CheckProjections(dir);
  EXPECT_GT(p.num_points, 1000u);
  EXPECT_GE(p.mean_track_length, 2.0);
  EXPECT_LT(p.max_error_px, 0.01);
  const nlohmann::json m = Manifest(dir);
  const int n = m["num_images"];
  double abs_dist = 0.0;
  const double rel =
      test::MaxUnprojectionDistance(dir, {0, n / 3, 2 * n / 3, n - 1}, 60, 7, &abs_dist);
  EXPECT_LT(rel, 1e-5) << "depth does not unproject onto the mesh";
  const int pixels = m["width"].get<int>() * m["height"].get<int>();
  for (const auto& [a, b] : pairs) {
    SCOPED_TRACE("views " + std::to_string(a) + ", " + std::to_string(b));
    const test::PhotometricCheck w = test::WarpCompare(dir, a, b);
    EXPECT_GT(w.covisible, static_cast<size_t>(pixels / 20));
    EXPECT_LT(w.mean_abs_error, max_mean_color_error);
    EXPECT_GT(w.fraction_within, 0.8);
  }
}

TEST(SceneSuite, Smoke) {
  const std::string dir = Rendered("smoke");
  const nlohmann::json m = Manifest(dir);
  EXPECT_LE(m["num_images"].get<int>(), 16);
  EXPECT_EQ(m["width"], 320);
  EXPECT_EQ(m["height"], 240);
  EXPECT_EQ(m["has_masks"], true);
  CheckGroundTruth(dir, {{0, 1}, {8, 9}, {15, 0}}, 8.0);
  EXPECT_GT(test::MaskCoverageOfObjectVertices(dir), 0.999);
}

TEST(SceneSuite, Orbit) {
  const std::string dir = Rendered("orbit");
  const nlohmann::json m = Manifest(dir);
  EXPECT_GE(m["num_images"].get<int>(), 36);
  EXPECT_EQ(m["width"], 640);
  EXPECT_EQ(m["height"], 480);
  EXPECT_EQ(m["closed_loop"], true);
  EXPECT_EQ(m["ordered_sequence"], true);
  EXPECT_EQ(m["has_distortion"], true);
  CheckGroundTruth(dir, {{0, 1}, {17, 18}, {35, 0}}, 8.0);
}

TEST(SceneSuite, Turntable) {
  const std::string dir = Rendered("turntable");
  const nlohmann::json m = Manifest(dir);
  EXPECT_GE(m["num_images"].get<int>(), 24);
  EXPECT_EQ(m["has_masks"], true);
  EXPECT_EQ(m["closed_loop"], true);
  EXPECT_EQ(m["object_mesh_watertight"], true);
  // The lights turn with the object, so shading is consistent in object coordinates only
  // approximately (the camera-fixed lights move over the surface): a looser colour bound.
  CheckGroundTruth(dir, {{0, 1}, {15, 16}}, 14.0);
  double fraction = 0.0;
  EXPECT_GT(test::MaskCoverageOfObjectVertices(dir, &fraction), 0.999);
  EXPECT_GT(fraction, 0.05);
}

TEST(SceneSuite, Walk) {
  const std::string dir = Rendered("walk");
  const nlohmann::json m = Manifest(dir);
  EXPECT_GE(m["num_images"].get<int>(), 60);
  EXPECT_EQ(m["closed_loop"], true);
  EXPECT_EQ(m["ordered_sequence"], true);
  const int n = m["num_images"];
  CheckGroundTruth(dir, {{0, 1}, {20, 21}, {n / 2, n / 2 + 1}, {n - 1, 0}}, 9.0);
}

TEST(SceneSuite, Stereo) {
  const std::string dir = Rendered("stereo");
  const nlohmann::json m = Manifest(dir);
  EXPECT_GE(m["num_stereo_pairs"].get<int>(), 3);
  EXPECT_EQ(m["width"], 640);
  EXPECT_EQ(m["height"], 480);
  EXPECT_EQ(m["has_distortion"], false);
  CheckGroundTruth(dir, {{0, 1}, {2, 3}, {0, 2}}, 8.0);
  const test::StereoCheck s = test::CheckStereoPairs(dir);
  EXPECT_GE(s.num_pairs, 3u);
  EXPECT_GT(s.checked, 3u * 640 * 480 / 2);
  EXPECT_LT(s.max_relative_error, 1e-5);
  EXPECT_LT(s.max_row_error, 1e-6);
  EXPECT_LT(s.max_column_error, 1e-3);
  EXPECT_LE(s.max_disparity, 128.0);
  EXPECT_GT(s.max_disparity, 100.0);
  EXPECT_DOUBLE_EQ(m["max_disparity"].get<double>(), static_cast<float>(s.max_disparity));
  EXPECT_LT(s.mean_abs_color_error, 8.0);
}

TEST(SceneSuite, Hard) {
  const std::string dir = Rendered("hard");
  const nlohmann::json m = Manifest(dir);
  EXPECT_GE(m["num_images"].get<int>(), 24);
  CheckGroundTruth(dir, {{0, 1}, {15, 16}}, 10.0);
}

TEST(SceneSuite, Default) {
  const std::string dir = Rendered("default");
  const nlohmann::json m = Manifest(dir);
  EXPECT_GE(m["num_images"].get<int>(), 20);
  EXPECT_EQ(m["width"], 640);
  EXPECT_EQ(m["height"], 480);
  EXPECT_EQ(m["has_masks"], true);
  EXPECT_EQ(m["closed_loop"], true);
  EXPECT_EQ(m["object_mesh_watertight"], true);
  const int n = m["num_images"];
  CheckGroundTruth(dir, {{0, 1}, {n / 2, n / 2 + 1}, {n - 1, 0}}, 8.0);
  double fraction = 0.0;
  EXPECT_GT(test::MaskCoverageOfObjectVertices(dir, &fraction), 0.999);
  EXPECT_GT(fraction, 0.03);
}

}  // namespace
}  // namespace mvr
