#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/synth/renderer.h"
#include "mvr/synth/scene.h"
#include "mvr/synth/street_scene.h"
#include "test_support.h"

namespace mvr {
namespace {

const char* kMinimal = R"({
  "name": "mini",
  "camera": {"model": "PINHOLE", "width": 64, "height": 48, "focal": 60},
  "objects": [
    {"shape": "plane", "size": [10, 10]},
    {"shape": "sphere", "radius": 0.5, "transform": {"translate": [0, 0, 0.5]}, "mask": true},
    {"shape": "box", "size": [0.5, 0.5, 0.5], "transform": {"translate": [1, 0, 0.25]},
     "material": {"diffuse": [0.5, 0.4, 0.3], "specular": 0.2, "shininess": 20}}
  ],
  "paths": [{"type": "orbit", "num_views": 6, "radius": 4, "height": 2}]
})";

// Replaces the first occurrence of `from` in kMinimal.
std::string Edit(const std::string& from, const std::string& to) {
  std::string s = kMinimal;
  const size_t pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return s.replace(pos, from.size(), to);
}

// The message of the InputError that parsing `json` throws ("" if it does not throw).
std::string ParseError(const std::string& json) {
  try {
    ParseScene(json, "dir/test.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Found with the fuzz targets (tests/fuzz/fuzz_scene.cpp): a number beyond double's range is the
// JSON library's out_of_range, not its parse_error, and left the reader as an uncaught exception.
TEST(SceneFile, NumberBeyondDoubleIsAnInputError) {
  const std::string e = ParseError(Edit(R"("focal": 60)", R"("focal": 1e400)"));
  EXPECT_NE(e.find("dir/test.json"), std::string::npos) << e;
  EXPECT_NE(e.find("number overflow"), std::string::npos) << e;
}

// Found with the scene's fuzz target: a sphere of 100000 x 100000 segments (within each field's
// range) asked for 2e10 triangles from a few bytes of JSON.
TEST(SceneFile, GeneratedShapesAreLimitedInTriangles) {
  std::string e = ParseError(Edit(R"("radius": 0.5,)", R"("radius": 0.5, "segments": 100000,)"));
  EXPECT_NE(e.find("objects[1].segments: 100000 x 50000 segments make 10000000000 triangles, "
                   "over the limit of 4000000 per shape"),
            std::string::npos)
      << e;
  e = ParseError(Edit(R"("size": [10, 10]})", R"("size": [10, 10], "segments": [3000, 1000]})"));
  EXPECT_NE(e.find("objects[0].segments: 3000 x 1000 segments make 6000000 triangles"),
            std::string::npos)
      << e;
  // Within the limit: read.
  EXPECT_EQ(
      ParseError(Edit(R"("size": [10, 10]})", R"("size": [10, 10], "segments": [200, 100]})")), "");
}

TEST(SceneFile, MinimalSceneParses) {
  const SceneDescription s = ParseScene(kMinimal, "dir/test.json");
  EXPECT_EQ(s.name, "mini");
  EXPECT_EQ(s.views.size(), 6u);
  EXPECT_EQ(s.views[0].name, "0000.png");
  EXPECT_EQ(s.views[5].name, "0005.png");
  EXPECT_EQ(s.objects.size(), 3u);
  EXPECT_TRUE(s.HasMasks());
  EXPECT_TRUE(s.closed_loop);
  EXPECT_TRUE(s.ordered_sequence);
  EXPECT_EQ(s.camera.model_id, CameraModelId::kPinhole);
  EXPECT_DOUBLE_EQ(s.camera.PrincipalPointX(), 32.0);
  EXPECT_EQ(s.lights.size(), 2u);  // default ambient + sun
  EXPECT_NEAR(s.objects[2].material.specular.x(), 0.2, 1e-12);
  // The transform is applied to the mesh.
  EXPECT_NEAR(s.objects[1].mesh.BoundingBox().center().z(), 0.5, 1e-6);
  EXPECT_EQ(s.input_files, std::vector<std::string>{"dir/test.json"});
}

TEST(SceneFile, ErrorsNameTheFileAndTheFieldPath) {
  std::string e = ParseError(Edit(R"("shininess": 20)", R"("shininess": "shiny")"));
  EXPECT_NE(e.find("dir/test.json"), std::string::npos) << e;
  EXPECT_NE(e.find("objects[2].material.shininess: expected a number"), std::string::npos) << e;

  e = ParseError(Edit(R"("radius": 0.5)", R"("radus": 0.5)"));
  EXPECT_NE(e.find("objects[1].radius: missing"), std::string::npos) << e;

  e = ParseError(Edit(R"("mask": true)", R"("mask": true, "colour": 3)"));
  EXPECT_NE(e.find("objects[1].colour: unknown field"), std::string::npos) << e;

  e = ParseError(Edit(R"("PINHOLE")", R"("FISHEYE")"));
  EXPECT_NE(e.find("camera.model: unknown camera model"), std::string::npos) << e;

  e = ParseError(Edit(R"("num_views": 6)", R"("num_views": -2)"));
  EXPECT_NE(e.find("paths[0].num_views: expected an integer in"), std::string::npos) << e;

  e = ParseError(Edit(R"("shape": "box")", R"("shape": "cube")"));
  EXPECT_NE(e.find("objects[2].shape: unknown shape \"cube\""), std::string::npos) << e;

  e = ParseError(Edit(R"("size": [0.5, 0.5, 0.5])", R"("size": [0.5, 0.5])"));
  EXPECT_NE(e.find("objects[2].size: expected 3 numbers"), std::string::npos) << e;

  e = ParseError(Edit(R"("diffuse": [0.5, 0.4, 0.3])", R"("diffuse": "red")"));
  EXPECT_NE(e.find("objects[2].material.diffuse: expected a colour"), std::string::npos) << e;

  e = ParseError(Edit(R"("focal": 60)", R"("fov": 60)"));
  EXPECT_NE(e.find("camera"), std::string::npos) << e;

  e = ParseError(Edit(R"("type": "orbit")", R"("type": "spiral")"));
  EXPECT_NE(e.find("paths[0].type: unknown path type"), std::string::npos) << e;

  // A syntax error names the line.
  e = ParseError(Edit(R"("name": "mini",)", R"("name": "mini",,)"));
  EXPECT_NE(e.find("dir/test.json:2:"), std::string::npos) << e;

  // A material name that is not defined.
  e = ParseError(Edit(R"("mask": true})", R"("mask": true, "material": "gold"})"));
  EXPECT_NE(e.find("objects[1].material: no material named \"gold\""), std::string::npos) << e;

  // Stereo with a distorted camera.
  std::string stereo = Edit(R"("model": "PINHOLE", "width": 64, "height": 48, "focal": 60)",
                            R"("model": "SIMPLE_RADIAL", "width": 64, "height": 48, "focal": 60,
                               "distortion": [0.1])");
  stereo = stereo.substr(0, stereo.find("\"paths\"")) +
           R"("paths": [{"type": "stereo", "baseline": 0.2,
                         "rig": {"type": "orbit", "num_views": 2, "radius": 4}}]})";
  e = ParseError(stereo);
  EXPECT_NE(e.find("paths[0].type: a rectified stereo rig needs a camera without distortion"),
            std::string::npos)
      << e;
}

