// Internal to the hull module: a view prepared for carving. Its silhouette lives on a pinhole
// "canvas" (the image itself for cameras without distortion, an undistorted resampling otherwise),
// so that a world point projects with one 3x4 matrix and a convex cell projects inside the
// bounding box of its projected corners.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/hull/visual_hull.h"

namespace mvr::hull_internal {

// Canvas pixel labels.
constexpr uint8_t kBackground = 0;
constexpr uint8_t kObject = 1;
constexpr uint8_t kUnknown = 2;  // the canvas pixel maps outside the original image

struct CarvingView {
  std::string name;
  int width = 0;   // canvas size in pixels
  int height = 0;  //
  // Homogeneous canvas pixel from world point: (x*w, y*w, w) = P * (X, Y, Z, 1), row-major; w is
  // the depth along the optical axis.
  double P[12];
  double focal = 1;  // mean focal length of the canvas, pixels
  bool has_distortion = false;
  OutsideImage outside_image = OutsideImage::kUnknown;
  std::vector<uint8_t> labels;  // width * height, kBackground / kObject / kUnknown
  // Integral image of the pixels that count as background ((width + 1) x (height + 1)); unknown
  // pixels count as background only when outside_image is kBackground.
  std::vector<uint32_t> background_integral;
  // Signed distance in canvas pixels from each pixel centre to the silhouette outline (> 0 inside;
  // unknown pixels are inside unless outside_image is kBackground), clamped to +-max_distance_px;
  // filled by ComputeSignedDistance.
  std::vector<float> signed_distance;
  size_t num_object_pixels = 0;
  // Bounding rectangle of the object pixels, in canvas pixel indices [x0, x1] x [y0, y1], and
  // whether the object touches the border of the known region (canvas edge or unknown pixels).
  int object_x0 = 0, object_x1 = -1, object_y0 = 0, object_y1 = -1;
  bool object_touches_border = false;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // camera centre in world coordinates

  // Background pixels in the inclusive pixel rectangle (clipped to the canvas by the caller).
  uint32_t BackgroundCount(int x0, int y0, int x1, int y1) const {
    const size_t W = width + 1;
    return background_integral[(y1 + 1) * W + (x1 + 1)] - background_integral[y0 * W + (x1 + 1)] -
           background_integral[(y1 + 1) * W + x0] + background_integral[y0 * W + x0];
  }
  // Bilinear interpolation of signed_distance at a canvas position (pixel centres at +0.5).
  float SignedDistanceAt(double x, double y) const;
};

// Prepares a view (throws InternalError if the silhouette size differs from the camera's), without
// its signed distance.
CarvingView PrepareCarvingView(const HullView& view, OutsideImage outside_image);
// Fills v->signed_distance, exact up to max_distance_px and clamped there (the distance transform
// runs only on the rectangle where it can be smaller).
void ComputeSignedDistance(double max_distance_px, CarvingView* v);

// The box of the intersection of the prepared views' silhouette frusta (see visual_hull.h).
bool SilhouetteBoundingBox(const std::vector<CarvingView>& views, Eigen::AlignedBox3d* box,
                           bool* bounded);

}  // namespace mvr::hull_internal
