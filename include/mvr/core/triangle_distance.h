// Euclidean distance from a point to a triangle (shared by the renderer's ground-truth checks and
// the mesh metrics).
#pragma once

#include <Eigen/Core>

namespace mvr {

// Distance from p to the closest point of the triangle (a, b, c), found by the Voronoi regions of
// its vertices, edges and face. A degenerate (zero-area) triangle gives the distance to its
// nearest vertex.
double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace mvr
