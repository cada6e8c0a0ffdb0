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

TEST(StereoPipeline, PairWritesDisparityDepthPointsAndJson) {
  test::TempDir dir;
  const SyntheticStereoPair p = PlanePair(160, 120, 12.5);
  WriteBitmap(dir.File("l.png"), p.left);
  WriteBitmap(dir.File("r.png"), p.right);
  StereoPairOptions o;
  o.match.num_disparities = 32;
  o.match.num_threads = 2;
  o.calibration.focal = 250;
  o.calibration.baseline = 0.2;
  o.calibration.cx = 80;
  o.calibration.cy = 60;
  const StereoPairSummary s =
      RunStereoPair(dir.File("l.png"), dir.File("r.png"), dir.File("out"), o);
  EXPECT_TRUE(s.success);
  const BitmapF d = ReadPfm(dir.File("out/disparity.pfm"));
  ASSERT_EQ(d.width, 160);
  EXPECT_NEAR(d(100, 60), 12.5, 0.3);
  const BitmapF z = ReadPfm(dir.File("out/depth.pfm"));
  EXPECT_NEAR(z(100, 60), 250 * 0.2 / 12.5, 0.1);
  EXPECT_TRUE(fs::exists(dir.File("out/disparity.png")));
  EXPECT_TRUE(fs::exists(dir.File("out/depth.png")));
  const PlyData ply = ReadPly(dir.File("out/points.ply"));
  EXPECT_EQ(ply.vertices.size(), s.num_points);
  EXPECT_GT(ply.vertices.size(), 0.8 * 160 * 120);
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir.File("out/stereo.json")));
  EXPECT_EQ(j["method"], "sgm");
  EXPECT_EQ(j["max_disparity"], 32);
  EXPECT_GT(j["compute_ms"].get<double>(), 0.0);
  // Written once the result is final: it records the success.
  EXPECT_TRUE(j["success"].get<bool>());
}

TEST(StereoPipeline, ImagesOfDifferentSizesNameBothFiles) {
  test::TempDir dir;
  WriteBitmap(dir.File("left.png"), PlanePair(64, 48, 5).left);
  WriteBitmap(dir.File("right.png"), PlanePair(60, 48, 5).right);
  try {
    RunStereoPair(dir.File("left.png"), dir.File("right.png"), dir.File("out"),
                  StereoPairOptions{});
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("left.png"), std::string::npos) << what;
    EXPECT_NE(what.find("right.png"), std::string::npos) << what;
  }
}

