#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include <nlohmann/json.hpp>

#include "gt_checks.h"
#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "mvr/synth/renderer.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string SmokeFile() {
  return test::SourceDir() + "/datasets-synthetic/smoke.json";
}

// The smoke scene rendered once (seed 0) in the fixture cache, shared by the tests.
const std::string& SmokeDir() {
  static const std::string dir =
      EnsureSceneRendered(SmokeFile(), 0, test::FixtureCacheDir() + "/synth");
  return dir;
}

// A plane z = 0 and a finely tessellated unit sphere above it, seen from two views.
SceneDescription AnalyticScene(CameraModelId model, double distortion) {
  SceneDescription s;
  s.name = "analytic";
  s.camera = Camera::Create(1, model, 150.0, 160, 120);
  if (distortion != 0.0) {
    VisitCameraModel(model, [&](auto m) { s.camera.params[decltype(m)::kExtraIdx] = distortion; });
  }
  SceneObject plane;
  plane.name = "plane";
  plane.mesh = MakePlane(200, 200);
  s.objects.push_back(plane);
  SceneObject sphere;
  sphere.name = "sphere";
  sphere.mesh = MakeSphere(1.0, 256, 128);
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.translate(Eigen::Vector3d(0.3, -0.2, 1.2));
  sphere.mesh.Transform(t);
  sphere.object_from_world = t.inverse();
  sphere.mask = true;
  s.objects.push_back(sphere);
  LightDesc ambient;
  ambient.type = LightType::kAmbient;
  s.lights.push_back(ambient);
  s.views.push_back(
      {"0000.png", LookAt(Eigen::Vector3d(0.5, -4.5, 3.0), Eigen::Vector3d(0, 0, 0.8)), {}});
  s.views.push_back(
      {"0001.png", LookAt(Eigen::Vector3d(-3.5, 2.0, 4.0), Eigen::Vector3d(0.3, 0, 1.0)), {}});
  s.render.samples_per_pixel = 1;
  return s;
}

constexpr double kSphereRadius = 1.0;
const Eigen::Vector3d kSphereCenter(0.3, -0.2, 1.2);

// Ray parameter (for the direction with camera z = 1) of the analytic sphere and plane.
void AnalyticHits(const Eigen::Vector3d& c, const Eigen::Vector3d& d, double* t_sphere,
                  double* t_plane, double* miss_distance) {
  const Eigen::Vector3d oc = c - kSphereCenter;
  const double a = d.squaredNorm(), b = 2 * oc.dot(d),
               cc = oc.squaredNorm() - kSphereRadius * kSphereRadius;
  const double disc = b * b - 4 * a * cc;
  *t_sphere =
      disc >= 0 ? (-b - std::sqrt(disc)) / (2 * a) : std::numeric_limits<double>::infinity();
  *t_plane = d.z() < 0 ? -c.z() / d.z() : std::numeric_limits<double>::infinity();
  // Distance of the sphere centre from the ray's line.
  *miss_distance = (oc - oc.dot(d) / a * d).norm();
}

