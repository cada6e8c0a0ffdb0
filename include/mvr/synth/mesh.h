// Triangle meshes of the synthetic scenes: the built-in primitives (plane, box, sphere, torus,
// heightfield terrain, extruded outlines, surfaces of revolution), PLY/OBJ loading, transforms.
//
// Conventions: faces are counter-clockwise seen from outside (the geometric normal
// (v1 - v0) x (v2 - v0) points out). Closed primitives share their vertices along seams, so their
// topology is watertight (every edge belongs to exactly two faces, in opposite directions);
// shading attributes that jump across a seam or a crease (texture coordinates, normals of sharp
// edges) are stored per face corner instead of per vertex.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/io/ply.h"

namespace mvr {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> faces;           // vertex indices, counter-clockwise from outside
  std::vector<Eigen::Vector3f> corner_normals;  // empty, or 3 per face (face f: 3f, 3f+1, 3f+2)
  std::vector<Eigen::Vector2f> corner_uvs;      // empty, or 3 per face: texture coordinates

  size_t NumTriangles() const { return faces.size(); }
  bool HasNormals() const { return !corner_normals.empty(); }
  bool HasUvs() const { return !corner_uvs.empty(); }
  // Appends another mesh (its indices are offset). Normals/uvs are kept only if both have them
  // (or this mesh is empty).
  void Append(const TriangleMesh& other);
  // Applies world_from_local to the vertices (and its inverse transpose to the normals).
  void Transform(const Eigen::Affine3d& world_from_local);
  // Every edge is used by exactly two faces, once in each direction, and no face is degenerate.
  bool IsWatertight() const;
  // Axis-aligned bounding box (min, max); (0, 0) for an empty mesh.
  Eigen::AlignedBox3d BoundingBox() const;
  // Throws InternalError if an index is out of range or an attribute array has the wrong size.
  void Validate() const;
};

// Per-corner normals by averaging the normals of the faces around each vertex whose normals are
// within crease_angle_deg of the corner's face normal (0: flat shading; 180: fully smooth).
void ComputeCornerNormals(TriangleMesh* mesh, double crease_angle_deg);

// --- primitives (local coordinates; z is up) ----------------------------------------------------
// Rectangle in the plane z = 0, centred at the origin, normal +z; uv in metres.
TriangleMesh MakePlane(double size_x, double size_y, int segments_x = 1, int segments_y = 1);
// Axis-aligned box centred at the origin, flat faces; uv per face in metres.
TriangleMesh MakeBox(const Eigen::Vector3d& size);
// UV sphere centred at the origin (poles on the z axis), smooth, watertight.
TriangleMesh MakeSphere(double radius, int segments = 64, int rings = 32);
// Torus around the z axis, smooth, watertight.
TriangleMesh MakeTorus(double major_radius, double minor_radius, int major_segments = 96,
                       int minor_segments = 48);
// Terrain z = amplitude * fBm(x * frequency, y * frequency) on a size_x x size_y grid centred at
// the origin, with resolution_x x resolution_y cells (two triangles each). Open surface.
struct HeightfieldParams {
  double size_x = 10.0, size_y = 10.0;
  int resolution_x = 128, resolution_y = 128;
  double amplitude = 0.5;  // metres: about twice the standard deviation of the heights
  double frequency = 0.2;  // cycles per metre of the first octave
  int octaves = 5;
  double lacunarity = 2.0, gain = 0.5;
  uint64_t seed = 0;
  // Flat (z = 0) within flat_radius of the centre, blending into the terrain over flat_blend
  // metres: a level place for objects to stand on.
  double flat_radius = 0.0;
  double flat_blend = 2.0;
};
TriangleMesh MakeHeightfield(const HeightfieldParams& params);
// Prism of a simple polygon (counter-clockwise in the xy plane, concave allowed, no holes) from
// z = 0 to z = height; sides and caps share vertices (watertight). Throws InternalError for a
// degenerate outline.
TriangleMesh MakeExtrusion(const std::vector<Eigen::Vector2d>& outline, double height);
// Surface of revolution around the z axis of a profile of (radius, z) points, bottom to top.
// A profile that starts and ends on the axis (radius 0) gives a closed, watertight solid.
TriangleMesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments = 64);

// Reads a triangle mesh from .ply (io/ply.h; normals if present) or .obj (v, vt, vn, f; polygons
// fan-triangulated). Throws InputError naming the file and line/element at fault.
TriangleMesh LoadMeshFile(const std::string& path);

// Vertices and faces as PLY data (for gt/mesh.ply).
PlyData MeshToPly(const TriangleMesh& mesh);

}  // namespace mvr