TEST(SceneFile, LoadSceneNamesAMissingFile) {
  try {
    LoadScene("/no/such/scene.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/scene.json"), std::string::npos);
  }
}

TEST(SceneFile, CameraIntrinsicsFromParamsFovAndDistortion) {
  SceneDescription s =
      ParseScene(Edit(R"("model": "PINHOLE", "width": 64, "height": 48, "focal": 60)",
                      R"("model": "OPENCV", "width": 64, "height": 48, "fov_deg": 90,
              "principal_point": [30, 20], "distortion": [0.01, -0.002, 0.001, 0.0005])"),
                 "t.json");
  EXPECT_NEAR(s.camera.FocalLengthX(), 32.0, 1e-9);
  EXPECT_DOUBLE_EQ(s.camera.PrincipalPointY(), 20.0);
  EXPECT_DOUBLE_EQ(s.camera.params[7], 0.0005);
  s = ParseScene(
      Edit(R"("model": "PINHOLE", "width": 64, "height": 48, "focal": 60)",
           R"("model": "RADIAL", "width": 64, "height": 48, "params": [50, 31, 23, 0.1, 0.01])"),
      "t.json");
  EXPECT_EQ(s.camera.params, (std::vector<double>{50, 31, 23, 0.1, 0.01}));
  const std::string e =
      ParseError(Edit(R"("model": "PINHOLE", "width": 64, "height": 48, "focal": 60)",
                      R"("model": "RADIAL", "width": 64, "height": 48, "params": [50, 31, 23])"));
  EXPECT_NE(e.find("camera.params: RADIAL has 5 parameters"), std::string::npos) << e;
}

