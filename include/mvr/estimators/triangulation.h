// Triangulation of 3-D points from calibrated views. Observations are normalised image
// coordinates (on the plane z = 1 of each camera, i.e. Camera::CamFromImg of the pixel), poses are
// cam_from_world as 3x4 matrices [R | t].
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mvr {

using Matrix3x4d = Eigen::Matrix<double, 3, 4>;

// Linear (DLT) triangulation from two or more views. Returns false if the system is degenerate
// (e.g. coincident rays) or the solution is at infinity. Does not check cheirality.
bool TriangulatePointDLT(const std::vector<Matrix3x4d>& cams_from_world,
                         const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* xyz);

// Levenberg-Marquardt (ceres::TinySolver) refinement of a point by minimising the squared
// reprojection errors on the normalised image planes (optionally weighted per view, e.g. by focal
// length so that the cost is in pixels); steps that would put the point behind a camera are
// rejected. Returns false if it starts behind a camera.
bool RefinePoint(const std::vector<Matrix3x4d>& cams_from_world,
                 const std::vector<Eigen::Vector2d>& points, Eigen::Vector3d* xyz,
                 int max_iterations = 10, const std::vector<double>* weights = nullptr);

// Angle (radians) between the rays from two camera centres to a point.
double TriangulationAngle(const Eigen::Vector3d& center1, const Eigen::Vector3d& center2,
                          const Eigen::Vector3d& point);

// Depth of a point in a camera (z in camera coordinates); cheirality means depth > 0.
inline double PointDepth(const Matrix3x4d& cam_from_world, const Eigen::Vector3d& xyz) {
  return cam_from_world.row(2).dot(xyz.homogeneous());
}

}  // namespace mvr
