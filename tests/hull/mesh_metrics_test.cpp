#include "mvr/eval/mesh_metrics.h"

#include <gtest/gtest.h>

#include "analytic_scenes.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

using test::BoxMesh;
using test::Icosphere;

TEST(MeshTopology, IcosphereAndBoxAreClosedManifolds) {
  for (const PlyData& m :
       {Icosphere(1.0, 3), BoxMesh(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3))}) {
    const MeshTopology t = AnalyzeMeshTopology(m);
    EXPECT_TRUE(t.IsWatertight());
    EXPECT_TRUE(t.IsManifold());
    EXPECT_TRUE(t.IsConsistentlyOriented());
    EXPECT_EQ(t.euler_characteristic, 2);
    EXPECT_EQ(t.num_components, 1u);
    EXPECT_GT(t.signed_volume, 0);
  }
  EXPECT_NEAR(AnalyzeMeshTopology(BoxMesh(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3)))
                  .signed_volume,
              6.0, 1e-6);
  EXPECT_NEAR(AnalyzeMeshTopology(BoxMesh(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3))).area,
              22.0, 1e-6);
}

TEST(MeshTopology, FindsDefects) {
  PlyData m = Icosphere(1.0, 2);
  m.faces.pop_back();  // a hole
  MeshTopology t = AnalyzeMeshTopology(m);
  EXPECT_EQ(t.boundary_edges, 3u);
  EXPECT_FALSE(t.IsWatertight());
  EXPECT_TRUE(t.IsManifold());  // a disc-like boundary is still a manifold with boundary

  m = Icosphere(1.0, 2);
  std::swap(m.faces[5][0], m.faces[5][1]);  // one flipped face
  t = AnalyzeMeshTopology(m);
  EXPECT_EQ(t.misoriented_edges, 3u);
  EXPECT_TRUE(t.IsWatertight());

  m = Icosphere(1.0, 2);
  m.faces.push_back(m.faces[0]);  // a face twice: its edges are in three faces
  t = AnalyzeMeshTopology(m);
  EXPECT_EQ(t.non_manifold_edges, 3u);

  // Two spheres sharing one vertex: edges fine, the vertex is not a manifold point.
  PlyData a = Icosphere(1.0, 1), b = Icosphere(1.0, 1);
  const int offset = static_cast<int>(a.vertices.size());
  for (auto& v : b.vertices) v += Eigen::Vector3f(2, 0, 0);
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (auto f : b.faces) a.faces.push_back(f + Eigen::Vector3i::Constant(offset));
  t = AnalyzeMeshTopology(a);
  EXPECT_EQ(t.num_components, 2u);
  EXPECT_EQ(t.euler_characteristic, 4);
  // Glue: replace b's vertex nearest to a's vertex 0 by a's vertex 0 in b's faces.
  int nearest = offset;
  for (int i = offset; i < static_cast<int>(a.vertices.size()); ++i)
    if ((a.vertices[i] - a.vertices[0]).norm() < (a.vertices[nearest] - a.vertices[0]).norm())
      nearest = i;
  for (size_t f = b.faces.size(); f-- > 0;) {
    auto& face = a.faces[a.faces.size() - 1 - f];
    for (int c = 0; c < 3; ++c)
      if (face[c] == nearest) face[c] = 0;
  }
  t = AnalyzeMeshTopology(a);
  EXPECT_EQ(t.non_manifold_edges, 0u);
  EXPECT_EQ(t.non_manifold_vertices, 1u);
  EXPECT_EQ(t.unreferenced_vertices, 1u);

  m = Icosphere(1.0, 1);
  m.vertices.push_back(m.vertices[3]);
  EXPECT_EQ(AnalyzeMeshTopology(m).duplicate_vertices, 1u);
}