TEST(CameraPaths, LookAtFollowsTheColmapFrame) {
  const Eigen::Vector3d center(3, -2, 1.5), target(0, 0, 0.5);
  const Rigid3d cam = LookAt(center, target);
  EXPECT_TRUE(cam.Center().isApprox(center, 1e-12));
  const Eigen::Vector3d t = cam * target;
  EXPECT_NEAR(t.x(), 0.0, 1e-12);
  EXPECT_NEAR(t.y(), 0.0, 1e-12);
  EXPECT_NEAR(t.z(), (target - center).norm(), 1e-12);
  // A point above the target is up in the image (negative y), one to the right has positive x.
  EXPECT_LT((cam * (target + Eigen::Vector3d(0, 0, 0.1))).y(), 0.0);
  const Eigen::Vector3d right = (target - center).cross(Eigen::Vector3d::UnitZ());
  EXPECT_GT((cam * (target + 0.1 * right.normalized())).x(), 0.0);
}

TEST(CameraPaths, OrbitClosesALoopAndLooksAtItsTarget) {
  const SceneDescription s =
      ParseScene(Edit(R"({"type": "orbit", "num_views": 6, "radius": 4, "height": 2})",
                      R"({"type": "orbit", "num_views": 12, "radius": 4, "height": 2,
                                                 "look_at": [0, 0, 0.5]})"),
                 "t.json");
  ASSERT_EQ(s.views.size(), 12u);
  std::vector<double> steps;
  for (size_t i = 0; i < s.views.size(); ++i) {
    const Eigen::Vector3d c = s.views[i].cam_from_world.Center();
    EXPECT_NEAR(std::hypot(c.x(), c.y()), 4.0, 1e-9);
    EXPECT_NEAR(c.z(), 2.0, 1e-9);
    const Eigen::Vector2d px =
        s.camera.ImgFromCam(s.views[i].cam_from_world * Eigen::Vector3d(0, 0, 0.5));
    EXPECT_NEAR(px.x(), 32.0, 1e-6);
    EXPECT_NEAR(px.y(), 24.0, 1e-6);
    steps.push_back((s.views[(i + 1) % 12].cam_from_world.Center() - c).norm());
  }
  // Even spacing, including from the last view back to the first.
  for (double d : steps) EXPECT_NEAR(d, steps[0], 1e-9);
}

