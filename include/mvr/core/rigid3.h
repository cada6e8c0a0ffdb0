// Rigid and similarity transforms, named target_from_source: cam_from_world maps a point given in
// world coordinates into camera coordinates (point_in_cam = cam_from_world * point_in_world).
// Composition reads right to left: a_from_c = a_from_b * b_from_c.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mvr {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}
  static Rigid3d FromMatrix(const Eigen::Matrix<double, 3, 4>& m);

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  Rigid3d operator*(const Rigid3d& b_from_c) const {
    return Rigid3d(rotation * b_from_c.rotation, rotation * b_from_c.translation + translation);
  }
  Rigid3d Inverse() const {
    const Eigen::Quaterniond r = rotation.conjugate();
    return Rigid3d(r, -(r * translation));
  }
  Eigen::Matrix<double, 3, 4> ToMatrix() const;
  // For cam_from_world: the camera centre in world coordinates.
  Eigen::Vector3d Center() const { return -(rotation.conjugate() * translation); }
};

// target_from_source = scale * rotation * x + translation.
struct Sim3d {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Sim3d() = default;
  Sim3d(double s, const Eigen::Quaterniond& r, const Eigen::Vector3d& t)
      : scale(s), rotation(r), translation(t) {}

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return scale * (rotation * point) + translation;
  }
  Sim3d operator*(const Sim3d& b_from_c) const {
    return Sim3d(scale * b_from_c.scale, rotation * b_from_c.rotation,
                 scale * (rotation * b_from_c.translation) + translation);
  }
  Sim3d Inverse() const {
    const Eigen::Quaterniond r = rotation.conjugate();
    return Sim3d(1.0 / scale, r, -(r * translation) / scale);
  }
  Eigen::Matrix<double, 3, 4> ToMatrix() const;

  // Given new_from_old = *this and a camera pose cam_from_old (old world frame), the pose of the
  // same camera in the new world frame, cam_from_new, with its translation scaled so that
  // distances in the new frame stay consistent.
  Rigid3d TransformCamFromWorld(const Rigid3d& cam_from_old) const;
};

// Angle of a rotation in degrees, in [0, 180].
double RotationAngleDeg(const Eigen::Quaterniond& q);
// Angle in degrees between two rotations: RotationAngleDeg(a * b^-1).
double RotationDistanceDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

}  // namespace mvr