TEST(Render, DepthAndMaskMatchTheAnalyticSphereAndPlane) {
  for (const auto& [model, k] :
       {std::pair(CameraModelId::kPinhole, 0.0), std::pair(CameraModelId::kSimpleRadial, -0.15)}) {
    SCOPED_TRACE(CameraModelName(model));
    const SceneDescription s = AnalyticScene(model, k);
    const SceneRenderer renderer(s);
    // Tessellation: the inscribed polyhedron lies within 1.5e-4 r of the sphere.
    const double sagitta = 1.5e-4 * kSphereRadius;
    for (int v = 0; v < 2; ++v) {
      const RenderedView rv = renderer.RenderView(v, RenderOptions());
      ASSERT_FALSE(rv.mask.empty());
      const Rigid3d& cam = s.views[v].cam_from_world;
      const Eigen::Matrix3d world_from_cam = cam.rotation.conjugate().toRotationMatrix();
      const Eigen::Vector3d c = cam.Center();
      int n_plane = 0, n_sphere = 0, mask_checked = 0;
      double max_plane_err = 0, max_sphere_err = 0;
      for (int y = 0; y < s.camera.height; ++y) {
        for (int x = 0; x < s.camera.width; ++x) {
          const Eigen::Vector2d uv = s.camera.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
          const Eigen::Vector3d d = world_from_cam * Eigen::Vector3d(uv.x(), uv.y(), 1.0);
          double ts, tp, miss;
          AnalyticHits(c, d, &ts, &tp, &miss);
          const float depth = rv.depth(x, y);
          // Mask = silhouette of the sphere, decided where the ray clears the tessellation.
          if (miss < kSphereRadius - 3 * sagitta) {
            EXPECT_EQ(rv.mask(x, y), 255) << x << "," << y;
            ++mask_checked;
          } else if (miss > kSphereRadius) {
            EXPECT_EQ(rv.mask(x, y), 0) << x << "," << y;
            ++mask_checked;
          }
          if (std::isfinite(ts) && ts < tp) {
            // Clear sphere hits: the surface normal within 70 degrees of the ray.
            const Eigen::Vector3d n = (c + ts * d - kSphereCenter).normalized();
            const double cosine = -n.dot(d.normalized());
            if (cosine < 0.35) continue;
            max_sphere_err = std::max(max_sphere_err, std::abs(depth - ts) / d.norm());
            ++n_sphere;
          } else if (miss > kSphereRadius && std::isfinite(tp)) {
            max_plane_err = std::max(max_plane_err, std::abs(depth - tp) / tp);
            ++n_plane;
          } else if (miss > kSphereRadius) {
            EXPECT_TRUE(std::isinf(depth));
          }
        }
      }
      EXPECT_GT(n_plane, 1000);
      EXPECT_GT(n_sphere, 1000);
      EXPECT_GT(mask_checked, s.camera.width * s.camera.height * 9 / 10);
      EXPECT_LT(max_plane_err, 2e-6);                    // float depth, exact geometry
      EXPECT_LT(max_sphere_err, sagitta / 0.35 + 1e-5);  // along the ray, metres
    }
  }
}

TEST(Render, ImageTextureAppearsUprightWithItsColours) {
  // A four-colour texture on a 1 m plane (uv = metres), seen straight from above under a white
  // ambient light of intensity 1: every pixel shows its texel's sRGB value.
  test::TempDir dir;
  BitmapU8 tex(8, 8, 3);  // four quadrants of 4 x 4 texels
  const uint8_t colors[4][3] = {{200, 30, 30}, {30, 200, 30}, {30, 30, 200}, {220, 220, 40}};
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x)
      for (int c = 0; c < 3; ++c) tex(x, y, c) = colors[(x / 4) + 2 * (y / 4)][c];
  WriteBitmap(dir.File("tex.png"), tex);
  WriteStringAtomic(dir.File("s.json"), R"({
    "camera": {"model": "PINHOLE", "width": 100, "height": 100, "focal": 100},
    "render": {"spp": 1},
    "lights": [{"type": "ambient", "intensity": 1}],
    "objects": [{"shape": "plane", "size": [1, 1], "transform": {"translate": [0.5, 0.5, 0]},
                 "material": {"texture": {"type": "image", "file": "tex.png"}}}],
    "paths": [{"type": "poses", "poses": [{"center": [0.5, 0.5, 1], "look_at": [0.5, 0.5, 0],
                                          "up": [0, 1, 0]}]}]
  })");
  const SceneDescription s = LoadScene(dir.File("s.json"));
  const RenderedView v = SceneRenderer(s).RenderView(0, RenderOptions());
  // With "up" = +y, the image's top shows large y (v = 1: the texture's top row), its left small x.
  auto expect_texel = [&](int px, int py, int texel) {
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(v.image(px, py, c), colors[texel][c], 1) << px << "," << py;
  };
  expect_texel(25, 25, 0);  // top left
  expect_texel(75, 25, 1);  // top right
  expect_texel(25, 75, 2);  // bottom left
  expect_texel(75, 75, 3);  // bottom right
  EXPECT_NEAR(v.depth(50, 50), 1.0f, 1e-6f);
}