TEST(CameraPaths, TurntableLightsTurnWithTheCamera) {
  const SceneDescription s = ParseScene(
      Edit(
          R"({"type": "orbit", "num_views": 6, "radius": 4, "height": 2})",
          R"({"type": "turntable", "num_views": 8, "radius": 4, "height": 1, "center": [1, 2, 0]})"),
      "t.json");
  ASSERT_EQ(s.views.size(), 8u);
  EXPECT_TRUE(s.closed_loop);
  const Eigen::Vector3d c0 = s.views[0].cam_from_world.Center();
  for (const SceneView& v : s.views) {
    // The light frame carries the first camera onto this one (about the turntable's axis), so a
    // light fixed relative to the camera stays fixed relative to it.
    EXPECT_TRUE((v.world_from_lights * c0).isApprox(v.cam_from_world.Center(), 1e-9));
    EXPECT_TRUE(
        (v.world_from_lights * Eigen::Vector3d(1, 2, 5)).isApprox(Eigen::Vector3d(1, 2, 5), 1e-9));
  }
  // An orbit keeps the lights in the world.
  const SceneDescription o = ParseScene(kMinimal, "t.json");
  EXPECT_TRUE(o.views[3].world_from_lights.translation.isZero(0));
  EXPECT_TRUE(o.views[3].world_from_lights.rotation.isApprox(Eigen::Quaterniond::Identity()));
}

TEST(CameraPaths, WalkGoesAroundItsRouteAndComesBack) {
  const SceneDescription s =
      ParseScene(Edit(R"({"type": "orbit", "num_views": 6, "radius": 4, "height": 2})",
                      R"({"type": "walk", "num_views": 40, "eye_height": 1.6,
               "waypoints": [[-4, -1], [4, -1], [5, 0], [4, 1], [-4, 1], [-5, 0]]})"),
                 "t.json");
  ASSERT_EQ(s.views.size(), 40u);
  EXPECT_TRUE(s.closed_loop);
  EXPECT_TRUE(s.ordered_sequence);
  double lo = 1e9, hi = 0;
  double max_x = -1e9;
  int forward = 0;
  for (size_t i = 0; i < s.views.size(); ++i) {
    const Eigen::Vector3d c = s.views[i].cam_from_world.Center();
    EXPECT_NEAR(c.z(), 1.6, 1e-9);
    const double d = (s.views[(i + 1) % s.views.size()].cam_from_world.Center() - c).norm();
    lo = std::min(lo, d);
    hi = std::max(hi, d);
    max_x = std::max(max_x, c.x());
    // Looking forward: the next centre is in front of the camera (except in the tight turns,
    // where the camera already looks across the turn).
    const Eigen::Vector3d next = s.views[(i + 1) % s.views.size()].cam_from_world.Center();
    forward += (s.views[i].cam_from_world * next).z() > 0.0;
  }
  EXPECT_GT(forward, 30);
  EXPECT_GT(lo, 0.8 * hi);  // near-even spacing by arc length (chords differ a little in turns)
  EXPECT_GT(max_x, 4.5);    // reached the far end
}

TEST(CameraPaths, StereoRigIsRectified) {
  const SceneDescription s =
      ParseScene(Edit(R"({"type": "orbit", "num_views": 6, "radius": 4, "height": 2})",
                      R"({"type": "stereo", "baseline": 0.3,
               "rig": {"type": "poses", "poses": [{"center": [0, -4, 1], "look_at": [0, 0, 0.5]},
                                                  {"center": [1, -4, 1], "look_at": [0, 0, 0.5]}]}})"),
                 "t.json");
  ASSERT_EQ(s.views.size(), 4u);
  ASSERT_EQ(s.stereo_pairs.size(), 2u);
  EXPECT_FALSE(s.closed_loop);
  for (const StereoPair& p : s.stereo_pairs) {
    const Rigid3d& l = s.views[p.left_view].cam_from_world;
    const Rigid3d& r = s.views[p.right_view].cam_from_world;
    EXPECT_TRUE(l.rotation.isApprox(r.rotation, 1e-15));
    // The right centre is `baseline` along the left camera's +x axis.
    const Eigen::Vector3d in_left = l * r.Center();
    EXPECT_TRUE(in_left.isApprox(Eigen::Vector3d(0.3, 0, 0), 1e-12)) << in_left.transpose();
  }
}

