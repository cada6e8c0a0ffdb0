#include "mvr/hull/marching_cubes.h"

#include <gtest/gtest.h>

#include "analytic_scenes.h"
#include "mvr/core/random.h"
#include "mvr/eval/mesh_metrics.h"

namespace mvr {
namespace {

// Any sign pattern, however noisy, gives a closed, manifold, consistently oriented surface.
TEST(MarchingCubes, RandomFieldsGiveWatertightManifoldMeshes) {
  Rng rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3i dims(5 + trial % 7, 9 + trial % 5, 17 - trial % 4);
    std::vector<float> values(static_cast<size_t>(dims.prod()));
    const double p_inside = 0.2 + 0.03 * trial;
    for (float& v : values) {
      v = static_cast<float>(rng.Uniform() < p_inside ? rng.Uniform(0.01, 1)
                                                      : -rng.Uniform(0.01, 1));
    }
    const PlyData mesh = MarchingCubes(values, dims, Eigen::Vector3d(1, 2, 3), 0.5);
    const MeshTopology t = AnalyzeMeshTopology(mesh);
    SCOPED_TRACE("trial " + std::to_string(trial));
    ASSERT_GT(t.num_faces, 0u);
    EXPECT_EQ(t.boundary_edges, 0u);
    EXPECT_EQ(t.non_manifold_edges, 0u);
    EXPECT_EQ(t.non_manifold_vertices, 0u);
    EXPECT_EQ(t.misoriented_edges, 0u);
    EXPECT_EQ(t.duplicate_vertices, 0u);
    EXPECT_EQ(t.degenerate_faces, 0u);
    EXPECT_EQ(t.unreferenced_vertices, 0u);
    EXPECT_GT(t.signed_volume, 0);  // outward
  }
}

// Every one of the 256 cube patterns, alone in a grid of outside samples.
TEST(MarchingCubes, EverySinglePatternIsClosed) {
  for (int config = 1; config < 256; ++config) {
    const Eigen::Vector3i dims(4, 4, 4);
    std::vector<float> values(64, -1.0f);
    for (int k = 0; k < 8; ++k) {
      if ((config >> k) & 1)
        values[((1 + (k >> 2)) * 4 + 1 + ((k >> 1) & 1)) * 4 + 1 + (k & 1)] = 1.0f;
    }
    const MeshTopology t =
        AnalyzeMeshTopology(MarchingCubes(values, dims, Eigen::Vector3d::Zero(), 1.0));
    ASSERT_TRUE(t.IsWatertight()) << config;
    ASSERT_TRUE(t.IsManifold()) << config;
    ASSERT_TRUE(t.IsConsistentlyOriented()) << config;
    ASSERT_GT(t.signed_volume, 0) << config;
  }
}

TEST(MarchingCubes, DiagonalInsideSamplesAreJoined) {
  // Two inside samples that touch only along a cube's body diagonal form one surface (a tube),
  // not two bubbles; the same on all four diagonals.
  const int diagonals[4][2][3] = {{{1, 1, 1}, {2, 2, 2}},
                                  {{2, 1, 1}, {1, 2, 2}},
                                  {{1, 2, 1}, {2, 1, 2}},
                                  {{1, 1, 2}, {2, 2, 1}}};
  for (const auto& d : diagonals) {
    std::vector<float> values(64, -1.0f);
    for (const auto& p : d) values[(p[2] * 4 + p[1]) * 4 + p[0]] = 1.0f;
    const MeshTopology t = AnalyzeMeshTopology(
        MarchingCubes(values, Eigen::Vector3i(4, 4, 4), Eigen::Vector3d::Zero(), 1.0));
    EXPECT_TRUE(t.IsWatertight());
    EXPECT_TRUE(t.IsManifold());
    EXPECT_TRUE(t.IsConsistentlyOriented());
    EXPECT_EQ(t.num_components, 1u);
    EXPECT_EQ(t.euler_characteristic, 2);
    EXPECT_GT(t.signed_volume, 0);
  }
}

TEST(MarchingCubes, SphereFieldGivesTheSphere) {
  const int n = 48;
  const double spacing = 2.6 / (n - 1);
  const Eigen::Vector3d origin = Eigen::Vector3d::Constant(-1.3);
  std::vector<float> values(n * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        values[(k * n + j) * n + i] =
            static_cast<float>(1.0 - (origin + spacing * Eigen::Vector3d(i, j, k)).norm());
  const PlyData mesh = MarchingCubes(values, Eigen::Vector3i(n, n, n), origin, spacing);
  const MeshTopology t = AnalyzeMeshTopology(mesh);
  EXPECT_TRUE(t.IsWatertight());
  EXPECT_TRUE(t.IsManifold());
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_NEAR(t.signed_volume, 4.0 / 3.0 * M_PI, 0.01 * 4.0 / 3.0 * M_PI);
  // Vertices lie on the sphere to within a small fraction of the spacing (linear interpolation
  // of an exact distance field).
  double worst = 0;
  for (const auto& v : mesh.vertices)
    worst = std::max(worst, std::abs(v.cast<double>().norm() - 1.0));
  EXPECT_LT(worst, 0.05 * spacing);
  // Normals point outwards.
  ASSERT_EQ(mesh.normals.size(), mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i)
    ASSERT_GT(mesh.normals[i].dot(mesh.vertices[i].normalized()), 0.95f);
}

TEST(MarchingCubes, AllInsideTouchingTheBorderIsClosed) {
  // Samples beyond the grid are outside, so a grid full of positive values gives a closed box.
  const std::vector<float> values(3 * 4 * 5, 1.0f);
  const MeshTopology t = AnalyzeMeshTopology(
      MarchingCubes(values, Eigen::Vector3i(3, 4, 5), Eigen::Vector3d::Zero(), 1.0));
  EXPECT_TRUE(t.IsWatertight());
  EXPECT_TRUE(t.IsManifold());
  EXPECT_EQ(t.euler_characteristic, 2);
}

}  // namespace
}  // namespace mvr