TEST(Render, ImagesAreDeterministicAndTheSeedChangesOnlyTheNoise) {
  const SceneDescription s = LoadScene(SmokeFile());
  const SceneRenderer renderer(s);
  RenderOptions o;
  o.num_threads = 2;
  const RenderedView a = renderer.RenderView(3, o);
  o.num_threads = 1;
  const RenderedView b = renderer.RenderView(3, o);
  EXPECT_EQ(a.image.data, b.image.data);  // thread count does not matter
  EXPECT_EQ(a.depth.data == b.depth.data, true);
  EXPECT_EQ(a.mask.data, b.mask.data);
  o.seed = 17;
  const RenderedView c = renderer.RenderView(3, o);
  EXPECT_EQ(c.depth.data == a.depth.data, true);  // geometry does not depend on the seed
  size_t differ = 0;
  double sum = 0;
  for (size_t i = 0; i < a.image.data.size(); ++i) {
    const int d = std::abs(int(a.image.data[i]) - int(c.image.data[i]));
    differ += d != 0;
    sum += d;
  }
  EXPECT_GT(differ, a.image.data.size() / 2);  // noise (and jitter) everywhere...
  EXPECT_LT(sum / a.image.data.size(), 3.0);   // ... but small
}

// Every file of a folder, by relative path.
std::map<std::string, std::string> ReadTree(const std::string& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file())
      files[fs::relative(e.path(), root).string()] = ReadFileToString(e.path().string());
  }
  return files;
}

TEST(Render, SameSceneAndSeedGiveByteIdenticalFolders) {
  test::TempDir dir;
  const SceneDescription s = LoadScene(SmokeFile());
  RenderOptions o;
  o.seed = 5;
  o.samples_per_pixel = 2;  // jittered Latin hypercube: still random, but quick
  o.show_progress = false;
  RenderScene(s, o, dir.File("a"));
  o.num_threads = 1;
  RenderScene(s, o, dir.File("b"));
  const auto a = ReadTree(dir.File("a")), b = ReadTree(dir.File("b"));
  EXPECT_EQ(a.size(), 55u);  // 16 images, masks, depths; 3 + 2 gt files; manifest; file list
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(bytes == b.at(name)) << name << " differs";
  }
  // Nothing but the result is left beside it (the temporary folder was renamed into place).
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += e.is_directory();
  EXPECT_EQ(entries, 2);
}

TEST(GroundTruth, SmokeObservationsAreExactProjections) {
  const test::ProjectionCheck p = test::CheckProjections(SmokeDir());
  EXPECT_GT(p.num_points, 500u);
  EXPECT_GT(p.mean_track_length, 2.5);
  EXPECT_LT(p.max_error_px, 0.01);
}

TEST(GroundTruth, SmokeDepthUnprojectsOntoTheMesh) {
  double abs_dist = 0;
  const double rel = test::MaxUnprojectionDistance(SmokeDir(), {0, 3, 6}, 150, 1, &abs_dist);
  EXPECT_LT(rel, 1e-5);
  EXPECT_LT(abs_dist, 1e-4);
}

TEST(GroundTruth, SmokeViewsWarpIntoEachOtherWithTheTruePoses) {
  const test::PhotometricCheck good = test::WarpCompare(SmokeDir(), 0, 1);
  EXPECT_GT(good.covisible, 20000u);
  EXPECT_LT(good.mean_abs_error, 8.0);
  EXPECT_GT(good.fraction_within, 0.85);
  // The same with a classic convention error (world_from_cam used as cam_from_world) fails.
  Reconstruction wrong = ReadColmapText(SmokeDir() + "/gt");
  for (image_t id : wrong.RegImageIds())
    wrong.GetImage(id).cam_from_world = wrong.GetImage(id).cam_from_world.Inverse();
  const test::PhotometricCheck bad = test::WarpCompare(SmokeDir(), 0, 1, &wrong);
  EXPECT_TRUE(bad.covisible < good.covisible / 10 || bad.mean_abs_error > 3 * good.mean_abs_error)
      << bad.covisible << " " << bad.mean_abs_error;
}

