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

#include "mvr/core/camera.h"
#include "mvr/core/rigid3.h"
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
  // width * height, kBackground / kObject / kUnknown; on a resampled canvas, object where the
  // object is possible (any part of the pixel), certain_labels where it is certain (all of it).
  std::vector<uint8_t> labels;
  std::vector<uint8_t> certain_labels;  // distorted cameras, while preparing
  // Integral image of the pixels that count as background ((width + 1) x (height + 1)); unknown
  // pixels count as background only when outside_image is kBackground. The emptiness test uses
  // it; the fullness test uses uncertain_integral (the same from certain_labels) when there is
  // one, so that the resampling never makes a cell look inside or outside when it is not.
  std::vector<uint32_t> background_integral;
  std::vector<uint32_t> uncertain_integral;
  // The signed distance lives on the "field image": the canvas for cameras without distortion;
  // for distorted cameras the original image, into which points are projected through the camera
  // model (exact, and free of the canvas resampling's conservative dilation).
  int field_width = 0, field_height = 0;
  std::vector<uint8_t> field_labels;  // distorted cameras only: the original mask's labels
  Camera camera;                      // distorted cameras only
  Rigid3d cam_from_world;             //
  // Signed distance in pixels from each field-image pixel centre to the silhouette outline (> 0
  // inside; unknown pixels are inside unless outside_image is kBackground), clamped to
  // +-max_distance_px; filled by ComputeSignedDistance.
  std::vector<float> signed_distance;
  size_t num_object_pixels = 0;
  // Bounding rectangle of the object pixels, in canvas pixel indices [x0, x1] x [y0, y1], and
  // whether the object touches the border of the known region (canvas edge or unknown pixels).
  int object_x0 = 0, object_x1 = -1, object_y0 = 0, object_y1 = -1;
  bool object_touches_border = false;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // camera centre in world coordinates

  // Background pixels in the inclusive pixel rectangle (clipped to the canvas by the caller).
  uint32_t BackgroundCount(int x0, int y0, int x1, int y1) const {
    return Count(background_integral, x0, y0, x1, y1);
  }
  // Pixels that are not certainly object in the rectangle.
  uint32_t UncertainCount(int x0, int y0, int x1, int y1) const {
    return uncertain_integral.empty() ? BackgroundCount(x0, y0, x1, y1)
                                      : Count(uncertain_integral, x0, y0, x1, y1);
  }
  uint32_t Count(const std::vector<uint32_t>& integral, int x0, int y0, int x1, int y1) const {
    const size_t W = width + 1;
    return integral[(y1 + 1) * W + (x1 + 1)] - integral[y0 * W + (x1 + 1)] -
           integral[(y1 + 1) * W + x0] + integral[y0 * W + x0];
  }
  // Bilinear interpolation of signed_distance at a field-image position (pixel centres at +0.5).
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
