// Camera paths of the synthetic scenes: orbits, turntables, walks, random views (internal).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/core/rigid3.h"

namespace mvr::synth {

struct PathViews {
  std::vector<Rigid3d> cam_from_world;
  std::vector<Rigid3d> world_from_lights;  // one per view
  bool closed_loop = false;
  bool ordered = false;
};

// Camera i at center + (r cos phi_i, r sin phi_i, height), looking at look_at. A full circle
// (arc_deg = 360) spaces the views evenly without repeating the first; an arc ends on its last
// angle. Radius and height may vary sinusoidally (3 and 2 cycles per turn) for less regular
// baselines. A turntable keeps the lights fixed relative to the camera (the object turns).
struct OrbitParams {
  int num_views = 36;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d look_at = Eigen::Vector3d::Zero();
  double radius = 5.0;
  double height = 2.0;
  double start_deg = 0.0;
  double arc_deg = 360.0;
  double radius_variation = 0.0;  // relative amplitude
  double height_variation = 0.0;  // metres
  double roll_deg = 0.0;          // amplitude of a sinusoidal roll (5 cycles per turn)
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  bool turntable = false;
};
PathViews OrbitPath(const OrbitParams& p);

// Walking along a closed route through waypoints (a closed Catmull-Rom spline on the ground),
// views evenly spaced by arc length, each looking `look_ahead` metres further along the route and
// tilted down by look_down_deg.
struct WalkParams {
  std::vector<Eigen::Vector3d> waypoints;  // ground points (z = ground height)
  int num_views = 60;
  double eye_height = 1.6;
  double look_ahead = 4.0;
  double look_down_deg = 5.0;
  double sway = 0.0;  // metres of sideways/vertical sway (walking), sinusoidal
};
PathViews WalkPath(const WalkParams& p);

// Centres uniform in a box (outside the `avoid` boxes), looking at look_at plus a uniform jitter.
struct RandomViewParams {
  int num_views = 20;
  Eigen::Vector3d min = Eigen::Vector3d(-5, -5, 1), max = Eigen::Vector3d(5, 5, 3);
  Eigen::Vector3d look_at = Eigen::Vector3d::Zero();
  double look_at_jitter = 0.0;
  double roll_deg = 0.0;  // uniform in +-roll_deg
  uint64_t seed = 0;
  std::vector<Eigen::AlignedBox3d> avoid;
};
// Returns false if no free centre was found for some view (the boxes fill the volume).
bool RandomViews(const RandomViewParams& p, PathViews* views);

// Rolls a camera about its optical axis by angle_deg.
Rigid3d RollCamera(const Rigid3d& cam_from_world, double angle_deg);

}  // namespace mvr::synth
