#include "mvr/synth/street_scene.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/random.h"
#include "synth/camera_paths.h"

namespace mvr {
namespace {

using nlohmann::json;

// The walk scene's materials (datasets-synthetic/walk.json): solid noise textures, so that no two
// facades look alike and retrieval has something to tell them apart by.
constexpr const char* kMaterials = R"({
  "asphalt": {"texture": {"type": "fbm", "scale": 1.5, "octaves": 11, "gain": 0.78,
    "contrast": 2.2, "colors": ["#1c1c1e", "#3a3a3c", "#5a5a58", "#7a7872"]}},
  "paving": {"texture": {"type": "tiles", "tile_size": [0.6, 0.3], "mortar": 0.06,
    "variation": 0.25, "detail": 0.35, "scale": 2, "colors": ["#a39c8e", "#5e5850"]}},
  "plaster_a": {"texture": {"type": "fbm", "scale": 0.8, "octaves": 11, "gain": 0.74,
    "contrast": 1.8, "colors": ["#8a6f52", "#c2a27c", "#e3cfb0", "#f2e6d0"]}},
  "plaster_b": {"texture": {"type": "fbm", "scale": 0.9, "octaves": 11, "gain": 0.74,
    "contrast": 1.8, "colors": ["#4f6a6e", "#7fa0a0", "#b9cfc9", "#e0ebe4"]}},
  "plaster_c": {"texture": {"type": "fbm", "scale": 1.1, "octaves": 11, "gain": 0.74,
    "contrast": 1.8, "colors": ["#7a3e2e", "#b0604a", "#d99a7a", "#efcdb4"]}},
  "brick": {"texture": {"type": "tiles", "tile_size": [0.25, 0.08], "mortar": 0.12,
    "variation": 0.3, "detail": 0.3, "scale": 3, "colors": ["#8e3b24", "#c9c0ae"]}},
  "brick_dark": {"texture": {"type": "tiles", "tile_size": [0.3, 0.1], "mortar": 0.1,
    "variation": 0.35, "detail": 0.3, "scale": 3, "colors": ["#4e2a1e", "#a7a092"]}},
  "stone": {"texture": {"type": "marble", "scale": 0.6, "octaves": 9, "gain": 0.72,
    "turbulence": 4, "colors": ["#6e6a62", "#b7b1a4", "#e2ddd0"]}},
  "glass": {"diffuse": [0.03, 0.04, 0.05], "specular": 0.6, "shininess": 200},
  "mural": {"texture": {"type": "turbulence", "scale": 0.7, "octaves": 10, "gain": 0.72,
    "contrast": 1.6, "colors": ["#1f3b5a", "#c94f3d", "#f0c05a", "#3f8f6a", "#efe6d2"]}},
  "metal": {"diffuse": [0.08, 0.09, 0.1], "specular": 0.5, "shininess": 60, "texture":
    {"type": "fbm", "scale": 8, "octaves": 6, "gain": 0.74, "contrast": 1.2, "colors":
    ["#18191b", "#3a3d40"]}},
  "terracotta": {"texture": {"type": "fbm", "scale": 5, "octaves": 8, "gain": 0.74,
    "contrast": 1.8, "colors": ["#6b2f1a", "#a8583a", "#d08a60"]}},
  "leaves": {"texture": {"type": "fbm", "scale": 6, "octaves": 9, "gain": 0.75, "contrast":
    2.2, "colors": ["#16300f", "#2f5a1c", "#5f8a2e", "#a3c060"]}}
})";

constexpr double kLaneY = 2.2;      // the lanes the camera walks, either side of the centre line
constexpr double kFacadeY = 6.0;    // building fronts
constexpr double kSidewalkY = 5.0;  // centre of the sidewalks
constexpr double kTurn = 2.3;       // how far the U-turns reach beyond the lanes' ends

json Box(const std::string& name, double sx, double sy, double sz, double x, double y, double z,
         const std::string& material) {
  return {{"name", name},
          {"shape", "box"},
          {"size", {sx, sy, sz}},
          {"transform", {{"translate", {x, y, z}}}},
          {"material", material}};
}

