#include "mvr/core/rigid3.h"

#include <algorithm>
#include <cmath>

namespace mvr {

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix<double, 3, 4>& m) {
  Eigen::Quaterniond q(Eigen::Matrix3d(m.leftCols<3>()));
  q.normalize();
  return Rigid3d(q, m.col(3));
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = rotation.toRotationMatrix();
  m.col(3) = translation;
  return m;
}

Eigen::Matrix<double, 3, 4> Sim3d::ToMatrix() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = scale * rotation.toRotationMatrix();
  m.col(3) = translation;
  return m;
}

Rigid3d Sim3d::TransformCamFromWorld(const Rigid3d& cam_from_old) const {
  // x_cam = R_c * x_old + t_c with x_old = R^T (x_new - t) / s. Scaling the camera frame by s:
  // s * x_cam = (R_c R^T) x_new - R_c R^T t + s t_c.
  const Eigen::Quaterniond r = cam_from_old.rotation * rotation.conjugate();
  return Rigid3d(r.normalized(), scale * cam_from_old.translation - (r * translation));
}

double RotationAngleDeg(const Eigen::Quaterniond& q) {
  // 2 * atan2(|v|, |w|) is accurate for small and large angles alike (acos of w is not).
  const double v = q.vec().norm();
  const double w = std::abs(q.w());
  return 2.0 * std::atan2(v, w) * 180.0 / M_PI;
}

double RotationDistanceDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return RotationAngleDeg(a.normalized() * b.normalized().conjugate());
}

}  // namespace mvr
