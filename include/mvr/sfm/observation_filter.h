// Removal of bad observations and points after bundle adjustment: observations whose reprojection
// error is too large or whose point lies behind the camera, and points whose rays are nearly
// parallel (their depth is not determined).
#pragma once

#include <vector>

#include "mvr/core/reconstruction.h"

namespace mvr {

struct ObservationFilterOptions {
  double max_reproj_error = 4.0;   // pixels
  double min_tri_angle_deg = 1.5;  // largest angle between two rays of a point, at least
  void Check() const;
};

struct ObservationFilterReport {
  size_t num_observations_removed = 0;  // large error or behind the camera
  size_t num_points_removed = 0;        // small triangulation angle, or left with < 2 observations
};

// Filters the given points (all points when point_ids is empty).
ObservationFilterReport FilterObservations(const ObservationFilterOptions& options,
                                           const std::vector<point3D_t>& point_ids,
                                           Reconstruction* reconstruction);

// Largest angle (degrees) between the rays of two registered observations of a point; stops
// early once `stop_at_deg` is reached.
double MaxTriangulationAngleDeg(const Reconstruction& reconstruction, const Point3D& point,
                                double stop_at_deg = 180.0);

}  // namespace mvr