TEST(GroundTruth, SmokeManifestAndFiles) {
  const std::string dir = SmokeDir();
  const nlohmann::json m = nlohmann::json::parse(test::ReadManifestText(dir));
  EXPECT_EQ(m["scene"], "smoke");
  EXPECT_EQ(m["num_images"], 16);
  EXPECT_EQ(m["width"], 320);
  EXPECT_EQ(m["height"], 240);
  EXPECT_EQ(m["has_masks"], true);
  EXPECT_EQ(m["has_stereo_pairs"], false);
  EXPECT_EQ(m["closed_loop"], true);
  EXPECT_EQ(m["ordered_sequence"], true);
  EXPECT_EQ(m["known_intrinsics"], true);
  EXPECT_EQ(m["object_mesh_watertight"], true);
  EXPECT_EQ(m["seed"], 0);
  for (int i = 0; i < 8; ++i) {
    const std::string name = m["images"][i];
    EXPECT_TRUE(fs::exists(dir + "/images/" + name));
    EXPECT_TRUE(fs::exists(dir + "/masks/" + name));
    const BitmapU8 mask = ReadBitmap(dir + "/masks/" + name, 1);
    size_t on = 0, other = 0;
    for (uint8_t v : mask.data) {
      on += v == 255;
      other += v != 0 && v != 255;
    }
    EXPECT_GT(on, mask.data.size() / 50);
    EXPECT_EQ(other, 0u);
    EXPECT_TRUE(fs::exists(dir + "/gt/depth/" + name.substr(0, 4) + ".pfm"));
  }
  const TriangleMesh objects = LoadMeshFile(dir + "/gt/object_mesh.ply");
  EXPECT_TRUE(objects.IsWatertight());
  const TriangleMesh all = LoadMeshFile(dir + "/gt/mesh.ply");
  EXPECT_GT(all.NumTriangles(), objects.NumTriangles());
}

const char* kStereoScene = R"({
  "name": "ministereo",
  "camera": {"model": "PINHOLE", "width": 160, "height": 120, "focal": 140},
  "render": {"spp": 4, "read_noise": 0.5, "gt_points_per_image": 100},
  "objects": [
    {"shape": "plane", "size": [30, 30], "transform": {"rotate_deg": [90, 0, 0], "translate": [0, 6, 0]},
     "material": {"texture": {"type": "fbm", "scale": 2, "colors": [[0.1, 0.1, 0.1], [0.9, 0.8, 0.6]]}}},
    {"shape": "sphere", "radius": 0.4, "transform": {"translate": [0.2, 0.6, 0]},
     "material": {"texture": {"type": "fbm", "scale": 4, "colors": [[0.2, 0.0, 0.0], [0.9, 0.9, 0.2]]}}}
  ],
  "paths": [{"type": "stereo", "baseline": 0.25,
             "rig": {"type": "poses", "poses": [{"center": [0, -1, 0], "look_at": [0, 6, 0]},
                                                {"center": [-0.5, -1.2, 0.3], "look_at": [0.2, 5, 0]}]}}]
})";

