// A synthetic scene, resolved: triangle meshes in world coordinates with their materials, lights,
// one camera (COLMAP model) and the list of views with their true poses. LoadScene() reads the
// JSON scene files of datasets-synthetic/ (documented field by field in
// datasets-synthetic/README.md); tests may also build a SceneDescription in code.
//
// World frame: metres, z up. Camera frame (COLMAP): x right, y down, z forward.
// Colours are linear RGB in [0, 1] (the renderer applies exposure and gamma at the end).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/bitmap.h"
#include "mvr/core/camera.h"
#include "mvr/core/rigid3.h"
#include "mvr/synth/mesh.h"

namespace mvr {

enum class TextureType {
  kNone,        // plain diffuse colour
  kFbm,         // fractional Brownian motion of gradient noise, mapped through a colour palette
  kTurbulence,  // fBm of |noise| (veins, clouds)
  kMarble,      // sine bands distorted by turbulence
  kChecker,     // solid 3-D checkerboard (repetitive)
  kTiles,       // rectangular tiles with mortar joints in texture coordinates (repetitive)
  kImage,       // image file sampled with the mesh's texture coordinates (bilinear, repeating)
};

struct TextureDesc {
  TextureType type = TextureType::kNone;
  // Procedural textures are solid (evaluated at the object-local 3-D position of the surface
  // point) except kTiles and kImage, which use the texture coordinates.
  double scale = 1.0;  // frequency of the first octave / of the pattern, cycles per metre (or uv)
  int octaves = 8;     // noise octaves
  double lacunarity = 2.0;  // frequency ratio between octaves
  double gain = 0.5;        // amplitude ratio between octaves
  double contrast = 1.0;    // spread of the noise over the palette
  std::vector<Eigen::Vector3d>
      colors;              // palette (>= 2 colours; 2 for checker, tiles: tile, mortar)
  uint64_t seed = 0;       // noise seed (part of the scene, not of the render)
  double detail = 0.0;     // checker/tiles/image: amplitude of multiplicative fBm detail (0 = none)
  double variation = 0.0;  // tiles: random brightness change per tile (0 = identical tiles)
  double mortar = 0.05;    // tiles: joint width as a fraction of the tile size
  Eigen::Vector2d tile_size{1.0, 0.5};  // tiles: size in texture units
  // Marble: direction of the bands (object coordinates) and turbulence strength.
  Eigen::Vector3d band_direction{1.0, 0.0, 0.0};
  double turbulence = 4.0;
  BitmapU8 image;                      // kImage: RGB texels (sRGB encoded; decoded on sampling)
  std::string image_path;              // kImage: where it was read from
  Eigen::Vector2d uv_scale{1.0, 1.0};  // kTiles, kImage: texture coordinates are multiplied by this
};

// Blinn-Phong: diffuse albedo (colour or texture) plus a white-ish specular lobe.
struct MaterialDesc {
  std::string name;
  Eigen::Vector3d diffuse{0.6, 0.6, 0.6};  // albedo when there is no texture
  TextureDesc texture;
  Eigen::Vector3d specular{0.0, 0.0, 0.0};  // specular reflectance
  double shininess = 32.0;                  // Blinn-Phong exponent
};

enum class LightType { kAmbient, kDirectional, kPoint };

struct LightDesc {
  LightType type = LightType::kDirectional;
  Eigen::Vector3d color{1.0, 1.0, 1.0};
  double intensity = 1.0;  // ambient/directional: irradiance factor; point: irradiance at 1 m
  Eigen::Vector3d direction{0.0, 0.0, -1.0};  // directional: the direction the light travels
  Eigen::Vector3d position{0.0, 0.0, 5.0};    // point
  double radius = 0.0;                        // point: radius of the emitter (> 0: soft shadows)
  double angle_deg = 0.0;  // directional: angular diameter of the source (> 0: soft shadows)
  bool shadows = true;     // directional/point: cast shadow rays
};

struct SceneObject {
  std::string name;
  TriangleMesh mesh;  // world coordinates
  // Local (object) coordinates of a world point, for solid textures: local = object_from_world * x.
  Eigen::Affine3d object_from_world = Eigen::Affine3d::Identity();
  MaterialDesc material;
  bool mask = false;  // part of the object masks (and of gt/object_mesh.ply)
};

struct SceneView {
  std::string name;  // image file name, e.g. "0000.png"
  Rigid3d cam_from_world;
  // The lights of the scene are given in a frame that moves with the view (identity for static
  // lights; a turntable rotates the lights with the camera around the object).
  Rigid3d world_from_lights;
};

struct StereoPair {
  int left_view = -1;   // index into SceneDescription::views
  int right_view = -1;  // same rotation, centre moved by baseline along the left camera's +x
  double baseline = 0.0;
};

struct RenderSettings {
  int samples_per_pixel = 4;  // stratified, jittered supersampling (box filter)
  bool jitter = true;         // jitter the samples inside their strata (seeded)
  Eigen::Vector3d background_top{0.55, 0.65, 0.80};     // colour of rays going up (+z)...
  Eigen::Vector3d background_bottom{0.55, 0.65, 0.80};  // ... and down (blend in between)
  double exposure = 1.0;                                // linear gain before the gamma curve
  double gamma = 2.2;             // output encoding: value = (exposure * linear)^(1 / gamma)
  double read_noise = 0.0;        // sensor noise: std. dev. in 8-bit units, constant...
  double shot_noise = 0.0;        // ... plus this times sqrt(linear intensity) (photon noise)
  double vignetting = 0.0;        // brightness falls to (1 - vignetting) at the image corners
  double exposure_jitter = 0.0;   // per-image random gain change, relative std. dev. (seeded)
  int gt_points_per_image = 400;  // surface points sampled per image for gt/points3D.txt
};

struct SceneDescription {
  std::string name;
  std::string description;
  std::string source_path;  // the scene file ("" for scenes built in code)
  // The scene file and every file it references (meshes, textures): the inputs of a render,
  // hashed by EnsureSceneRendered().
  std::vector<std::string> input_files;
  Camera camera;  // camera_id 1, shared by all views
  std::vector<SceneObject> objects;
  std::vector<LightDesc> lights;
  std::vector<SceneView> views;
  std::vector<StereoPair> stereo_pairs;
  bool closed_loop = false;       // the last view is next to the first (orbits, walks)
  bool ordered_sequence = false;  // consecutive views are neighbours (orbits, walks)
  RenderSettings render;

  size_t NumTriangles() const;
  bool HasMasks() const;  // some object has mask = true
  // Throws InputError (naming source_path) if the description cannot be rendered: no views,
  // bad camera, empty meshes, stereo pairs with a distorted camera, ...
  void Check() const;
};

// Reads a JSON scene file (datasets-synthetic/README.md). Throws InputError naming the file and the
// JSON field path of the first problem, e.g. "objects[2].material.shininess: expected a number".
// Relative paths inside (meshes, textures) are relative to the scene file's folder.
SceneDescription LoadScene(const std::string& path);
// The same from JSON text; source_path is used in messages and to resolve relative paths.
SceneDescription ParseScene(const std::string& json_text, const std::string& source_path);

// cam_from_world of a camera at `center` looking at `target`, with image "up" (-y) as close to
// `up` as possible (COLMAP frame: x right, y down, z forward).
Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

}  // namespace mvr