TEST(VoxelizeMesh, VolumesOfSphereAndBox) {
  const VoxelGridSpec grid = VoxelGridSpec::Covering(
      Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1.2), Eigen::Vector3d::Constant(1.2)), 96);
  const double v = std::pow(grid.voxel_size, 3);
  const auto sphere = VoxelizeMesh(Icosphere(1.0, 5), grid);
  size_t n = 0;
  for (uint8_t s : sphere) n += s;
  EXPECT_NEAR(n * v, 4.0 / 3.0 * M_PI, 0.01 * 4.0 / 3.0 * M_PI);
  // A box aligned with voxel boundaries voxelises exactly, whatever the orientation of its faces.
  PlyData box = BoxMesh(Eigen::Vector3d(-0.5, -0.25, -1.0), Eigen::Vector3d(0.5, 0.75, 0.5));
  size_t nb = 0;
  for (uint8_t s : VoxelizeMesh(box, grid)) nb += s;
  EXPECT_NEAR(nb * v, 1.0 * 1.0 * 1.5, 0.03);
  for (auto& f : box.faces) std::swap(f[1], f[2]);  // inward orientation: same inside
  size_t nf = 0;
  for (uint8_t s : VoxelizeMesh(box, grid)) nf += s;
  EXPECT_EQ(nf, nb);
  // Two overlapping boxes count their union once (winding number, not parity).
  PlyData two = BoxMesh(Eigen::Vector3d(-0.5, -0.5, -0.5), Eigen::Vector3d(0.5, 0.5, 0.5));
  const PlyData other = BoxMesh(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1));
  for (const auto& p : other.vertices) two.vertices.push_back(p);
  for (const auto& f : other.faces) two.faces.push_back(f + Eigen::Vector3i::Constant(8));
  size_t nu = 0;
  for (uint8_t s : VoxelizeMesh(two, grid)) nu += s;
  EXPECT_NEAR(nu * v, 1.0 + 1.0 - 0.125, 0.05);
}

TEST(CompareMeshes, IdenticalMeshes) {
  const PlyData s = Icosphere(1.0, 4);
  MeshComparisonOptions o;
  o.resolution = 64;
  o.num_samples = 20000;
  const MeshComparison c = CompareMeshes(s, s, o);
  EXPECT_DOUBLE_EQ(c.iou, 1.0);
  EXPECT_LT(c.chamfer_mean, 1e-4);  // float positions, other samples
  EXPECT_DOUBLE_EQ(c.containment, 1.0);
  EXPECT_NEAR(c.object_diagonal, 2.0 * std::sqrt(3.0), 0.01);
}

TEST(CompareMeshes, ConcentricSpheres) {
  const PlyData inner = Icosphere(1.0, 5), outer = Icosphere(1.1, 5);
  MeshComparisonOptions o;
  o.voxel_size = 0.02;
  o.num_samples = 30000;
  // The outer sphere as the estimate contains the inner (true) one.
  MeshComparison c = CompareMeshes(outer, inner, o);
  EXPECT_NEAR(c.estimate_to_truth.mean, 0.1, 0.002);
  EXPECT_NEAR(c.truth_to_estimate.mean, 0.1, 0.002);
  EXPECT_NEAR(c.estimate_to_truth.p95, 0.1, 0.002);
  EXPECT_NEAR(c.chamfer_mean_rel, 0.1 / c.object_diagonal, 0.002);
  EXPECT_NEAR(c.iou, 1.0 / (1.1 * 1.1 * 1.1), 0.01);
  EXPECT_NEAR(c.truth_volume_covered, 1.0, 1e-3);
  EXPECT_DOUBLE_EQ(c.containment, 1.0);
  EXPECT_DOUBLE_EQ(c.max_outside_distance, 0.0);
  // The other way round nothing is contained: the true sphere sticks out by 0.1 = 5 voxels.
  c = CompareMeshes(inner, outer, o);
  EXPECT_DOUBLE_EQ(c.containment, 0.0);
  EXPECT_NEAR(c.max_outside_distance, 0.1, 0.003);
  // With a tolerance of 6 voxels all of it counts as contained.
  o.containment_tolerance_voxels = 6;
  EXPECT_DOUBLE_EQ(CompareMeshes(inner, outer, o).containment, 1.0);
}

TEST(CompareMeshes, ShiftedBox) {
  // A unit box against the same box shifted by 0.1 along x: the distances are 0 on most of the
  // surface and up to 0.1 near the shifted faces; IoU = 0.9 / 1.1.
  const PlyData a = BoxMesh(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1));
  const PlyData b = BoxMesh(Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(1.1, 1, 1));
  MeshComparisonOptions o;
  o.voxel_size = 0.01;
  o.num_samples = 30000;
  const MeshComparison c = CompareMeshes(b, a, o);
  EXPECT_NEAR(c.iou, 0.9 / 1.1, 0.01);
  EXPECT_NEAR(c.estimate_to_truth.max, 0.1, 1e-3);
  // Mean: only the two faces x = 0.1 and x = 1.1 (1/3 of the area) are off, by 0.1 on average.
  EXPECT_NEAR(c.estimate_to_truth.mean, 0.1 / 3.0, 0.01);
}

TEST(MeshComparisonOptions, CheckNamesTheField) {
  MeshComparisonOptions o;
  o.num_samples = 0;
  EXPECT_THROW(o.Check(), OptionError);
}

}  // namespace
}  // namespace mvr