TEST(GroundTruth, StereoDisparityIsFocalTimesBaselineOverDepth) {
  test::TempDir dir;
  WriteStringAtomic(dir.File("s.json"), kStereoScene);
  RenderOptions o;
  o.show_progress = false;
  RenderScene(LoadScene(dir.File("s.json")), o, dir.File("out"));
  const std::string out = dir.File("out");
  EXPECT_EQ(ReadFileToString(out + "/stereo_pairs.txt"),
            "0000.png 0001.png 0.25\n0002.png 0003.png 0.25\n");
  const Reconstruction gt = ReadColmapText(out + "/gt");
  const Camera& cam = gt.GetCamera(1);
  for (int pair = 0; pair < 2; ++pair) {
    const Image& left = gt.GetImage(2 * pair + 1);
    const Image& right = gt.GetImage(2 * pair + 2);
    const std::string stem = left.name.substr(0, 4);
    const BitmapF disp = ReadPfm(out + "/gt/disparity/" + stem + ".pfm");
    const BitmapF depth = ReadPfm(out + "/gt/depth/" + stem + ".pfm");
    const BitmapF right_depth = ReadPfm(out + "/gt/depth/" + right.name.substr(0, 4) + ".pfm");
    const BitmapU8 nonocc = ReadBitmap(out + "/gt/nonocc/" + stem + ".png", 1);
    const BitmapU8 limg = ReadBitmap(out + "/images/" + left.name, 3);
    const BitmapU8 rimg = ReadBitmap(out + "/images/" + right.name, 3);
    size_t checked = 0, occluded = 0;
    double max_dx = 0, max_dy = 0, color_err = 0, max_disp = 0;
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        const float z = depth(x, y), d = disp(x, y);
        ASSERT_EQ(std::isfinite(z), std::isfinite(d));
        if (!std::isfinite(z)) continue;
        EXPECT_NEAR(d, cam.FocalLengthX() * 0.25 / z, 1e-5 * d);
        max_disp = std::max(max_disp, static_cast<double>(d));
        if (nonocc(x, y) == 0) {
          ++occluded;
          continue;
        }
        // The left pixel's surface point lands at x - d on the same row of the right image.
        const Eigen::Vector2d uv = cam.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
        const Eigen::Vector3d p =
            left.cam_from_world.Inverse() * Eigen::Vector3d(uv.x() * z, uv.y() * z, z);
        const Eigen::Vector2d xr = cam.ImgFromCam(right.cam_from_world * p);
        max_dx = std::max(max_dx, std::abs(xr.x() - (x + 0.5 - d)));
        max_dy = std::max(max_dy, std::abs(xr.y() - (y + 0.5)));
        // Same depth in the right camera (pure x translation).
        EXPECT_NEAR((right.cam_from_world * p).z(), z, 1e-5 * z);
        const int rx = static_cast<int>(xr.x());
        if (rx >= 0 && rx < cam.width) {
          double e = 0;
          for (int c = 0; c < 3; ++c) e += std::abs(int(limg(x, y, c)) - int(rimg(rx, y, c)));
          color_err += e / 3;
        }
        ++checked;
      }
    }
    EXPECT_GT(checked, 10000u);
    EXPECT_GT(occluded, 50u);  // beside the sphere and at the left border
    EXPECT_LT(max_dx, 1e-3);
    EXPECT_LT(max_dy, 1e-6);
    EXPECT_GT(max_disp, 20.0);
    EXPECT_LT(color_err / checked, 12.0);  // nearest-pixel lookup: half a pixel of texture shift
  }
}

// A tiny scene for the cache tests (quick even under the sanitizers).
std::string TinySceneFile(const test::TempDir& dir) {
  std::string text = ReadFileToString(SmokeFile());
  text.replace(text.find("\"width\": 320, \"height\": 240, \"focal\": 280"), 41,
               "\"width\": 80, \"height\": 60, \"focal\": 70");
  text.replace(text.find("\"num_views\": 16"), 15, "\"num_views\": 3");
  WriteStringAtomic(dir.File("tiny.json"), text);
  return dir.File("tiny.json");
}

TEST(Render, CacheRendersOnceAndSurvivesARace) {
  test::TempDir cache, scenes;
  const std::string scene = TinySceneFile(scenes);
  // Two threads race to render the same scene and seed; both get the same folder.
  std::string a, b;
  std::thread t1([&] { a = EnsureSceneRendered(scene, 99, cache.path()); });
  std::thread t2([&] { b = EnsureSceneRendered(scene, 99, cache.path()); });
  t1.join();
  t2.join();
  EXPECT_EQ(a, b);
  EXPECT_TRUE(fs::exists(a + "/manifest.json"));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(cache.path())) {
    ++entries;
    EXPECT_EQ(e.path().string(), a);  // no temporary folders left behind
  }
  EXPECT_EQ(entries, 1);
  const auto stamp = fs::last_write_time(a + "/manifest.json");
  EXPECT_EQ(EnsureSceneRendered(scene, 99, cache.path()), a);
  EXPECT_EQ(fs::last_write_time(a + "/manifest.json"), stamp);  // not rendered again
  // Another seed is another folder.
  EXPECT_NE(EnsureSceneRendered(scene, 98, cache.path()), a);
  // The temporary folder of a killed render (its process is gone) is cleaned up by the next one.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  const std::string stale = cache.path() + "/." + fs::path(a).filename().string() + ".tmp-" +
                            std::to_string(child) + "-0";
  fs::create_directories(stale + "/images");
  fs::remove_all(a);
  EXPECT_EQ(EnsureSceneRendered(scene, 99, cache.path()), a);
  EXPECT_FALSE(fs::exists(stale));
}

