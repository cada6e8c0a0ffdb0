// Reading the JSON scene files (format: datasets-synthetic/README.md).
#include <cmath>
#include <filesystem>
#include <map>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/synth/scene.h"
#include "mvr/synth/street_scene.h"
#include "synth/camera_paths.h"
#include "synth/json_reader.h"
#include "synth/noise.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

using synth::JsonValue;

constexpr double kPi = 3.14159265358979323846;
// The most triangles one generated shape (sphere, torus, plane, heightfield, lathe) may have.
constexpr int64_t kMaxShapeTriangles = 4'000'000;

struct Loader {
  std::string file;
  std::string base_dir;
  uint64_t scene_seed = 0;
  std::map<std::string, MaterialDesc> materials;
  std::vector<std::string> input_files;

  std::string Resolve(const std::string& relative) const {
    const fs::path p(relative);
    return p.is_absolute() || base_dir.empty() ? relative : (fs::path(base_dir) / p).string();
  }

  Camera ReadCamera(const JsonValue& j) const {
    if (!j.Exists()) j.Fail("missing (every scene needs a camera)");
    const std::string model_name = j["model"].String("PINHOLE");
    const CameraModelId model = CameraModelIdFromName(model_name);
    if (model == CameraModelId::kInvalid)
      j["model"].Fail("unknown camera model \"" + model_name +
                      "\" (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL or OPENCV)");
    const int width = j["width"].Required("image width in pixels").Int(0, 1, 100000);
    const int height = j["height"].Required("image height in pixels").Int(0, 1, 100000);
    double focal = 0.0;
    if (j["focal"].Exists()) {
      focal = j["focal"].Number(0, 1e-3, 1e9);
    } else if (j["fov_deg"].Exists()) {
      const double fov = j["fov_deg"].Number(0, 1, 179);
      focal = 0.5 * width / std::tan(0.5 * fov * kPi / 180.0);
    } else if (!j["params"].Exists()) {
      j.Fail("needs one of \"focal\", \"fov_deg\" or \"params\"");
    }
    Camera camera = Camera::Create(1, model, focal > 0 ? focal : 1.0, width, height);
    camera.has_prior_focal_length = true;
    if (j["params"].Exists()) {
      if (j["focal"].Exists() || j["fov_deg"].Exists() || j["principal_point"].Exists() ||
          j["distortion"].Exists())
        j["params"].Fail("give either \"params\" or focal/fov_deg/principal_point/distortion");
      const std::vector<double> params = j["params"].Numbers();
      if (static_cast<int>(params.size()) != CameraModelNumParams(model))
        j["params"].Fail(std::string(model_name) + " has " +
                         std::to_string(CameraModelNumParams(model)) + " parameters (" +
                         VisitCameraModel(model, [](auto m) { return decltype(m)::kParamsInfo; }) +
                         "), got " + std::to_string(params.size()));
      camera.params = params;
    } else {
      if (j["principal_point"].Exists()) {
        const Eigen::Vector2d pp = j["principal_point"].Vec2();
        camera.SetPrincipalPoint(pp.x(), pp.y());
      }
      if (j["distortion"].Exists()) {
        const std::vector<double> d = j["distortion"].Numbers();
        const int extra =
            VisitCameraModel(model, [](auto m) { return decltype(m)::kNumExtraParams; });
        const int idx = VisitCameraModel(model, [](auto m) { return decltype(m)::kExtraIdx; });
        if (static_cast<int>(d.size()) != extra)
          j["distortion"].Fail(std::string(model_name) + " has " + std::to_string(extra) +
                               " distortion parameters, got " + std::to_string(d.size()));
        for (int k = 0; k < extra; ++k) camera.params[idx + k] = d[k];
      }
    }
    std::string why;
    if (!camera.VerifyParams(&why)) j.Fail("invalid camera: " + why);
    return camera;
  }