// A workspace with rectified pairs (stereo_pairs.txt) and the true cameras in gt/: the disparity
// range comes from the points, and the fused cloud lies on the plane.
TEST(StereoPipeline, WorkspaceWithGivenRectifiedPairs) {
  test::TempDir ws;
  const int w = 160, h = 120;
  const double f = 200, baseline = 0.3, depth = 5.0;  // disparity 12
  const SyntheticStereoPair p = PlanePair(w, h, f * baseline / depth);
  fs::create_directories(ws.File("images"));
  WriteBitmap(ws.File("images/a.png"), p.left);
  WriteBitmap(ws.File("images/b.png"), p.right);
  // The second pair is broken (no such image): it is reported, the first still goes through.
  std::ofstream(ws.File("stereo_pairs.txt")) << "# left right baseline\na.png b.png 0.3\n"
                                                "a.png missing.png 0.3\n";
  Reconstruction rec;
  rec.AddCamera(Camera::Create(1, CameraModelId::kPinhole, f, w, h));
  for (image_t id : {1u, 2u}) {
    Image im;
    im.image_id = id;
    im.camera_id = 1;
    im.name = id == 1 ? "a.png" : "b.png";
    for (int i = 0; i < 50; ++i) {
      Point2D pt;
      pt.xy = Eigen::Vector2d(20 + 2.5 * i - (id == 2 ? 12 : 0), 60);
      im.points2D.push_back(pt);
    }
    rec.AddImage(im);
    rec.RegisterImage(id, Rigid3d(Eigen::Quaterniond::Identity(),
                                  Eigen::Vector3d(id == 1 ? 0.0 : -baseline, 0, 0)));
  }
  for (int i = 0; i < 50; ++i) {
    const double x = (20 + 2.5 * i - 80) * depth / f;
    rec.AddPoint3D(Eigen::Vector3d(x, 0, depth),
                   {{1, static_cast<point2D_t>(i)}, {2, static_cast<point2D_t>(i)}});
  }
  WriteColmapText(ws.File("gt"), rec);
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  const StereoWorkspaceSummary s = RunStereoWorkspace(ws.path(), o);
  ASSERT_EQ(s.pairs.size(), 2u);
  ASSERT_TRUE(s.pairs[0].success) << s.pairs[0].error;
  EXPECT_FALSE(s.pairs[1].success);
  EXPECT_NE(s.pairs[1].error.find("missing.png"), std::string::npos) << s.pairs[1].error;
  EXPECT_EQ(s.num_failed, 1u);
  EXPECT_TRUE(s.pairs[0].range_from_scene);
  EXPECT_LT(s.pairs[0].stats.num_disparities, 64);  // from the points, not the default 128
  const BitmapF z = ReadPfm(ws.File("stereo/a_b/depth.pfm"));
  EXPECT_NEAR(z(100, 60), depth, 0.05);
  const nlohmann::json pair_json =
      nlohmann::json::parse(ReadFileToString(ws.File("stereo/a_b/stereo.json")));
  EXPECT_TRUE(pair_json["success"].get<bool>());
  const PlyData fused = ReadPly(ws.File("stereo/fused.ply"));
  ASSERT_GT(fused.vertices.size(), 1000u);
  // Within 2% of the depth (a quarter pixel of disparity).
  size_t on_plane = 0;
  for (const Eigen::Vector3f& v : fused.vertices) on_plane += std::abs(v.z() - depth) < 0.1;
  EXPECT_GT(on_plane, 0.97 * fused.vertices.size());
  EXPECT_TRUE(fs::exists(ws.File("stereo/stereo.json")));
}

// Value noise on the world plane z = kPlaneZ, for rendering un-rectified views.
constexpr double kPlaneZ = 6.0;
double PlaneTexture(double X, double Y) {
  const double s = 0.08;  // lattice spacing, world units (about 3 pixels)
  const double u = X / s, v = Y / s;
  const double fu = std::floor(u), fv = std::floor(v);
  auto lattice = [](int64_t i, int64_t j) {
    uint64_t k = static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull ^
                 static_cast<uint64_t>(j) * 0xC2B2AE3D27D4EB4Full;
    k ^= k >> 29;
    k *= 0xBF58476D1CE4E5B9ull;
    k ^= k >> 32;
    return static_cast<double>(k & 0xFFFF) / 65535.0;
  };
  const int64_t i = static_cast<int64_t>(fu), j = static_cast<int64_t>(fv);
  const double a = u - fu, b = v - fv;
  return 40 + 170 * ((1 - a) * (1 - b) * lattice(i, j) + a * (1 - b) * lattice(i + 1, j) +
                     (1 - a) * b * lattice(i, j + 1) + a * b * lattice(i + 1, j + 1));
}

BitmapU8 RenderPlane(const Camera& cam, const Rigid3d& cam_from_world) {
  BitmapU8 img(cam.width, cam.height, 3);
  const Rigid3d world_from_cam = cam_from_world.Inverse();
  const Eigen::Vector3d c = world_from_cam.translation;
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector2d n = cam.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
      const Eigen::Vector3d ray = world_from_cam.rotation * Eigen::Vector3d(n.x(), n.y(), 1.0);
      const double t = (kPlaneZ - c.z()) / ray.z();
      const Eigen::Vector3d hit = c + t * ray;
      const uint8_t v = static_cast<uint8_t>(std::lround(PlaneTexture(hit.x(), hit.y())));
      img(x, y, 0) = v;
      img(x, y, 1) = v;
      img(x, y, 2) = static_cast<uint8_t>(255 - v);
    }
  }
  return img;
}

