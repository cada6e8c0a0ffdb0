#include "mvr/stereo/stereo_pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/reconstruction.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
#include "mvr/stereo/disparity_filters.h"
#include "mvr/stereo/fusion.h"
#include "mvr/stereo/stereo_output.h"
#include "mvr/stereo/synthetic_pair.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

TEST(StereoOutput, DepthAndPointsOfAPlane) {
  StereoCalibration c;
  c.focal = 200;
  c.cx = 40;
  c.cy = 30;
  c.baseline = 0.5;
  c.doffs = 2;
  BitmapF disparity(80, 60, 1, 18.0f);  // z = 200 * 0.5 / (18 + 2) = 5
  disparity(3, 4) = std::nanf("");
  const BitmapF depth = DepthFromDisparity(disparity, c);
  EXPECT_FLOAT_EQ(depth(10, 10), 5.0f);
  EXPECT_TRUE(std::isnan(depth(3, 4)));
  const Rigid3d left_from_world(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -1));
  const PlyData ply = PointCloudFromDepth(depth, BitmapU8(80, 60, 1, 90), c, left_from_world);
  ASSERT_EQ(ply.vertices.size(), 80u * 60u - 1);
  for (const Eigen::Vector3f& v : ply.vertices) EXPECT_NEAR(v.z(), 6.0f, 1e-5);  // world z = 5 + 1
  EXPECT_EQ(ply.colors[0], (Eigen::Matrix<uint8_t, 3, 1>(90, 90, 90)));
  // Pixel (40, 30) has its centre half a pixel off the principal point.
  const Eigen::Vector3f first = ply.vertices[0];
  EXPECT_NEAR(first.x(), (0.5 - 40) * 5 / 200.0, 1e-5);
}

TEST(StereoOutput, ColourMapMarksInvalidBlack) {
  BitmapF m(3, 1, 1);
  m.data = {0.15f, 0.85f, std::nanf("")};
  const BitmapU8 c = ColorizeMap(m, 0, 1);
  EXPECT_EQ(c.channels, 3);
  EXPECT_EQ(c(2, 0, 0) + c(2, 0, 1) + c(2, 0, 2), 0);
  EXPECT_GT(c(0, 0, 2), c(0, 0, 0) + 100);  // low values blue
  EXPECT_GT(c(1, 0, 0), c(1, 0, 2) + 100);  // high values red
}

// Two views of the plane z = 4 seen from x = 0 and x = 0.5, with one wrong depth in the first.
TEST(Fusion, MergesViewsAndDropsInconsistentPoints) {
  StereoCalibration c;
  c.focal = 100;
  c.cx = 32;
  c.cy = 24;
  c.baseline = 1;
  const Rigid3d pose0, pose1(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.5, 0, 0));
  BitmapF d0(64, 48, 1, 4.0f), d1(64, 48, 1, 4.0f);
  d0(32, 24) = 3.0f;  // an outlier
  std::vector<FusionView> views(2);
  views[0].depth = &d0;
  views[0].calibration = c;
  views[0].cam_from_world = pose0;
  views[1].depth = &d1;
  views[1].calibration = c;
  views[1].cam_from_world = pose1;
  FusionOptions o;
  FusionSummary s;
  const PlyData all = FuseDepthMaps(views, o, &s);
  EXPECT_EQ(s.num_input_points, 2u * 64 * 48);
  EXPECT_LT(s.num_output_points, s.num_input_points);  // the overlap is merged
  EXPECT_NEAR(s.voxel_size, 1.5 * 4.0 / 100, 1e-9);
  bool outlier_kept = false;
  for (const Eigen::Vector3f& v : all.vertices) outlier_kept |= std::abs(v.z() - 3.0f) < 0.1f;
  EXPECT_TRUE(outlier_kept);
  o.min_consistent_views = 1;
  const PlyData checked = FuseDepthMaps(views, o, &s);
  ASSERT_FALSE(checked.vertices.empty());
  for (const Eigen::Vector3f& v : checked.vertices) EXPECT_NEAR(v.z(), 4.0f, 0.05f);
}