  RenderSettings ReadRender(const JsonValue& j) const {
    RenderSettings r;
    if (!j.Exists()) return r;
    r.samples_per_pixel = j["spp"].Int(r.samples_per_pixel, 1, 1024);
    r.jitter = j["jitter"].Bool(r.jitter);
    const JsonValue bg = j["background"];
    if (bg.IsObject()) {
      r.background_top = bg["top"].Color(r.background_top);
      r.background_bottom = bg["bottom"].Color(r.background_bottom);
    } else if (bg.Exists()) {
      r.background_top = r.background_bottom = bg.Color();
    }
    r.exposure = j["exposure"].Number(r.exposure, 1e-6, 1e6);
    r.gamma = j["gamma"].Number(r.gamma, 0.1, 10);
    r.read_noise = j["read_noise"].Number(r.read_noise, 0, 255);
    r.shot_noise = j["shot_noise"].Number(r.shot_noise, 0, 255);
    r.vignetting = j["vignetting"].Number(r.vignetting, 0, 1);
    r.exposure_jitter = j["exposure_jitter"].Number(r.exposure_jitter, 0, 0.5);
    r.gt_points_per_image = j["gt_points_per_image"].Int(r.gt_points_per_image, 0, 1000000);
    return r;
  }

  TextureDesc ReadTexture(const JsonValue& j) {
    TextureDesc t;
    const std::string type = j["type"].String();
    static const std::map<std::string, TextureType> kTypes = {
        {"fbm", TextureType::kFbm},       {"turbulence", TextureType::kTurbulence},
        {"marble", TextureType::kMarble}, {"checker", TextureType::kChecker},
        {"tiles", TextureType::kTiles},   {"image", TextureType::kImage}};
    auto it = kTypes.find(type);
    if (it == kTypes.end())
      j["type"].Fail("unknown texture type \"" + type +
                     "\" (fbm, turbulence, marble, checker, tiles or image)");
    t.type = it->second;
    t.scale = j["scale"].Number(t.scale, 1e-6, 1e6);
    t.octaves = j["octaves"].Int(t.octaves, 1, 16);
    t.lacunarity = j["lacunarity"].Number(t.lacunarity, 1.01, 8);
    t.gain = j["gain"].Number(t.gain, 0.0, 1.0);
    t.contrast = j["contrast"].Number(t.contrast, 0, 100);
    t.seed = j["seed"].Uint64(scene_seed);
    t.detail = j["detail"].Number(t.detail, 0, 10);
    t.variation = j["variation"].Number(t.variation, 0, 1);
    t.mortar = j["mortar"].Number(t.mortar, 0, 0.5);
    t.tile_size = j["tile_size"].Vec2(t.tile_size);
    if (t.tile_size.minCoeff() <= 0) j["tile_size"].Fail("tile sizes must be > 0");
    t.band_direction = j["band_direction"].Vec3(t.band_direction);
    if (t.band_direction.norm() == 0) j["band_direction"].Fail("must not be zero");
    t.turbulence = j["turbulence"].Number(t.turbulence, 0, 100);
    const JsonValue uv = j["uv_scale"];
    if (uv.IsNumber()) {
      t.uv_scale = Eigen::Vector2d::Constant(uv.Number());
    } else {
      t.uv_scale = uv.Vec2(t.uv_scale);
    }
    const JsonValue colors = j["colors"];
    if (colors.Exists()) {
      for (size_t i = 0; i < colors.Size(); ++i) t.colors.push_back(colors.At(i).Color());
      if (t.colors.size() < 2) colors.Fail("expected at least 2 colours");
    } else if (t.type != TextureType::kImage) {
      colors.Fail("missing (the texture's colour palette: at least 2 colours)");
    }
    if (t.type == TextureType::kImage) {
      const std::string f = j["file"].String();
      t.image_path = Resolve(f);
      try {
        t.image = ReadBitmap(t.image_path, 3);
      } catch (const InputError& e) {
        j["file"].Fail(std::string("cannot read the texture image: ") + e.what());
      }
      input_files.push_back(t.image_path);
    } else if (j["file"].Exists()) {
      j["file"].Fail("only image textures have a file");
    }
    return t;
  }

