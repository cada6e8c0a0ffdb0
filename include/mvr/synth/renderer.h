// The ray-cast renderer of the synthetic scenes and the writer of their ground truth.
//
// Rendering: an Embree BVH over all triangles; per pixel `samples_per_pixel` stratified, jittered
// samples, each turned into a ray through the camera model exactly (CamFromImg, so the images
// carry the model's lens distortion); Blinn-Phong shading with shadow rays towards every light;
// box filter in linear light, exposure, vignetting, gamma, seeded sensor noise, 8-bit rounding.
// Every random number is a hash of (seed, view, pixel, sample), so the output does not depend on
// the thread schedule: the same scene and seed give byte-identical files on the same build.
//
// Output of RenderScene (DIR = out_dir):
//   DIR/images/NAME.png            RGB images
//   DIR/masks/NAME.png             255 where the pixel centre's ray meets a masked object (its true
//                                  silhouette, also where another object is in front), else 0;
//                                  only for scenes with masked objects
//   DIR/gt/cameras.txt, images.txt, points3D.txt   COLMAP text model: the true camera and poses;
//                                  3-D points sampled on visible surfaces with their exact
//                                  projections in every image that sees them
//   DIR/gt/depth/STEM.pfm          z-depth (camera frame) along the pixel centre's ray, +inf = none
//   DIR/gt/mesh.ply                all triangles, world coordinates
//   DIR/gt/object_mesh.ply         only the masked objects (watertight when their meshes are)
//   DIR/stereo_pairs.txt           "LEFT_NAME RIGHT_NAME BASELINE" per rectified pair
//   DIR/gt/disparity/STEM.pfm      true disparity of each left image: left x = right x + d,
//                                  d = fx * baseline / depth; +inf where there is no surface
//   DIR/gt/nonocc/STEM.png         255 where the left pixel's surface point is visible in the right
//                                  image (not occluded, inside it), else 0
//   DIR/manifest.json              what the scene provides (see datasets-synthetic/README.md)
//   DIR/.mvrecon-render-files      the files above that this render wrote, one a line
// Everything is written into a temporary folder beside DIR and moved into place file by file at
// the end: files of DIR that no render wrote (a user's) are left alone; the files of an earlier
// render that this one does not write again are removed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "mvr/core/bitmap.h"
#include "mvr/synth/scene.h"

namespace mvr {

// Bumped whenever the renderer's output changes for the same scene and seed (cache keys).
constexpr int kRendererVersion = 1;

struct RenderOptions {
  uint64_t seed = 0;             // sample jitter, sensor noise, ground-truth point sampling
  int samples_per_pixel = 0;     // 0: the scene's render.spp
  int gt_points_per_image = -1;  // -1: the scene's render.gt_points_per_image
  int num_threads = -1;          // -1: all hardware threads
  bool show_progress = true;
  void Check() const;
};

struct RenderReport {
  std::string scene;
  std::string out_dir;
  int num_images = 0;
  int width = 0, height = 0;
  int samples_per_pixel = 0;
  size_t num_triangles = 0;
  size_t num_points3D = 0;
  size_t num_observations = 0;
  double bvh_seconds = 0.0;           // building the acceleration structure
  double render_seconds = 0.0;        // images, depth, masks (all views)
  double ground_truth_seconds = 0.0;  // points, tracks, disparities
  double write_seconds = 0.0;         // encoding and writing files
  double total_seconds = 0.0;
  double SecondsPerImage() const { return num_images > 0 ? render_seconds / num_images : 0.0; }
  std::string ToJson() const;
};

// One rendered view: the image and its per-pixel ground truth.
struct RenderedView {
  BitmapU8 image;  // RGB
  BitmapF depth;   // z-depth, +inf where no surface
  BitmapU8 mask;   // 255 = masked object (empty when the scene has no masked objects)
};

// Builds the BVH once and renders any number of views of one scene.
class SceneRenderer {
 public:
  explicit SceneRenderer(const SceneDescription& scene);  // keeps a reference: scene must outlive
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // Renders view `view_index` of the scene (its pose and light frame).
  RenderedView RenderView(int view_index, const RenderOptions& options) const;
  // Renders an arbitrary pose (lights static); `view_index` only seeds the random numbers.
  RenderedView Render(const Rigid3d& cam_from_world, const Rigid3d& world_from_lights,
                      int view_index, const RenderOptions& options) const;
  double bvh_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Renders every view of the scene with its ground truth into out_dir (replacing an earlier
// render there, not other files).
RenderReport RenderScene(const SceneDescription& scene, const RenderOptions& options,
                         const std::string& out_dir);

// The folder cache_root/<scene name>-<16 hex digits> holding the render of the scene file with this
// seed (default options), rendering it first unless it exists. The hash covers the bytes of the
// scene file and of every file it references, the seed and kRendererVersion. Safe when several
// processes race: each renders into its own temporary folder and the first rename wins; the losers
// discard theirs and use the winner's.
std::string EnsureSceneRendered(const std::string& scene_file, uint64_t seed,
                                const std::string& cache_root);

// The scene file for a name or path: an existing file is returned as it is; a bare name such as
// "smoke" is looked up as datasets-synthetic/NAME.json in the current folder and then beside and
// above the running executable (build/bin/mvrecon -> the source tree). Throws InputError listing
// the places tried.
std::string ResolveSceneFile(const std::string& name_or_path);

}  // namespace mvr