TEST(CameraPaths, RandomViewsAreSeededAndAvoidObjects) {
  const std::string json = Edit(R"({"type": "orbit", "num_views": 6, "radius": 4, "height": 2})",
                                R"({"type": "random", "num_views": 30, "min": [-3, -3, 0.2],
                                    "max": [3, 3, 2], "look_at": [0, 0, 0.3]})");
  const SceneDescription a = ParseScene(json, "t.json"), b = ParseScene(json, "t.json");
  ASSERT_EQ(a.views.size(), 30u);
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(a.views[i].cam_from_world.translation, b.views[i].cam_from_world.translation);
    const Eigen::Vector3d c = a.views[i].cam_from_world.Center();
    // Not inside the sphere's or the box's (expanded) bounding box, nor below the ground plane's.
    EXPECT_GT((c - Eigen::Vector3d(0, 0, 0.5)).norm(), 0.5);
    EXPECT_GT(c.z(), 0.2);
  }
  const SceneDescription other =
      ParseScene(std::string(json).replace(json.find("\"name\": \"mini\""), 14,
                                           "\"name\": \"mini\", \"seed\": 9"),
                 "t.json");
  EXPECT_NE(other.views[0].cam_from_world.translation, a.views[0].cam_from_world.translation);
}

TEST(SceneFile, ImageTexturesAndMeshFilesResolveRelativeToTheScene) {
  test::TempDir dir;
  BitmapU8 tex(8, 8, 3);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x)
      for (int c = 0; c < 3; ++c)
        tex(x, y, c) = static_cast<uint8_t>((x * 31 + y * 17 + c * 50) % 256);
  WriteBitmap(dir.File("tex.png"), tex);
  {
    std::ofstream f(dir.File("tri.obj"));
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
  }
  const std::string json = Edit(R"({"shape": "plane", "size": [10, 10]})",
                                R"({"shape": "plane", "size": [10, 10],
                                    "material": {"texture": {"type": "image", "file": "tex.png"}}},
                                   {"shape": "mesh", "file": "tri.obj"})");
  WriteStringAtomic(dir.File("scene.json"), json);
  const SceneDescription s = LoadScene(dir.File("scene.json"));
  EXPECT_EQ(s.objects.size(), 4u);
  EXPECT_EQ(s.objects[0].material.texture.image.width, 8);
  ASSERT_EQ(s.input_files.size(), 3u);  // scene, texture, mesh
  EXPECT_EQ(s.input_files[1], dir.File("tex.png"));
  EXPECT_EQ(s.input_files[2], dir.File("tri.obj"));
  // A missing texture names the field.
  WriteStringAtomic(dir.File("bad.json"),
                    std::string(json).replace(json.find("tex.png"), 7, "nop.png"));
  try {
    LoadScene(dir.File("bad.json"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0].material.texture.file"), std::string::npos)
        << e.what();
  }
}

TEST(SceneFile, SuiteFilesParse) {
  for (const char* name : {"smoke", "orbit", "turntable", "walk", "stereo", "hard", "default"}) {
    SCOPED_TRACE(name);
    const std::string file = test::SourceDir() + "/datasets-synthetic/" + name + ".json";
    const SceneDescription s = LoadScene(file);
    EXPECT_EQ(s.name, name);
    EXPECT_GT(s.views.size(), 0u);
  }
}