  MaterialDesc ReadMaterialBody(const JsonValue& j, const std::string& name) {
    if (!j.IsObject()) j.Fail("expected a material object or the name of a material");
    MaterialDesc m;
    m.name = name;
    m.diffuse = j["diffuse"].Color(m.diffuse);
    if (j["texture"].Exists()) m.texture = ReadTexture(j["texture"]);
    const JsonValue spec = j["specular"];
    m.specular = spec.Color(m.specular);
    m.shininess = j["shininess"].Number(m.shininess, 1, 10000);
    return m;
  }

  MaterialDesc ReadMaterialRef(const JsonValue& j) {
    if (!j.Exists()) return MaterialDesc();
    if (j.IsString()) {
      const std::string name = j.String();
      auto it = materials.find(name);
      if (it == materials.end()) j.Fail("no material named \"" + name + "\" in \"materials\"");
      return it->second;
    }
    return ReadMaterialBody(j, "");
  }

  LightDesc ReadLight(const JsonValue& j) const {
    LightDesc l;
    const std::string type = j["type"].String();
    if (type == "ambient") {
      l.type = LightType::kAmbient;
    } else if (type == "directional") {
      l.type = LightType::kDirectional;
    } else if (type == "point") {
      l.type = LightType::kPoint;
    } else {
      j["type"].Fail("unknown light type \"" + type + "\" (ambient, directional or point)");
    }
    l.color = j["color"].Color(l.color);
    l.intensity = j["intensity"].Number(l.intensity, 0, 1e9);
    if (l.type == LightType::kDirectional) {
      l.direction = j["direction"].Vec3();
      if (l.direction.norm() == 0) j["direction"].Fail("must not be zero");
      l.direction.normalize();
      l.angle_deg = j["angle_deg"].Number(0, 0, 45);
    }
    if (l.type == LightType::kPoint) {
      l.position = j["position"].Vec3();
      l.radius = j["radius"].Number(0, 0, 1e6);
    }
    if (l.type != LightType::kAmbient) l.shadows = j["shadows"].Bool(true);
    return l;
  }