// A render into a folder that holds other files (a workspace's scene/, a user's folder): they
// stay, also on a second render; what the first render wrote and the second does not is removed.
TEST(Render, AFolderIsRenderedIntoFileByFileAndOtherFilesStay) {
  test::TempDir dir;
  const std::string three = TinySceneFile(dir);
  std::string text = ReadFileToString(three);
  text.replace(text.find("\"num_views\": 3"), 14, "\"num_views\": 2");
  WriteStringAtomic(dir.File("two.json"), text);
  const std::string out = dir.File("out");
  WriteStringAtomic(out + "/notes.txt", "mine");
  WriteStringAtomic(out + "/images/mine.txt", "mine too");
  RenderOptions o;
  o.samples_per_pixel = 1;
  o.show_progress = false;
  RenderScene(LoadScene(three), o, out);
  EXPECT_TRUE(fs::exists(out + "/images/0002.png"));
  EXPECT_TRUE(fs::exists(out + "/gt/depth/0002.pfm"));
  RenderScene(LoadScene(dir.File("two.json")), o, out);
  EXPECT_EQ(ReadFileToString(out + "/notes.txt"), "mine");
  EXPECT_EQ(ReadFileToString(out + "/images/mine.txt"), "mine too");
  EXPECT_TRUE(fs::exists(out + "/images/0001.png"));
  EXPECT_FALSE(fs::exists(out + "/images/0002.png")) << "the first render's third view stayed";
  EXPECT_FALSE(fs::exists(out + "/gt/depth/0002.pfm"));
  EXPECT_EQ(nlohmann::json::parse(ReadFileToString(out + "/manifest.json")).at("images").size(),
            2u);
  // The second render's files are those of a render into an empty folder, byte for byte.
  RenderScene(LoadScene(dir.File("two.json")), o, dir.File("fresh"));
  std::map<std::string, std::string> got = ReadTree(out);
  got.erase("notes.txt");
  got.erase("images/mine.txt");
  EXPECT_TRUE(got == ReadTree(dir.File("fresh")));
  // Nothing is left beside the folder but the folders of the test.
  for (const auto& e : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST(RenderCli, RendersASceneAndReportsMalformedFiles) {
  test::TempDir dir;
  std::string out;
  const std::string cmd = test::MvreconBinary() + " -q render " + SmokeFile() + " --out " +
                          dir.File("r") + " --seed 3 --spp 1 --gt-points 50";
  ASSERT_EQ(test::RunCommand(cmd, &out), 0) << out;
  EXPECT_TRUE(fs::exists(dir.File("r/images/0007.png")));
  EXPECT_TRUE(fs::exists(dir.File("r/gt/points3D.txt")));
  const nlohmann::json m = nlohmann::json::parse(ReadFileToString(dir.File("r/manifest.json")));
  EXPECT_EQ(m["seed"], 3);
  EXPECT_EQ(m["samples_per_pixel"], 1);
  // Another process, another thread count: the same bytes.
  ASSERT_EQ(test::RunCommand(cmd.substr(0, cmd.find(" --out ")) + " --out " + dir.File("r2") +
                                 " --seed 3 --spp 1 --gt-points 50 --threads 1",
                             &out),
            0)
      << out;
  const auto first = ReadTree(dir.File("r")), second = ReadTree(dir.File("r2"));
  ASSERT_EQ(first.size(), second.size());
  for (const auto& [name, bytes] : first) EXPECT_TRUE(bytes == second.at(name)) << name;
  // A scene by name from datasets-synthetic/ (found beside the binary's source tree).
  ASSERT_EQ(test::RunCommand(test::MvreconBinary() +
                                 " -q render smoke --spp 1 --gt-points 0 --out " + dir.File("n"),
                             &out),
            0)
      << out;
  std::string text = ReadFileToString(SmokeFile());
  text.replace(text.find("\"shininess\": 40"), 15, "\"shininess\": \"x\"");
  WriteStringAtomic(dir.File("bad.json"), text);
  EXPECT_EQ(test::RunCommand(test::MvreconBinary() + " render " + dir.File("bad.json") + " --out " +
                                 dir.File("b"),
                             &out),
            1);
  EXPECT_NE(out.find("bad.json"), std::string::npos) << out;
  EXPECT_NE(out.find("materials.stone.shininess: expected a number"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir.File("b")));
  EXPECT_EQ(test::RunCommand(test::MvreconBinary() + " render no_such_scene --out " + dir.File("c"),
                             &out),
            1);
  EXPECT_NE(out.find("no such scene"), std::string::npos) << out;
}

}  // namespace
}  // namespace mvr
