// Rendering of one view: rays through the camera model, Blinn-Phong shading with shadow rays,
// supersampling, the image formation (exposure, vignetting, gamma, sensor noise) and the per-pixel
// ground truth (depth, mask). Internal to synth.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/synth/renderer.h"
#include "synth/ray_scene.h"
#include "synth/texture.h"

namespace mvr::synth {

class ViewRenderer {
 public:
  ViewRenderer(const SceneDescription& scene, const RayScene& rays);

  RenderedView Render(const Rigid3d& cam_from_world, const Rigid3d& world_from_lights,
                      int view_index, uint64_t seed, int samples_per_pixel, int num_threads) const;

  // Normalised image coordinates (z = 1 plane, distortion removed) of the centre of pixel (x, y).
  const Eigen::Vector2d& PixelCentreRay(int x, int y) const {
    return centre_rays_[static_cast<size_t>(y) * scene_.camera.width + x];
  }
  // Largest normalised radius inside the image (the corners), for projections: points further
  // out cannot be in the image (and the distortion polynomial may fold back beyond).
  double max_normalized_radius() const { return max_radius_; }

 private:
  const SceneDescription& scene_;
  const RayScene& rays_;
  std::vector<CompiledMaterial> materials_;  // one per object
  std::vector<Eigen::Matrix<float, 3, 4>> object_from_world_;
  std::vector<float> local_scale_;  // object units per metre
  std::vector<Eigen::Vector2d> centre_rays_;
  double max_radius_ = 0.0;
};

}  // namespace mvr::synth
