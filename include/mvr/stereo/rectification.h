// Rectification of a calibrated image pair and the calibration of a rectified pair.
//
// Both rectified cameras share one rotation (x along the baseline from the left to the right
// camera centre, z the mean viewing direction made orthogonal to x), one focal length and one
// principal row, so that corresponding points share a row and left pixel x matches right pixel
// x - d. Each keeps its own principal column (cx_right - cx_left = doffs), so that both images stay
// centred on what their camera saw. The warp undistorts as well (any camera model of
// camera_models.h) and is applied with OpenCV's remap (bilinear).
//
// Pixel convention: COLMAP's everywhere (upper-left pixel centre at (0.5, 0.5)).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/bitmap.h"
#include "mvr/core/camera.h"
#include "mvr/core/rigid3.h"

namespace mvr {

// The geometry of a rectified pair, enough for depth and points: depth = focal * baseline /
// (d + doffs), and the left pixel (x, y) at depth z is the point ((x - cx) z / f, (y - cy) z / f,
// z) of the left camera.
struct StereoCalibration {
  double focal = 0;  // pixels, both views
  double cx = 0;     // principal point of the left view (COLMAP convention)
  double cy = 0;
  double baseline = 0;  // distance between the camera centres, scene units
  double doffs = 0;     // cx_right - cx_left, pixels
  bool Valid() const { return focal > 0 && baseline > 0; }
};

// Reads a calibration: Middlebury's calib.txt ("cam0=[f 0 cx; 0 f cy; 0 0 1]", "cam1=[...]",
// "doffs=", "baseline=", optionally "ndisp=") or the same fields as "key value" / "key=value"
// lines (focal, cx, cy, baseline, doffs). Missing cx / cy stay NaN (the caller puts them at the
// image centre). Throws InputError naming the file, line and field. *ndisp is set when given.
StereoCalibration ReadStereoCalibration(const std::string& path, int* ndisp = nullptr);

struct RectificationOptions {
  double scale = 1.0;  // size (and focal length) of the rectified images relative to image 1
  void Check() const;
};

struct RectifiedStereoPair {
  bool success = false;
  std::string message;   // why it failed
  bool swapped = false;  // image 2 became the left view (it was to the left of image 1)
  BitmapU8 left, right;  // rectified images, the channels of the inputs
  // The rectified cameras (PINHOLE, COLMAP convention) and their poses.
  Camera left_camera, right_camera;
  Rigid3d left_from_world, right_from_world;
  StereoCalibration calibration;
  // Rotations from the original cameras (left = the one that became the left view) to the
  // rectified ones, and the original cameras themselves.
  Eigen::Matrix3d left_rect_from_cam = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d right_rect_from_cam = Eigen::Matrix3d::Identity();
  Camera left_original, right_original;

  // Pixel of the rectified left (view 0) or right (view 1) image of a pixel of the original image
  // that became that view; false if the ray points behind the rectified camera.
  bool RectifiedFromOriginal(int view, const Eigen::Vector2d& pixel, Eigen::Vector2d* out) const;
};

// Rectifies images 1 and 2 of cameras 1 and 2 (poses cam_from_world). The images may be empty (only
// the geometry is computed). Returns success = false (with a message) for a pair that cannot be
// rectified: coincident centres, or a view pointing away from the common viewing direction.
RectifiedStereoPair RectifyStereoPair(const Camera& camera1, const Rigid3d& cam1_from_world,
                                      const BitmapU8& image1, const Camera& camera2,
                                      const Rigid3d& cam2_from_world, const BitmapU8& image2,
                                      const RectificationOptions& options = {});

// The calibration of a pair that is already rectified: cameras of the same focal length and row,
// the right one at +x of the left one. baseline <= 0 takes the distance of the camera centres.
StereoCalibration CalibrationOfRectifiedPair(const Camera& left, const Rigid3d& left_from_world,
                                             const Camera& right, const Rigid3d& right_from_world,
                                             double baseline = 0);

struct DisparityRangeOptions {
  double quantile = 0.005;       // ignore this share of the points at either end (outliers)
  double margin_fraction = 0.1;  // widen by this share of the range...
  int margin_pixels = 8;         // ...but at least by this many pixels on either side
  int min_points = 10;           // fewer usable points: no range
  void Check() const;
};

struct DisparityRange {
  bool valid = false;
  int min_disparity = 0;
  int num_disparities = 0;  // disparities min_disparity .. min_disparity + num_disparities - 1
  size_t num_points = 0;    // points in front of both cameras and inside both images
  double min_seen = 0, max_seen = 0;  // after dropping the quantiles, before the margin
};

// The disparities the scene needs: x_left - x_right of the points (world frame) seen by both
// rectified cameras, robustly bounded and widened by the margin.
DisparityRange DisparityRangeFromPoints(const std::vector<Eigen::Vector3d>& points_in_world,
                                        const Camera& left, const Rigid3d& left_from_world,
                                        const Camera& right, const Rigid3d& right_from_world,
                                        const DisparityRangeOptions& options = {});

}  // namespace mvr
