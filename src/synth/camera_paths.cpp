#include "synth/camera_paths.h"

#include <algorithm>
#include <cmath>

#include "mvr/core/error.h"
#include "mvr/core/random.h"
#include "mvr/synth/scene.h"

namespace mvr {

Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up) {
  const Eigen::Vector3d forward = (target - center).normalized();
  Eigen::Vector3d right = forward.cross(up);
  if (right.squaredNorm() < 1e-12) {
    // Looking along `up`: any right vector perpendicular to forward will do.
    right = forward.cross(std::abs(forward.x()) < 0.9 ? Eigen::Vector3d::UnitX()
                                                      : Eigen::Vector3d::UnitY());
  }
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam.col(0) = right;
  world_from_cam.col(1) = down;
  world_from_cam.col(2) = forward;
  const Eigen::Quaterniond cam_from_world_rotation(world_from_cam.transpose());
  return Rigid3d(cam_from_world_rotation.normalized(), -(world_from_cam.transpose() * center));
}

namespace synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

Eigen::Vector3d CatmullRom(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& p3, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3);
}

}  // namespace

Rigid3d RollCamera(const Rigid3d& cam_from_world, double angle_deg) {
  const Eigen::Quaterniond roll(Eigen::AngleAxisd(angle_deg * kDegToRad, Eigen::Vector3d::UnitZ()));
  return Rigid3d(roll, Eigen::Vector3d::Zero()) * cam_from_world;
}

PathViews OrbitPath(const OrbitParams& p) {
  MVR_CHECK(p.num_views >= 1);
  PathViews out;
  const bool full = std::abs(p.arc_deg - 360.0) < 1e-9 || p.turntable;
  const double arc = p.turntable ? 360.0 : p.arc_deg;
  out.closed_loop = full;
  out.ordered = true;
  const Eigen::Vector3d up = p.up.normalized();
  // Orbit plane: two axes perpendicular to `up`.
  Eigen::Vector3d ax = Eigen::Vector3d::UnitX() - up * up.x();
  if (ax.squaredNorm() < 1e-6) ax = Eigen::Vector3d::UnitY() - up * up.y();
  ax.normalize();
  const Eigen::Vector3d ay = up.cross(ax);
  for (int i = 0; i < p.num_views; ++i) {
    const double frac = full ? static_cast<double>(i) / p.num_views
                             : (p.num_views > 1 ? static_cast<double>(i) / (p.num_views - 1) : 0);
    const double phi = (p.start_deg + arc * frac) * kDegToRad;
    const double turn = 2.0 * kPi * frac * arc / 360.0;  // phase of the variations
    const double r = p.radius * (1.0 + p.radius_variation * std::sin(3.0 * turn));
    const double h = p.height + p.height_variation * std::sin(2.0 * turn + 0.5);
    const Eigen::Vector3d center =
        p.center + r * (std::cos(phi) * ax + std::sin(phi) * ay) + h * up;
    Rigid3d cam = LookAt(center, p.look_at, up);
    if (p.roll_deg != 0.0) cam = RollCamera(cam, p.roll_deg * std::sin(5.0 * turn));
    out.cam_from_world.push_back(cam);
    Rigid3d world_from_lights;
    if (p.turntable) {
      // The lights turn with the camera around the axis through `center`.
      const double phi0 = p.start_deg * kDegToRad;
      const Eigen::Quaterniond rot(Eigen::AngleAxisd(phi - phi0, up));
      world_from_lights = Rigid3d(rot, p.center - rot * p.center);
    }
    out.world_from_lights.push_back(world_from_lights);
  }
  return out;
}

PathViews WalkPath(const WalkParams& p) {
  MVR_CHECK(p.waypoints.size() >= 3 && p.num_views >= 2);
  const int n = static_cast<int>(p.waypoints.size());
  // Dense samples of the closed spline and their cumulative arc length.
  const int per_segment = 200;
  std::vector<Eigen::Vector3d> pts;
  std::vector<double> arc{0.0};
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& p0 = p.waypoints[(i + n - 1) % n];
    const Eigen::Vector3d& p1 = p.waypoints[i];
    const Eigen::Vector3d& p2 = p.waypoints[(i + 1) % n];
    const Eigen::Vector3d& p3 = p.waypoints[(i + 2) % n];
    for (int k = 0; k < per_segment; ++k)
      pts.push_back(CatmullRom(p0, p1, p2, p3, k / double(per_segment)));
  }
  pts.push_back(pts.front());
  for (size_t i = 1; i < pts.size(); ++i) arc.push_back(arc.back() + (pts[i] - pts[i - 1]).norm());
  const double length = arc.back();
  auto at = [&](double s) {
    s = std::fmod(s, length);
    if (s < 0) s += length;
    const size_t i = std::upper_bound(arc.begin(), arc.end(), s) - arc.begin();
    const size_t j = std::min(i, arc.size() - 1);
    const size_t k = j - 1;
    const double seg = arc[j] - arc[k];
    const double t = seg > 0 ? (s - arc[k]) / seg : 0.0;
    return Eigen::Vector3d(pts[k] + t * (pts[j] - pts[k]));
  };
  PathViews out;
  out.closed_loop = true;
  out.ordered = true;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  for (int i = 0; i < p.num_views; ++i) {
    const double s = length * i / p.num_views;
    Eigen::Vector3d center = at(s) + p.eye_height * up;
    Eigen::Vector3d ahead = at(s + p.look_ahead) + p.eye_height * up;
    const Eigen::Vector3d forward = (ahead - center).normalized();
    if (p.sway != 0.0) {
      const Eigen::Vector3d side = forward.cross(up).normalized();
      center += p.sway * (std::sin(2.3 * i) * side + 0.5 * std::sin(4.6 * i + 1.0) * up);
    }
    const double horizontal = std::hypot(forward.x(), forward.y());
    const double drop = std::tan(p.look_down_deg * kDegToRad) * horizontal;
    const Eigen::Vector3d target = center + forward - drop * up;
    out.cam_from_world.push_back(LookAt(center, target, up));
    out.world_from_lights.emplace_back();
  }
  return out;
}

bool RandomViews(const RandomViewParams& p, PathViews* views) {
  Rng rng(p.seed);
  PathViews out;
  for (int i = 0; i < p.num_views; ++i) {
    Eigen::Vector3d center;
    bool found = false;
    for (int attempt = 0; attempt < 10000 && !found; ++attempt) {
      for (int k = 0; k < 3; ++k) center[k] = rng.Uniform(p.min[k], p.max[k]);
      found = true;
      for (const Eigen::AlignedBox3d& box : p.avoid) found = found && !box.contains(center);
    }
    if (!found) return false;
    Eigen::Vector3d target = p.look_at;
    for (int k = 0; k < 3; ++k) target[k] += rng.Uniform(-p.look_at_jitter, p.look_at_jitter);
    Rigid3d cam = LookAt(center, target);
    if (p.roll_deg != 0.0) cam = RollCamera(cam, rng.Uniform(-p.roll_deg, p.roll_deg));
    out.cam_from_world.push_back(cam);
    out.world_from_lights.emplace_back();
  }
  *views = std::move(out);
  return true;
}

}  // namespace synth
}  // namespace mvr
