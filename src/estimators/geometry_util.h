// Small helpers shared by the two-view estimators of this module (not a public header).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mvr::internal {

// Hartley normalisation: centroid to the origin, mean distance to it sqrt(2).
inline Eigen::Matrix3d HartleyNormalization(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  double dist = 0;
  for (const auto& p : pts) dist += (p - mean).norm();
  dist /= static_cast<double>(pts.size());
  const double s = dist > 0 ? std::sqrt(2.0) / dist : 1.0;
  Eigen::Matrix3d T;
  T << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
  return T;
}

// Inverse of a Hartley normalisation (scale s, shift -s * mean).
inline Eigen::Matrix3d InverseNormalization(const Eigen::Matrix3d& T) {
  const double s = T(0, 0);
  Eigen::Matrix3d Ti;
  Ti << 1 / s, 0, -T(0, 2) / s, 0, 1 / s, -T(1, 2) / s, 0, 0, 1;
  return Ti;
}

inline Eigen::Matrix3d SkewMatrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

inline Eigen::Matrix3d RotationFromAxisAngle(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (!(angle > 0)) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// Real roots of c3 x^3 + c2 x^2 + c1 x + c0 (degrades to the quadratic or linear case when the
// leading coefficients vanish), each polished by Newton steps. Returns the number of roots.
int SolveCubicReal(double c3, double c2, double c1, double c0, double roots[3]);

}  // namespace mvr::internal