// A workspace with only an SfM model: the pair is chosen from the shared points, rectified, and
// its depth lands on the plane.
TEST(StereoPipeline, WorkspaceFromAnSfmModelRectifiesItsPairs) {
  test::TempDir ws;
  const int w = 200, h = 150;
  Reconstruction rec;
  Camera cam = Camera::Create(1, CameraModelId::kSimpleRadial, 220, w, h);
  cam.params[3] = -0.02;
  rec.AddCamera(cam);
  const double k = M_PI / 180;
  const Eigen::Quaterniond q1(Eigen::AngleAxisd(2 * k, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond q2(Eigen::AngleAxisd(-3 * k, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(1 * k, Eigen::Vector3d::UnitX()));
  const Eigen::Vector3d c1(0, 0, 0), c2(0.45, 0.02, 0.05);
  const Rigid3d p1(q1, -(q1 * c1)), p2(q2, -(q2 * c2));
  fs::create_directories(ws.File("images"));
  WriteBitmap(ws.File("images/0000.png"), RenderPlane(cam, p1));
  WriteBitmap(ws.File("images/0001.png"), RenderPlane(cam, p2));
  // Sparse points on the plane seen by both.
  std::vector<Eigen::Vector3d> xs;
  for (int i = 0; i < 12; ++i) {
    for (int j = 0; j < 8; ++j) xs.emplace_back(-1.6 + 0.3 * i, -1.1 + 0.3 * j, kPlaneZ);
  }
  for (image_t id : {1u, 2u}) {
    Image im;
    im.image_id = id;
    im.camera_id = 1;
    im.name = id == 1 ? "0000.png" : "0001.png";
    for (const Eigen::Vector3d& x : xs) {
      Point2D pt;
      pt.xy = cam.ImgFromCam((id == 1 ? p1 : p2) * x);
      im.points2D.push_back(pt);
    }
    rec.AddImage(im);
    rec.RegisterImage(id, id == 1 ? p1 : p2);
  }
  for (size_t i = 0; i < xs.size(); ++i) {
    rec.AddPoint3D(xs[i], {{1, static_cast<point2D_t>(i)}, {2, static_cast<point2D_t>(i)}});
  }
  WriteColmapText(ws.File("sparse"), rec);
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  const StereoWorkspaceSummary s = RunStereoWorkspace(ws.path(), o);
  ASSERT_EQ(s.pairs.size(), 1u);
  ASSERT_TRUE(s.pairs[0].success) << s.pairs[0].error;
  EXPECT_TRUE(s.pairs[0].rectified);
  EXPECT_TRUE(s.pairs[0].range_from_scene);
  EXPECT_TRUE(fs::exists(ws.File("stereo/0000_0001/left_rectified.png")));
  const PlyData fused = ReadPly(ws.File("stereo/fused.ply"));
  ASSERT_GT(fused.vertices.size(), 2000u);
  // Within 2% of the depth (a third of a pixel of disparity).
  size_t on_plane = 0;
  for (const Eigen::Vector3f& v : fused.vertices) on_plane += std::abs(v.z() - kPlaneZ) < 0.12;
  EXPECT_GT(on_plane, 0.95 * fused.vertices.size());
}

TEST(StereoPipeline, WorkspaceWithoutPairsOrModelIsAnInputError) {
  test::TempDir ws;
  EXPECT_THROW(RunStereoWorkspace(ws.path(), StereoWorkspaceOptions{}), InputError);
}

}  // namespace
}  // namespace mvr

namespace mvr {
namespace {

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