SyntheticStereoPair PlanePair(int w, int h, double d0) {
  SyntheticStereoOptions o;
  o.width = w;
  o.height = h;
  SyntheticLayer l;
  l.d0 = d0;
  o.layers.push_back(l);
  return MakeSyntheticStereoPair(o);
}

TEST(StereoPipeline, PairInMemoryGivesDisparityDepthAndPoints) {
  const SyntheticStereoPair p = PlanePair(160, 120, 12.5);
  StereoPairOptions o;
  o.match.num_disparities = 32;
  o.match.num_threads = 2;
  o.calibration.focal = 250;
  o.calibration.baseline = 0.2;
  o.calibration.cx = 80;
  o.calibration.cy = 60;
  StereoPairSummary s;
  const StereoPairProducts r = ComputeStereoPair(p.left, p.right, o, &s);
  ASSERT_EQ(r.disparity.width, 160);
  EXPECT_NEAR(r.disparity(100, 60), 12.5, 0.3);
  ASSERT_TRUE(s.has_depth);
  EXPECT_NEAR(r.depth(100, 60), 250 * 0.2 / 12.5, 0.1);
  EXPECT_TRUE(r.has_points);
  EXPECT_EQ(r.points.vertices.size(), s.num_points);
  EXPECT_GT(r.points.vertices.size(), 0.8 * 160 * 120);
  EXPECT_EQ(s.width, 160);
  EXPECT_GT(s.stats.compute_ms, 0.0);
}

TEST(StereoPipeline, PairsOfDifferentSizesAreAnInputError) {
  StereoPairSummary s;
  s.left_path = "left.png";
  s.right_path = "right.png";
  try {
    ComputeStereoPair(PlanePair(64, 48, 5).left, PlanePair(60, 48, 5).right, StereoPairOptions{},
                      &s);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("left.png"), std::string::npos) << what;
    EXPECT_NE(what.find("right.png"), std::string::npos) << what;
  }
}

TEST(DisparityFilters, SpecklesHolesAndMedian) {
  BitmapF d(40, 30, 1, 10.0f);
  for (int y = 5; y < 8; ++y)
    for (int x = 5; x < 8; ++x) d(x, y) = 20.0f;  // a 9-pixel island
  for (int y = 15; y < 25; ++y)
    for (int x = 15; x < 25; ++x) d(x, y) = 30.0f + 0.5f * ((x + y) % 2);  // 100 pixels, smooth
  d(0, 29) = std::nanf("");
  BitmapF s = d;
  EXPECT_EQ(RemoveSpeckles(&s, 50, 1.0), 9u);
  EXPECT_TRUE(std::isnan(s(6, 6)));
  EXPECT_EQ(s(20, 20), d(20, 20));
  EXPECT_EQ(s(1, 1), 10.0f);
  // Holes take the lower neighbour; kept-invalid pixels stop the fill.
  BitmapF h(6, 1, 1);
  h.data = {5.0f, std::nanf(""), std::nanf(""), 9.0f, std::nanf(""), std::nanf("")};
  EXPECT_EQ(FillDisparityHoles(&h), 4u);
  EXPECT_EQ(h(1, 0), 5.0f);
  EXPECT_EQ(h(2, 0), 5.0f);
  EXPECT_EQ(h(5, 0), 9.0f);
  BitmapF k(3, 1, 1);
  k.data = {5.0f, std::nanf(""), std::nanf("")};
  BitmapU8 keep(3, 1, 1, 0);
  keep(1, 0) = 255;
  EXPECT_EQ(FillDisparityHoles(&k, &keep), 0u);
  // The median removes a single outlier and leaves invalid pixels invalid.
  BitmapF m(5, 5, 1, 3.0f);
  m(2, 2) = 50.0f;
  m(0, 0) = std::nanf("");
  MedianFilterDisparity(&m, 1);
  EXPECT_EQ(m(2, 2), 3.0f);
  EXPECT_TRUE(std::isnan(m(0, 0)));
}

}  // namespace
}  // namespace mvr