// The street family: the street grows with the number of views at a constant spacing, and the
// shuffled member holds the same poses under other names.
TEST(StreetScene, LengthGrowsWithViewsAndShuffledHoldsTheSamePoses) {
  auto extent = [](const SceneDescription& s) {
    double lo = 1e9, hi = -1e9;
    for (const SceneView& v : s.views) {
      const double x = (v.cam_from_world.rotation.inverse() * -v.cam_from_world.translation).x();
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    return hi - lo;
  };
  StreetSceneOptions o;
  o.num_views = 40;
  const SceneDescription small = ParseScene(StreetSceneJson(o), "street-40.json");
  o.num_views = 160;
  const SceneDescription large = ParseScene(StreetSceneJson(o), "street-160.json");
  o.shuffled = true;
  const SceneDescription shuffled = ParseScene(StreetSceneJson(o), "street-160s.json");
  ASSERT_EQ(small.views.size(), 40u);
  ASSERT_EQ(large.views.size(), 160u);
  EXPECT_TRUE(large.ordered_sequence);
  EXPECT_TRUE(large.closed_loop);
  EXPECT_FALSE(shuffled.ordered_sequence);
  EXPECT_FALSE(shuffled.closed_loop);
  // Four times the views: the route is four times as long (two lanes and two short U-turns).
  const double ratio = extent(large) / extent(small);
  EXPECT_GT(ratio, 4.0);
  EXPECT_LT(ratio, 6.0);
  // Evenly spaced at about view_spacing (the route's length is estimated from the view count).
  double shortest = 1e9, longest = 0, sum = 0;
  for (size_t i = 1; i < large.views.size(); ++i) {
    const Rigid3d& a = large.views[i - 1].cam_from_world;
    const Rigid3d& b = large.views[i].cam_from_world;
    const double step =
        (a.rotation.inverse() * -a.translation - b.rotation.inverse() * -b.translation).norm();
    shortest = std::min(shortest, step);
    longest = std::max(longest, step);
    sum += step;
  }
  EXPECT_NEAR(sum / (large.views.size() - 1), o.view_spacing, 0.15 * o.view_spacing);
  EXPECT_LT(longest, 1.3 * shortest);
  // Same buildings, same poses, another order.
  EXPECT_EQ(shuffled.NumTriangles(), large.NumTriangles());
  int moved = 0;
  std::vector<bool> used(large.views.size(), false);
  for (size_t i = 0; i < shuffled.views.size(); ++i) {
    const Rigid3d& s = shuffled.views[i].cam_from_world;
    int match = -1;
    for (size_t k = 0; k < large.views.size(); ++k) {
      if ((large.views[k].cam_from_world.translation - s.translation).norm() < 1e-9 &&
          large.views[k].cam_from_world.rotation.angularDistance(s.rotation) < 1e-9)
        match = static_cast<int>(k);
    }
    ASSERT_GE(match, 0) << "shuffled view " << i << " is not a view of the ordered street";
    EXPECT_FALSE(used[match]);
    used[match] = true;
    moved += match != static_cast<int>(i);
  }
  EXPECT_GT(moved, 150);
}

TEST(StreetScene, GeneratorFileIsCheckedFieldByField) {
  const test::TempDir dir;
  const std::string file = dir.File("s.json");
  WriteStringAtomic(file, R"({"generator": "street", "num_views": 10})");
  try {
    LoadScene(file);
    FAIL() << "10 views accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("num_views"), std::string::npos) << e.what();
  }
  WriteStringAtomic(file, R"({"generator": "street", "num_views": 30, "colour": 1})");
  EXPECT_THROW(LoadScene(file), InputError);
  WriteStringAtomic(file, R"({"generator": "street", "num_views": 30, "order": "shuffled"})");
  const SceneDescription s = LoadScene(file);
  EXPECT_EQ(s.views.size(), 30u);
  EXPECT_EQ(s.name, "street-30-shuffled");
  EXPECT_EQ(s.input_files, std::vector<std::string>{file});
  const SceneDescription family = LoadScene(test::SourceDir() + "/datasets-synthetic/street.json");
  EXPECT_EQ(family.name, "street-50");
  EXPECT_EQ(family.views.size(), 50u);
  EXPECT_TRUE(family.ordered_sequence);
}

}  // namespace
}  // namespace mvr