  Eigen::Affine3d ReadTransform(const JsonValue& j) const {
    Eigen::Affine3d t = Eigen::Affine3d::Identity();
    if (!j.Exists()) return t;
    const Eigen::Vector3d translate = j["translate"].Vec3(Eigen::Vector3d::Zero());
    const Eigen::Vector3d r = j["rotate_deg"].Vec3(Eigen::Vector3d::Zero()) * (kPi / 180.0);
    Eigen::Vector3d scale = Eigen::Vector3d::Ones();
    const JsonValue s = j["scale"];
    if (s.IsNumber()) {
      scale.setConstant(s.Number());
    } else if (s.Exists()) {
      scale = s.Vec3();
    }
    if (scale.minCoeff() <= 0) s.Fail("scale factors must be > 0");
    const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX()))
                                         .toRotationMatrix();
    t.translate(translate);
    t.rotate(rotation);
    t.scale(scale);
    return t;
  }

  std::vector<Eigen::Vector2d> ReadPolyline(const JsonValue& j, size_t min_points) const {
    if (!j.Exists()) j.Fail("missing (a list of [x, y] points)");
    std::vector<Eigen::Vector2d> pts;
    for (size_t i = 0; i < j.Size(); ++i) pts.push_back(j.At(i).Vec2());
    if (pts.size() < min_points)
      j.Fail("expected at least " + std::to_string(min_points) + " points");
    return pts;
  }

  TriangleMesh ReadShape(const JsonValue& j) {
    const std::string shape = j["shape"].String();
    // A few small numbers must not make a mesh of billions of triangles (a sphere of 100000 x
    // 100000 segments): every generated shape is limited.
    auto check_triangles = [](const JsonValue& v, int64_t a, int64_t b) {
      if (2 * a * b > kMaxShapeTriangles) {
        v.Fail(std::to_string(a) + " x " + std::to_string(b) + " segments make " +
               std::to_string(2 * a * b) + " triangles, over the limit of " +
               std::to_string(kMaxShapeTriangles) + " per shape");
      }
    };
    auto segments2 = [&](const JsonValue& v, int a, int b) {
      if (!v.Exists()) return Eigen::Vector2i(a, b);
      const Eigen::Vector2d s = v.Vec2();
      if (s.minCoeff() < 1 || s.maxCoeff() > 100000 || s != s.array().floor().matrix())
        v.Fail("expected two positive integers");
      check_triangles(v, static_cast<int64_t>(s.x()), static_cast<int64_t>(s.y()));
      return Eigen::Vector2i(static_cast<int>(s.x()), static_cast<int>(s.y()));
    };
    auto positive = [](const JsonValue& v) {
      const double x = v.Number();
      if (!(x > 0)) v.Fail("must be > 0");
      return x;
    };
    auto positive2 = [](const JsonValue& v) {
      const Eigen::Vector2d x = v.Vec2();
      if (!(x.minCoeff() > 0)) v.Fail("must be > 0");
      return x;
    };
    if (shape == "plane") {
      const Eigen::Vector2d size = positive2(j["size"]);
      const Eigen::Vector2i seg = segments2(j["segments"], 1, 1);
      return MakePlane(size.x(), size.y(), seg.x(), seg.y());
    }
    if (shape == "box") {
      const Eigen::Vector3d size = j["size"].Vec3();
      if (!(size.minCoeff() > 0)) j["size"].Fail("must be > 0");
      return MakeBox(size);
    }
    if (shape == "sphere") {
      const double radius = positive(j["radius"]);
      const int segments = j["segments"].Int(64, 3, 100000);
      const int rings = j["rings"].Int(std::max(2, segments / 2), 2, 100000);
      check_triangles(j["segments"].Exists() ? j["segments"] : j["rings"], segments, rings);
      return MakeSphere(radius, segments, rings);
    }
    if (shape == "torus") {
      const double major = positive(j["major_radius"]);
      const double minor = positive(j["minor_radius"]);
      if (minor >= major) j["minor_radius"].Fail("must be smaller than major_radius");
      const Eigen::Vector2i seg = segments2(j["segments"], 96, 48);
      if (seg.minCoeff() < 3) j["segments"].Fail("needs at least 3 segments each way");
      return MakeTorus(major, minor, seg.x(), seg.y());
    }
    if (shape == "heightfield") {
      HeightfieldParams h;
      const Eigen::Vector2d size = positive2(j["size"]);
      h.size_x = size.x();
      h.size_y = size.y();
      const Eigen::Vector2i res = segments2(j["resolution"], 128, 128);
      h.resolution_x = res.x();
      h.resolution_y = res.y();
      h.amplitude = j["amplitude"].Number(h.amplitude, 0, 1e6);
      h.frequency = j["frequency"].Number(h.frequency, 1e-6, 1e6);
      h.octaves = j["octaves"].Int(h.octaves, 1, 16);
      h.seed = j["seed"].Uint64(scene_seed);
      h.flat_radius = j["flat_radius"].Number(0.0, 0.0, 1e6);
      h.flat_blend = j["flat_blend"].Number(h.flat_blend, 0.0, 1e6);
      return MakeHeightfield(h);
    }
    if (shape == "extrusion") {
      std::vector<Eigen::Vector2d> outline = ReadPolyline(j["outline"], 3);
      const double height = positive(j["height"]);
      try {
        return MakeExtrusion(outline, height);
      } catch (const InternalError& e) {
        j["outline"].Fail(e.what());
      }
    }
    if (shape == "lathe") {
      const std::vector<Eigen::Vector2d> profile = ReadPolyline(j["profile"], 2);
      for (size_t i = 0; i < profile.size(); ++i)
        if (profile[i].x() < 0) j["profile"].At(i).Fail("the radius must be >= 0");
      const int segments = j["segments"].Int(64, 3, 100000);
      check_triangles(j["segments"], segments, static_cast<int64_t>(profile.size()));
      return MakeLathe(profile, segments);
    }
    if (shape == "mesh") {
      const std::string f = Resolve(j["file"].String());
      input_files.push_back(f);
      try {
        return LoadMeshFile(f);
      } catch (const InputError& e) {
        j["file"].Fail(std::string("cannot load the mesh: ") + e.what());
      }
    }
    j["shape"].Fail("unknown shape \"" + shape +
                    "\" (plane, box, sphere, torus, heightfield, extrusion, lathe or mesh)");
  }

  SceneObject ReadObject(const JsonValue& j, int index) {
    SceneObject o;
    o.name = j["name"].String("object" + std::to_string(index));
    o.mesh = ReadShape(j);
    if (j["crease_deg"].Exists()) ComputeCornerNormals(&o.mesh, j["crease_deg"].Number(0, 0, 180));
    const Eigen::Affine3d world_from_object = ReadTransform(j["transform"]);
    o.mesh.Transform(world_from_object);
    o.object_from_world = world_from_object.inverse();
    o.material = ReadMaterialRef(j["material"]);
    // Every object draws its own noise field, so that objects sharing a material (and a shape)
    // do not look identical.
    o.material.texture.seed =
        synth::Mix64(o.material.texture.seed ^ (0x9e3779b97f4a7c15ull * (index + 1)));
    o.mask = j["mask"].Bool(false);
    if (o.mesh.HasUvs() == false && (o.material.texture.type == TextureType::kImage ||
                                     o.material.texture.type == TextureType::kTiles))
      j["material"].Fail("this texture needs texture coordinates, which the mesh does not have");
    return o;
  }

  Rigid3d ReadPose(const JsonValue& j) const {
    if (j["qvec"].Exists() || j["tvec"].Exists()) {
      const std::vector<double> q = j["qvec"].Numbers();
      if (q.size() != 4) j["qvec"].Fail("expected 4 numbers (w, x, y, z)");
      const Eigen::Quaterniond rot(q[0], q[1], q[2], q[3]);
      if (rot.norm() < 1e-9) j["qvec"].Fail("must not be zero");
      for (const char* k : {"center", "look_at", "up", "roll_deg"})
        if (j[k].Exists()) j[k].Fail("give either qvec/tvec or center/look_at");
      return Rigid3d(rot.normalized(), j["tvec"].Vec3());
    }
    const Eigen::Vector3d center = j["center"].Vec3();
    const Eigen::Vector3d target = j["look_at"].Vec3();
    if ((target - center).norm() < 1e-9) j["look_at"].Fail("must differ from center");
    const Eigen::Vector3d up = j["up"].Vec3(Eigen::Vector3d::UnitZ());
    return synth::RollCamera(LookAt(center, target, up), j["roll_deg"].Number(0, -180, 180));
  }

  synth::PathViews ReadPath(const JsonValue& j, const std::vector<SceneObject>& objects,
                            int path_index, bool allow_stereo) const {
    const std::string type = j["type"].String();
    synth::PathViews views;
    if (type == "orbit" || type == "turntable") {
      synth::OrbitParams p;
      p.turntable = type == "turntable";
      p.num_views = j["num_views"].Required("number of views").Int(0, 1, 100000);
      p.center = j["center"].Vec3(p.center);
      p.look_at = j["look_at"].Vec3(p.center);
      p.radius = j["radius"].Required("orbit radius in metres").Number(0, 1e-6, 1e9);
      p.height = j["height"].Number(0.0);
      p.start_deg = j["start_deg"].Number(0.0);
      if (!p.turntable) p.arc_deg = j["arc_deg"].Number(360.0, 1e-6, 360.0);
      p.radius_variation = j["radius_variation"].Number(0.0, 0.0, 0.9);
      p.height_variation = j["height_variation"].Number(0.0);
      p.roll_deg = j["roll_deg"].Number(0.0, -90, 90);
      p.up = j["up"].Vec3(p.up);
      if (p.up.norm() == 0) j["up"].Fail("must not be zero");
      views = synth::OrbitPath(p);
    } else if (type == "walk") {
      synth::WalkParams p;
      const JsonValue w = j["waypoints"];
      if (!w.Exists()) w.Fail("missing (the route: [x, y] or [x, y, z] ground points)");
      for (size_t i = 0; i < w.Size(); ++i) {
        const std::vector<double> v = w.At(i).Numbers();
        if (v.size() != 2 && v.size() != 3) w.At(i).Fail("expected [x, y] or [x, y, z]");
        p.waypoints.emplace_back(v[0], v[1], v.size() == 3 ? v[2] : 0.0);
      }
      if (p.waypoints.size() < 3) w.Fail("expected at least 3 waypoints");
      p.num_views = j["num_views"].Required("number of views").Int(0, 2, 100000);
      p.eye_height = j["eye_height"].Number(p.eye_height);
      p.look_ahead = j["look_ahead"].Number(p.look_ahead, 1e-3, 1e6);
      p.look_down_deg = j["look_down_deg"].Number(p.look_down_deg, -80, 80);
      p.sway = j["sway"].Number(p.sway, 0, 10);
      views = synth::WalkPath(p);
    } else if (type == "random") {
      synth::RandomViewParams p;
      p.num_views = j["num_views"].Required("number of views").Int(0, 1, 100000);
      p.min = j["min"].Vec3();
      p.max = j["max"].Vec3();
      if (!(p.min.array() <= p.max.array()).all()) j["max"].Fail("must be >= min in every axis");
      p.look_at = j["look_at"].Vec3();
      p.look_at_jitter = j["look_at_jitter"].Number(0.0, 0.0, 1e6);
      p.roll_deg = j["roll_deg"].Number(0.0, 0.0, 180.0);
      p.seed = j["seed"].Uint64(synth::StreamKey(scene_seed, 0x7261ull, path_index));
      if (j["avoid_objects"].Bool(true)) {
        const double margin = j["margin"].Number(0.3, 0.0, 1e6);
        for (const SceneObject& o : objects) {
          Eigen::AlignedBox3d box = o.mesh.BoundingBox();
          // Large flat objects (ground planes, terrain) only block the space below them.
          box.min().array() -= margin;
          box.max().array() += margin;
          p.avoid.push_back(box);
        }
      }
      if (!synth::RandomViews(p, &views))
        j.Fail(
            "found no camera centre outside the objects' bounding boxes; widen min/max or "
            "set avoid_objects to false");
    } else if (type == "poses") {
      const JsonValue poses = j["poses"];
      if (!poses.Exists()) poses.Fail("missing (a list of poses)");
      for (size_t i = 0; i < poses.Size(); ++i) {
        views.cam_from_world.push_back(ReadPose(poses.At(i)));
        views.world_from_lights.emplace_back();
      }
      if (poses.Size() == 0) poses.Fail("expected at least one pose");
      views.ordered = j["ordered"].Bool(false);
      views.closed_loop = j["closed_loop"].Bool(false);
    } else if (type == "stereo") {
      if (!allow_stereo) j["type"].Fail("a stereo rig cannot be nested in another rig");
      j.Fail("internal: stereo handled by the caller");
    } else {
      j["type"].Fail("unknown path type \"" + type +
                     "\" (orbit, turntable, walk, stereo, random or poses)");
    }
    return views;
  }

  // A scene file naming a generator: its few fields, expanded into the generated scene.
  std::string ExpandGenerator(const nlohmann::json& root, synth::JsonContext* ctx) const {
    const JsonValue top(&root, "", ctx);
    const std::string generator = top["generator"].String();
    if (generator != "street")
      top["generator"].Fail("unknown generator \"" + generator + "\" (street)");
    StreetSceneOptions o;
    o.num_views = top["num_views"].Required("number of views").Int(0, 20, 100000);
    const std::string order = top["order"].String("sequential");
    if (order != "sequential" && order != "shuffled")
      top["order"].Fail("expected sequential or shuffled");
    o.shuffled = order == "shuffled";
    o.seed = top["seed"].Uint64(0);
    o.view_spacing = top["view_spacing"].Number(o.view_spacing, 0.1, 10.0);
    o.name = top["name"].String("");
    CheckAllFieldsUsed(root, *ctx);
    return StreetSceneJson(o);
  }

  SceneDescription Read(const nlohmann::json& root, synth::JsonContext* ctx) {
    const JsonValue top(&root, "", ctx);
    if (!root.is_object()) top.Fail("a scene file holds a JSON object");
    if (root.contains("generator")) {
      const nlohmann::json generated = synth::ParseJsonText(ExpandGenerator(root, ctx), file);
      synth::JsonContext generated_ctx;
      generated_ctx.file = file + " (generated)";
      return Read(generated, &generated_ctx);
    }
    SceneDescription scene;
    scene.source_path = file;
    scene.name = top["name"].String(fs::path(file).stem().string());
    if (scene.name.empty() || scene.name.find_first_of("/\\ ") != std::string::npos)
      top["name"].Fail("must be a non-empty name without spaces or slashes");
    scene.description = top["description"].String("");
    scene_seed = top["seed"].Uint64(0);
    scene.camera = ReadCamera(top["camera"]);
    scene.render = ReadRender(top["render"]);

    const JsonValue mats = top["materials"];
    if (mats.Exists()) {
      for (const std::string& name : mats.Keys())
        materials[name] = ReadMaterialBody(mats[name], name);
    }

    const JsonValue lights = top["lights"];
    if (lights.Exists()) {
      for (size_t i = 0; i < lights.Size(); ++i) scene.lights.push_back(ReadLight(lights.At(i)));
    } else {
      LightDesc ambient;
      ambient.type = LightType::kAmbient;
      ambient.intensity = 0.3;
      LightDesc sun;
      sun.direction = Eigen::Vector3d(-0.4, -0.3, -1.0).normalized();
      sun.intensity = 0.9;
      scene.lights = {ambient, sun};
    }

    const JsonValue objects = top["objects"];
    if (!objects.Exists()) objects.Fail("missing (the scene's objects)");
    for (size_t i = 0; i < objects.Size(); ++i)
      scene.objects.push_back(ReadObject(objects.At(i), static_cast<int>(i)));
    if (scene.objects.empty()) objects.Fail("expected at least one object");

    const JsonValue paths = top["paths"];
    if (!paths.Exists()) paths.Fail("missing (the camera paths)");
    if (paths.Size() == 0) paths.Fail("expected at least one camera path");
    int num_ordered = 0, num_closed = 0;
    for (size_t i = 0; i < paths.Size(); ++i) {
      const JsonValue p = paths.At(i);
      if (p["type"].String() == "stereo") {
        if (scene.camera.HasDistortion())
          p["type"].Fail("a rectified stereo rig needs a camera without distortion");
        const double baseline =
            p["baseline"].Required("metres between the cameras").Number(0, 1e-9, 1e9);
        const JsonValue rig = p["rig"];
        if (!rig.Exists()) rig.Fail("missing (the path of the left camera)");
        if (rig["type"].String() == "stereo") rig["type"].Fail("a stereo rig cannot be nested");
        const synth::PathViews left = ReadPath(rig, scene.objects, static_cast<int>(i), false);
        for (size_t k = 0; k < left.cam_from_world.size(); ++k) {
          const Rigid3d& l = left.cam_from_world[k];
          // Right camera: same orientation, centre moved by +baseline along the left x axis, so
          // in its frame every point is shifted by -baseline in x.
          const Rigid3d r(l.rotation, l.translation - Eigen::Vector3d(baseline, 0, 0));
          StereoPair pair;
          pair.left_view = static_cast<int>(scene.views.size());
          pair.right_view = pair.left_view + 1;
          pair.baseline = baseline;
          scene.stereo_pairs.push_back(pair);
          scene.views.push_back({"", l, left.world_from_lights[k]});
          scene.views.push_back({"", r, left.world_from_lights[k]});
        }
        continue;
      }
      const synth::PathViews v = ReadPath(p, scene.objects, static_cast<int>(i), true);
      num_ordered += v.ordered;
      num_closed += v.closed_loop;
      for (size_t k = 0; k < v.cam_from_world.size(); ++k)
        scene.views.push_back({"", v.cam_from_world[k], v.world_from_lights[k]});
    }
    scene.ordered_sequence = paths.Size() == 1 && num_ordered == 1;
    scene.closed_loop = paths.Size() == 1 && num_closed == 1;
    const int digits = scene.views.size() > 10000 ? 6 : 4;
    for (size_t i = 0; i < scene.views.size(); ++i) {
      std::string n = std::to_string(i);
      scene.views[i].name =
          std::string(std::max(0, digits - static_cast<int>(n.size())), '0') + n + ".png";
    }
    CheckAllFieldsUsed(root, *ctx);
    scene.input_files = {file};
    scene.input_files.insert(scene.input_files.end(), input_files.begin(), input_files.end());
    scene.Check();
    return scene;
  }
};

}  // namespace

