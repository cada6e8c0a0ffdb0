#include "mvr/pipeline/stereo_controller.h"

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
#include "mvr/stereo/synthetic_pair.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

SyntheticStereoPair PlanePair(int w, int h, double d0) {
  SyntheticStereoOptions o;
  o.width = w;
  o.height = h;
  SyntheticLayer l;
  l.d0 = d0;
  o.layers.push_back(l);
  return MakeSyntheticStereoPair(o);
}

TEST(StereoController, PairWritesDisparityDepthPointsAndJson) {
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

TEST(StereoController, ImagesOfDifferentSizesNameBothFiles) {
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
TEST(StereoController, WorkspaceWithGivenRectifiedPairs) {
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
  const StereoWorkspaceSummary s = RunStereoWorkspace(Workspace(ws.path()), o);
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
// Two views of a plane with a SfM model of them (WS/images, WS/sparse): a pair to rectify.
void WriteTwoViewModel(const test::TempDir& ws) {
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
}

TEST(StereoController, WorkspaceFromAnSfmModelRectifiesItsPairs) {
  test::TempDir ws;
  WriteTwoViewModel(ws);
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  const StereoWorkspaceSummary s = RunStereoWorkspace(Workspace(ws.path()), o);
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

// A killed run's finished pair (its stereo.json holds the run's key) is kept by the next run of
// that key: not matched again, and the fused cloud is the same bytes (its depth map and colour
// read back from the pair's folder). Another key matches it again.
TEST(StereoController, AFinishedPairOfTheSameKeyIsKeptWithTheSameFusedCloud) {
  test::TempDir ws;
  WriteTwoViewModel(ws);
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  DistributedRun run;
  run.key = "key-1";
  const StereoWorkspaceSummary first = RunStereoWorkspace(Workspace(ws.path()), o, true, run);
  ASSERT_EQ(first.pairs.size(), 1u);
  ASSERT_TRUE(first.pairs[0].success) << first.pairs[0].error;
  const std::string fused = ReadFileToString(ws.File("stereo/fused.ply"));
  const std::string pair_json = ws.File("stereo/0000_0001/stereo.json");
  EXPECT_EQ(nlohmann::json::parse(ReadFileToString(pair_json)).at("key"), "key-1");

  run.resumable = {"0000_0001/stereo.json"};
  const StereoWorkspaceSummary kept = RunStereoWorkspace(Workspace(ws.path()), o, true, run);
  ASSERT_EQ(kept.pairs.size(), 1u);
  EXPECT_TRUE(kept.pairs[0].success);
  // The summary of the first run, timings included: nothing was matched again.
  EXPECT_EQ(kept.pairs[0].stats.compute_ms, first.pairs[0].stats.compute_ms);
  EXPECT_EQ(StereoPairSummaryToJson(kept.pairs[0]), StereoPairSummaryToJson(first.pairs[0]));
  EXPECT_TRUE(ReadFileToString(ws.File("stereo/fused.ply")) == fused);
  EXPECT_EQ(kept.fusion.num_output_points, first.fusion.num_output_points);

  run.key = "key-2";
  const StereoWorkspaceSummary again = RunStereoWorkspace(Workspace(ws.path()), o, true, run);
  ASSERT_TRUE(again.pairs[0].success);
  EXPECT_EQ(nlohmann::json::parse(ReadFileToString(pair_json)).at("key"), "key-2");
  EXPECT_EQ(again.fusion.num_output_points, first.fusion.num_output_points);
}

// A pair's stereo.json read back gives the summary that wrote it; a broken one is an InputError
// naming the file.
TEST(StereoController, PairSummaryRoundTripsThroughItsJson) {
  test::TempDir ws;
  WriteTwoViewModel(ws);
  StereoWorkspaceOptions o;
  o.match.num_threads = 2;
  const StereoWorkspaceSummary s = RunStereoWorkspace(Workspace(ws.path()), o);
  ASSERT_TRUE(s.pairs.at(0).success);
  ASSERT_TRUE(s.pairs[0].has_depth);
  const std::string path = ws.File("stereo/0000_0001/stereo.json");
  const std::string text = ReadFileToString(path);
  std::string key = "unset";
  const StereoPairSummary back = StereoPairSummaryFromJson(text, path, &key);
  EXPECT_EQ(key, "");  // no run key outside a stage
  EXPECT_EQ(StereoPairSummaryToJson(back), text);
  EXPECT_EQ(back.left_from_world.rotation.coeffs(), s.pairs[0].left_from_world.rotation.coeffs());
  EXPECT_EQ(back.left_from_world.translation, s.pairs[0].left_from_world.translation);
  EXPECT_EQ(back.calibration.focal, s.pairs[0].calibration.focal);
  EXPECT_EQ(back.calibration.doffs, s.pairs[0].calibration.doffs);
  try {
    StereoPairSummaryFromJson(text.substr(0, text.size() / 2), path);
    ADD_FAILURE() << "a cut file was read";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
  }
  nlohmann::json j = nlohmann::json::parse(text);
  j.erase("has_depth");
  EXPECT_THROW(StereoPairSummaryFromJson(j.dump(), path), InputError);
}

TEST(StereoController, WorkspaceWithoutPairsOrModelIsAnInputError) {
  test::TempDir ws;
  EXPECT_THROW(RunStereoWorkspace(Workspace(ws.path()), StereoWorkspaceOptions{}), InputError);
}

}  // namespace
}  // namespace mvr
