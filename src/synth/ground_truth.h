// Ground truth beside the images: the true sparse model (cameras, poses, surface points with
// their exact observations), disparities and occlusion masks of stereo pairs (internal).
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/reconstruction.h"
#include "synth/ray_scene.h"
#include "synth/view_renderer.h"

namespace mvr::synth {

// Pixel of world point p (with unit surface normal n) in view j if the view sees it: in front of
// the camera, inside the image, on the side of the surface facing the camera and not occluded.
bool ObservePoint(const SceneDescription& scene, const RayScene& rays, const ViewRenderer& renderer,
                  const Eigen::Vector3d& p, const Eigen::Vector3d& n, int view,
                  Eigen::Vector2d* pixel);

// Samples about points_per_image surface points seen by each image (stratified over the image,
// seeded), keeps those seen by at least two images, with their full tracks. Colours come from
// the rendered images (RGB).
Reconstruction BuildGroundTruthModel(const SceneDescription& scene, const RayScene& rays,
                                     const ViewRenderer& renderer,
                                     const std::vector<BitmapU8>& images, int points_per_image,
                                     uint64_t seed, int num_threads);

// d = fx * baseline / depth (+inf where the depth is +inf).
BitmapF DisparityFromDepth(const BitmapF& depth, double fx, double baseline);

// 255 where the surface point of the left pixel (pixel-centre ray, depth) is visible in the right
// view (inside the image, not occluded), 0 elsewhere.
BitmapU8 NonOccludedMask(const SceneDescription& scene, const RayScene& rays,
                         const ViewRenderer& renderer, const StereoPair& pair,
                         const BitmapF& left_depth, int num_threads);

}  // namespace mvr::synth
