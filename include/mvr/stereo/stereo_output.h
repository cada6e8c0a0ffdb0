// What a stereo pair produces: depth from disparity, colour-mapped pictures of both, a coloured
// point cloud, and the files of one pair's output folder.
#pragma once

#include <string>

#include "mvr/core/bitmap.h"
#include "mvr/core/rigid3.h"
#include "mvr/io/ply.h"
#include "mvr/stereo/rectification.h"

namespace mvr {

// z-depth of the left view: focal * baseline / (d + doffs); NaN where the disparity is invalid or
// d + doffs <= 0 (a point at or behind infinity).
BitmapF DepthFromDisparity(const BitmapF& disparity, const StereoCalibration& calibration);

// The [lo, hi] of the finite values between the given quantiles (lo = hi = 0 if there are none).
void FiniteRange(const BitmapF& map, double quantile, double* lo, double* hi);

// An RGB picture of a one-channel map: values from lo to hi through the "turbo" colour map
// (blue - green - yellow - red), invalid (non-finite) pixels black. With inverse, 1/value is
// mapped (near = red for depth).
BitmapU8 ColorizeMap(const BitmapF& map, double lo, double hi, bool inverse = false);

// The points of the left view's valid depths, in world coordinates (left_from_world is the pose of
// the left camera the depth belongs to), coloured from `colour` (RGB or grey of the same size, may
// be empty: white). Every `stride`-th pixel in x and y.
PlyData PointCloudFromDepth(const BitmapF& depth, const BitmapU8& colour,
                            const StereoCalibration& calibration, const Rigid3d& left_from_world,
                            int stride = 1);

}  // namespace mvr
