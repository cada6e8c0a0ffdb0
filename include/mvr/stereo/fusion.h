// Fusion of the depth maps of several stereo pairs of one scene into one coloured point cloud:
// back-projection, an optional check that other views agree with each point's depth, and a voxel
// grid that merges the points of overlapping pairs.
#pragma once

#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/rigid3.h"
#include "mvr/io/ply.h"
#include "mvr/stereo/rectification.h"

namespace mvr {

struct FusionView {
  const BitmapF* depth = nullptr;    // z-depth of the (rectified) left view, NaN invalid
  const BitmapU8* colour = nullptr;  // its image (RGB or grey), may be nullptr
  StereoCalibration calibration;     // focal, cx, cy of that view
  Rigid3d cam_from_world;            // its pose
};

struct FusionOptions {
  // Edge of the merging voxels in scene units; 0 = automatic: voxel_pixels times the size of a
  // pixel at the median depth.
  double voxel_size = 0;
  double voxel_pixels = 1.5;
  // A point is kept if at least this many other views see it at a consistent depth (relative
  // difference below depth_tolerance); views that cannot see it (outside, or no depth there) do
  // not count against it. 0 keeps every point.
  int min_consistent_views = 0;
  double depth_tolerance = 0.01;
  int stride = 1;  // use every stride-th pixel in x and y
  void Check() const;
};

struct FusionSummary {
  size_t num_input_points = 0;
  size_t num_consistent_points = 0;  // after the consistency check
  size_t num_output_points = 0;      // after voxel merging
  double voxel_size = 0;
};

PlyData FuseDepthMaps(const std::vector<FusionView>& views, const FusionOptions& options,
                      FusionSummary* summary = nullptr);

}  // namespace mvr