json Lathe(const std::string& name, const json& profile, int segments, double x, double y, double z,
           const std::string& material) {
  return {{"name", name},
          {"shape", "lathe"},
          {"profile", profile},
          {"segments", segments},
          {"transform", {{"translate", {x, y, z}}}},
          {"material", material}};
}

// Buildings with windows along one side (side = -1 south, +1 north) from x0 to x1.
void AddBuildings(int side, double x0, double x1, Rng* rng, json* objects) {
  static const std::vector<std::string> facades = {"plaster_a", "plaster_b",  "plaster_c",
                                                   "brick",     "brick_dark", "stone"};
  const char tag = side < 0 ? 's' : 'n';
  double x = x0;
  for (int b = 0; x < x1; ++b) {
    const double width = rng->Uniform(5.0, 8.5);
    const double depth = rng->Uniform(5.0, 7.5);
    const double height = rng->Uniform(4.8, 11.5);
    const std::string material = facades[rng->UniformInt(0, facades.size() - 1)];
    const double cx = x + width / 2;
    const std::string name = fmt::format("building_{}{}", tag, b);
    objects->push_back(
        Box(name, width, depth, height, cx, side * (kFacadeY + depth / 2), height / 2, material));
    const int columns = std::max(1, static_cast<int>(width / 2.4));
    const int floors = std::max(1, static_cast<int>((height - 1.0) / 3.0));
    for (int f = 0; f < floors; ++f) {
      for (int c = 0; c < columns; ++c) {
        if (rng->Uniform() < 0.2) continue;  // irregular rows: fewer repeated patterns
        const double wx = cx + (c - (columns - 1) / 2.0) * (width / columns);
        objects->push_back(Box(fmt::format("{}_win{}_{}", name, f, c), 1.1, 0.06, 1.4, wx,
                               side * (kFacadeY - 0.03), 1.8 + 3.0 * f, "glass"));
      }
    }
    x += width + rng->Uniform(0.0, 0.6);
  }
}

// The closed route: down the south lane, a U-turn, back along the north lane, a U-turn to the
// start. Waypoints every few metres keep the spline's segments alike (no overshoot at the turns).
std::vector<Eigen::Vector3d> Route(double half_length) {
  std::vector<Eigen::Vector3d> w;
  const int steps = std::max(2, static_cast<int>(std::ceil(2 * half_length / 6.0)));
  for (int i = 0; i <= steps; ++i)
    w.emplace_back(-half_length + 2 * half_length * i / steps, -kLaneY, 0);
  w.emplace_back(half_length + kTurn, 0, 0);
  for (int i = 0; i <= steps; ++i)
    w.emplace_back(half_length - 2 * half_length * i / steps, kLaneY, 0);
  w.emplace_back(-half_length - kTurn, 0, 0);
  return w;
}

}  // namespace

void StreetSceneOptions::Check() const {
  MVR_CHECK_OPTION(num_views >= 20 && num_views <= 100000, "num_views", "must be in 20..100000");
  MVR_CHECK_OPTION(view_spacing >= 0.1 && view_spacing <= 10.0, "view_spacing",
                   "must be in 0.1..10 metres");
}

