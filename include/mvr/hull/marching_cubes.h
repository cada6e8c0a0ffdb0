// Marching cubes: the zero level set of a sampled field (> 0 inside) as a triangle mesh that is
// watertight and manifold for any sign pattern, with consistent orientation and outward normals.
//
// The case table is built at start-up from one rule rather than typed in: on a face whose corners
// alternate in sign (the ambiguous case) the two positive corners are joined, so both cubes sharing
// the face cut it the same way; each cube's polygons are then triangulated by ear clipping with
// diagonals only between cube edges that share no face, so that no diagonal can reappear in
// another cube. Every mesh edge is therefore shared by exactly two triangles, and every vertex (one
// per crossed grid edge, never duplicated) has a single fan of triangles around it.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/hull/visual_hull.h"
#include "mvr/io/ply.h"

namespace mvr {

struct SurfaceOptions {
  bool compute_normals = true;  // area-weighted vertex normals
  int num_threads = -1;         // <= 0: all
  void Check() const {}
};

// The surface of a carved visual hull (empty mesh for an empty hull).
PlyData ExtractHullSurface(const VisualHull& hull, const SurfaceOptions& options = {});

// The surface of a dense grid of samples: values[(k * dims.y() + j) * dims.x() + i] is the field at
// origin + spacing * (i, j, k); samples beyond the grid count as outside. Zero values count as
// outside.
PlyData MarchingCubes(const std::vector<float>& values, const Eigen::Vector3i& dims,
                      const Eigen::Vector3d& origin, double spacing,
                      const SurfaceOptions& options = {});

}  // namespace mvr
