// Metrics of a reconstructed closed surface (e.g. a visual hull) against the true one, on plain
// triangle meshes (PlyData: vertices + faces):
//   * topology: watertight (every edge in exactly two faces), manifold, consistently oriented;
//   * volumetric IoU on a voxel grid (inside test at voxel centres by the winding number along
//     +z rays, so a union of overlapping closed parts counts once);
//   * Chamfer distance both ways (mean and 95th percentile) between dense surface samples, with
//     point-to-triangle distances to the triangles of the nearest samples (kd-tree), absolute and
//     relative to the true object's bounding-box diagonal;
//   * containment: the share of true surface samples inside the estimate or within a tolerance
//     (one voxel) of its surface - a visual hull must contain the object.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/io/ply.h"

namespace mvr {

struct MeshTopology {
  size_t num_vertices = 0;
  size_t num_faces = 0;
  size_t num_edges = 0;
  size_t boundary_edges = 0;         // in one face only
  size_t non_manifold_edges = 0;     // in more than two faces
  size_t misoriented_edges = 0;      // in two faces that run it the same way
  size_t non_manifold_vertices = 0;  // whose faces form more than one fan (or an open one)
  size_t duplicate_vertices = 0;     // at exactly the position of another vertex
  size_t degenerate_faces = 0;       // with a repeated vertex index
  size_t unreferenced_vertices = 0;
  size_t num_components = 0;         // connected through shared edges
  int64_t euler_characteristic = 0;  // V - E + F over referenced vertices
  double area = 0;
  double signed_volume = 0;  // > 0 when the faces are oriented outwards

  bool IsWatertight() const {
    return num_faces > 0 && boundary_edges == 0 && non_manifold_edges == 0;
  }
  bool IsManifold() const {
    return non_manifold_edges == 0 && non_manifold_vertices == 0 && degenerate_faces == 0;
  }
  bool IsConsistentlyOriented() const { return misoriented_edges == 0; }
};

MeshTopology AnalyzeMeshTopology(const PlyData& mesh);

// Voxel (i, j, k) is origin + voxel_size * [i, i+1] x [j, j+1] x [k, k+1].
struct VoxelGridSpec {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double voxel_size = 1;
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();
  size_t NumVoxels() const { return static_cast<size_t>(dims.x()) * dims.y() * dims.z(); }
  size_t Index(int i, int j, int k) const {
    return (static_cast<size_t>(k) * dims.y() + j) * dims.x() + i;
  }
  // The grid over `box` with `resolution` voxels along its longest side.
  static VoxelGridSpec Covering(const Eigen::AlignedBox3d& box, int resolution);
};

// 1 where the voxel centre is inside the mesh (non-zero winding number), 0 elsewhere; indexed by
// VoxelGridSpec::Index. The mesh should be closed; its orientation does not matter.
std::vector<uint8_t> VoxelizeMesh(const PlyData& mesh, const VoxelGridSpec& grid,
                                  int num_threads = -1);

// Area-uniform random points on the surface, with the face each lies on.
struct SurfaceSamples {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> faces;
};
SurfaceSamples SampleMeshSurface(const PlyData& mesh, size_t num_samples, uint64_t seed);

struct MeshComparisonOptions {
  // Grid spacing of the IoU: voxel_size if > 0 (e.g. the carving's), else the longest side of the
  // two meshes' common bounding box divided by resolution.
  double voxel_size = 0;
  int resolution = 256;
  // Distance within which a true surface point outside the estimate still counts as contained,
  // in voxels.
  double containment_tolerance_voxels = 1.0;
  size_t num_samples = 200000;  // surface samples per mesh
  uint64_t random_seed = 0;
  int num_threads = -1;
  void Check() const;
};

struct DistanceStats {
  double mean = 0, p95 = 0, max = 0;  // absolute (mesh units)
};

struct MeshComparison {
  double object_diagonal = 0;  // bounding-box diagonal of the true mesh
  VoxelGridSpec grid;          // of the IoU
  double iou = 0;
  double volume_estimate = 0;  // voxel volumes on the grid
  double volume_truth = 0;
  double volume_intersection = 0;
  double truth_volume_covered = 0;  // volume_intersection / volume_truth
  DistanceStats estimate_to_truth;  // accuracy: how far the estimate's surface lies from the truth
  DistanceStats truth_to_estimate;  // completeness
  double chamfer_mean = 0;          // (estimate_to_truth.mean + truth_to_estimate.mean) / 2
  // Relative to object_diagonal.
  double chamfer_mean_rel = 0;
  double estimate_to_truth_p95_rel = 0;
  double truth_to_estimate_p95_rel = 0;
  double containment_tolerance = 0;  // mesh units
  double containment = 0;            // share of true samples inside or within the tolerance
  double max_outside_distance = 0;   // largest distance to the estimate of a true sample outside it
  size_t num_samples = 0;
};

// Throws InternalError for meshes without faces.
MeshComparison CompareMeshes(const PlyData& estimate, const PlyData& truth,
                             const MeshComparisonOptions& options = {});

std::string MeshComparisonToJson(const MeshComparison& c);
std::string FormatMeshComparison(const MeshComparison& c);
std::string MeshTopologyToJson(const MeshTopology& t);

}  // namespace mvr