std::string StreetSceneJson(const StreetSceneOptions& o) {
  o.Check();
  // Route length: two lanes of 2 * half_length plus the two U-turns (about pi * kLaneY each).
  const double turns = 2 * M_PI * kLaneY;
  const double half_length = std::max(6.0, (o.num_views * o.view_spacing - turns) / 4.0);
  const double street_end = half_length + kTurn + 4.0;
  Rng rng(o.seed * 0x9e3779b97f4a7c15ull + 17);

  json objects = json::array();
  objects.push_back({{"name", "road"},
                     {"shape", "plane"},
                     {"size", {2 * street_end + 4, 2 * kFacadeY + 2}},
                     {"material", "asphalt"}});
  for (int side : {-1, 1}) {
    objects.push_back(Box(side < 0 ? "sidewalk_s" : "sidewalk_n", 2 * street_end, 2.0, 0.15, 0,
                          side * kSidewalkY, 0.075, "paving"));
    AddBuildings(side, -street_end, street_end, &rng, &objects);
  }
  for (int side : {-1, 1}) {
    objects.push_back(Box(side < 0 ? "end_wall_w" : "end_wall_e", 0.6, 2 * kFacadeY + 0.2, 7.0,
                          side * street_end, 0, 3.5, "mural"));
  }
  const json lamp = {{0, 0},      {0.09, 0},    {0.06, 0.2}, {0.05, 3.6},
                     {0.18, 3.7}, {0.12, 3.95}, {0, 4.0}};
  const json planter = {{0, 0}, {0.35, 0}, {0.5, 0.55}, {0.44, 0.55}, {0.3, 0.12}, {0, 0.12}};
  int k = 0;
  for (double x = -street_end + 3; x < street_end - 3; x += 4.5, ++k) {
    const double side = k % 2 == 0 ? -1.0 : 1.0;
    if (k % 3 != 2) {
      objects.push_back(Lathe(fmt::format("lamp{}", k), lamp, 24, x, side * 4.4, 0.15, "metal"));
    } else {
      objects.push_back(
          Lathe(fmt::format("planter{}", k), planter, 48, x, side * 5.3, 0.15, "terracotta"));
      objects.push_back(
          {{"name", fmt::format("shrub{}", k)},
           {"shape", "sphere"},
           {"radius", 0.45},
           {"segments", 32},
           {"transform", {{"translate", {x, side * 5.3, 0.75}}, {"scale", {1, 1, 0.8}}}},
           {"material", "leaves"}});
    }
  }

  synth::WalkParams walk;
  walk.waypoints = Route(half_length);
  walk.num_views = o.num_views;
  walk.eye_height = 1.6;
  walk.look_ahead = 5.0;
  walk.look_down_deg = 6.0;
  walk.sway = 0.03;
  const synth::PathViews views = synth::WalkPath(walk);
  std::vector<int> order(views.cam_from_world.size());
  std::iota(order.begin(), order.end(), 0);
  if (o.shuffled) {
    for (int i = static_cast<int>(order.size()) - 1; i > 0; --i)
      std::swap(order[i], order[rng.UniformInt(0, i)]);
  }
  json poses = json::array();
  for (int i : order) {
    const Rigid3d& p = views.cam_from_world[i];
    const Eigen::Quaterniond& q = p.rotation;
    poses.push_back({{"qvec", {q.w(), q.x(), q.y(), q.z()}},
                     {"tvec", {p.translation.x(), p.translation.y(), p.translation.z()}}});
  }

  const std::string name =
      !o.name.empty() ? o.name
                      : fmt::format("street-{}{}", o.num_views, o.shuffled ? "-shuffled" : "");
  const json scene = {
      {"name", name},
      {"description",
       fmt::format("{} frames along a {:.0f} m street and back on the other side, {:.2g} m apart; "
                   "640x480, {}",
                   o.num_views, 2 * half_length, o.view_spacing,
                   o.shuffled ? "image names shuffled (unordered)" : "ordered, closed loop")},
      {"seed", o.seed},
      {"camera",
       {{"model", "SIMPLE_RADIAL"},
        {"width", 640},
        {"height", 480},
        {"focal", 420},
        {"distortion", json::array({-0.06})}}},
      {"render",
       {{"spp", 4},
        {"background", {{"top", {0.3, 0.45, 0.8}}, {"bottom", {0.78, 0.82, 0.9}}}},
        {"read_noise", 1.5},
        {"shot_noise", 2.5},
        {"vignetting", 0.2},
        {"exposure_jitter", 0.04},
        {"gt_points_per_image", 250}}},
      {"materials", json::parse(kMaterials)},
      {"lights",
       {{{"type", "ambient"}, {"color", {0.8, 0.87, 1.0}}, {"intensity", 0.4}},
        {{"type", "directional"},
         {"direction", {-0.35, 0.55, -0.75}},
         {"color", {1.0, 0.95, 0.85}},
         {"intensity", 0.85},
         {"angle_deg", 1.0}}}},
      {"objects", objects},
      {"paths", json::array({json{{"type", "poses"},
                                  {"ordered", !o.shuffled},
                                  {"closed_loop", !o.shuffled},
                                  {"poses", poses}}})}};
  return scene.dump(1);
}

}  // namespace mvr