size_t SceneDescription::NumTriangles() const {
  size_t n = 0;
  for (const SceneObject& o : objects) n += o.mesh.NumTriangles();
  return n;
}

bool SceneDescription::HasMasks() const {
  for (const SceneObject& o : objects)
    if (o.mask) return true;
  return false;
}

void SceneDescription::Check() const {
  auto fail = [&](const std::string& field, const std::string& msg) {
    throw InputError(source_path.empty() ? "scene " + name : source_path, 0, field, msg);
  };
  std::string why;
  if (camera.width <= 0 || camera.height <= 0) fail("camera", "image size must be positive");
  if (!camera.VerifyParams(&why)) fail("camera", why);
  if (views.empty()) fail("paths", "the scene has no views");
  if (objects.empty()) fail("objects", "the scene has no objects");
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].mesh.faces.empty())
      fail("objects[" + std::to_string(i) + "]", "the mesh has no triangles");
    objects[i].mesh.Validate();
  }
  if (render.samples_per_pixel < 1) fail("render.spp", "must be >= 1");
  for (const StereoPair& p : stereo_pairs) {
    if (p.left_view < 0 || p.right_view < 0 || p.left_view >= static_cast<int>(views.size()) ||
        p.right_view >= static_cast<int>(views.size()))
      fail("paths", "stereo pair refers to a missing view");
    if (camera.HasDistortion())
      fail("camera", "rectified stereo pairs need a camera without distortion");
    if (!(p.baseline > 0)) fail("paths", "stereo baseline must be > 0");
  }
}

SceneDescription ParseScene(const std::string& json_text, const std::string& source_path) {
  Loader loader;
  loader.file = source_path;
  loader.base_dir = fs::path(source_path).parent_path().string();
  const nlohmann::json root = synth::ParseJsonText(json_text, source_path);
  synth::JsonContext ctx;
  ctx.file = source_path;
  return loader.Read(root, &ctx);
}

SceneDescription LoadScene(const std::string& path) {
  return ParseScene(ReadFileToString(path), path);
}

}  // namespace mvr
