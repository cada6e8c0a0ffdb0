// Vertex colours for a mesh from calibrated images: each vertex takes the mean colour of the views
// that see it, weighted by how squarely they see it. A view sees a vertex when the vertex faces
// it, projects inside its image and is not hidden behind other parts of the mesh (a depth buffer
// of the mesh's vertices, splatted at the size of a voxel).
#pragma once

#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/hull/visual_hull.h"
#include "mvr/io/ply.h"

namespace mvr {

struct MeshColorOptions {
  // Depth tolerance of the visibility test and splat size of the depth buffer, in world units
  // (e.g. 2 voxels).
  double depth_tolerance = 0.01;
  double splat_size = 0.005;
  double min_cosine = 0.05;  // views seeing the surface more obliquely are ignored
  uint8_t unseen_grey = 128;
  int num_threads = -1;
  void Check() const;
};

// images[i] is the RGB image of views[i] (an empty bitmap: the view is not used). The mesh needs
// normals (outward). Sets mesh->colors; returns the number of vertices no view saw.
size_t ColorMeshFromViews(const std::vector<HullView>& views, const std::vector<BitmapU8>& images,
                          const MeshColorOptions& options, PlyData* mesh);

}  // namespace mvr
