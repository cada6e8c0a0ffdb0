#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/random.h"
#include "mvr/core/triangle_distance.h"
#include "mvr/synth/mesh.h"
#include "synth/noise.h"
#include "test_support.h"

namespace mvr {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Signed volume by the divergence theorem: positive for outward-facing closed meshes.
double Volume(const TriangleMesh& m) {
  double v = 0.0;
  for (const Eigen::Vector3i& f : m.faces) {
    const Eigen::Vector3d a = m.vertices[f[0]].cast<double>(), b = m.vertices[f[1]].cast<double>(),
                          c = m.vertices[f[2]].cast<double>();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

TEST(Mesh, ClosedPrimitivesAreWatertightWithTheRightVolume) {
  const TriangleMesh box = MakeBox(Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(box.IsWatertight());
  EXPECT_NEAR(Volume(box), 6.0, 1e-5);
  EXPECT_EQ(box.NumTriangles(), 12u);

  const TriangleMesh sphere = MakeSphere(2.0, 128, 64);
  EXPECT_TRUE(sphere.IsWatertight());
  // An inscribed polyhedron: slightly smaller than the sphere, converging with the resolution.
  const double v_sphere = 4.0 / 3.0 * kPi * 8.0;
  EXPECT_LT(Volume(sphere), v_sphere);
  EXPECT_GT(Volume(sphere), 0.997 * v_sphere);

  const TriangleMesh torus = MakeTorus(1.0, 0.25, 128, 64);
  EXPECT_TRUE(torus.IsWatertight());
  EXPECT_NEAR(Volume(torus), 2 * kPi * kPi * 1.0 * 0.0625, 0.005 * 2 * kPi * kPi * 0.0625);

  // A concave outline (an L) extruded.
  const std::vector<Eigen::Vector2d> l_shape = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 3}, {0, 3}};
  const TriangleMesh prism = MakeExtrusion(l_shape, 0.5);
  EXPECT_TRUE(prism.IsWatertight());
  EXPECT_NEAR(Volume(prism), 4.0 * 0.5, 1e-5);
  // Clockwise input is accepted too (and made outward-facing).
  std::vector<Eigen::Vector2d> reversed(l_shape.rbegin(), l_shape.rend());
  EXPECT_NEAR(Volume(MakeExtrusion(reversed, 0.5)), 2.0, 1e-5);

  // A closed cup-like lathe: on the axis at both ends.
  const TriangleMesh vase = MakeLathe({{0, 0}, {1, 0}, {1, 2}, {0, 2}}, 256);
  EXPECT_TRUE(vase.IsWatertight());
  EXPECT_NEAR(Volume(vase), kPi * 2.0, 0.001 * kPi * 2.0);
}

TEST(Mesh, OpenSurfacesAreNotWatertight) {
  EXPECT_FALSE(MakePlane(2, 2, 3, 3).IsWatertight());
  HeightfieldParams h;
  h.resolution_x = h.resolution_y = 16;
  EXPECT_FALSE(MakeHeightfield(h).IsWatertight());
  EXPECT_FALSE(MakeLathe({{1, 0}, {1, 1}}, 16).IsWatertight());  // a tube: open at both ends
}

TEST(Mesh, NormalsPointOutwardAndAttributesMatchFaces) {
  for (const TriangleMesh& m :
       {MakeBox(Eigen::Vector3d(1, 1, 1)), MakeSphere(1.0, 16, 8), MakeTorus(1.0, 0.3, 16, 8),
        MakeExtrusion({{0, 0}, {1, 0}, {0.5, 1}}, 1.0)}) {
    m.Validate();
    ASSERT_EQ(m.corner_normals.size(), 3 * m.faces.size());
    ASSERT_EQ(m.corner_uvs.size(), 3 * m.faces.size());
    const Eigen::Vector3d centre = m.BoundingBox().center();
    for (size_t f = 0; f < m.faces.size(); ++f) {
      const Eigen::Vector3f a = m.vertices[m.faces[f][0]], b = m.vertices[m.faces[f][1]],
                            c = m.vertices[m.faces[f][2]];
      const Eigen::Vector3f n = (b - a).cross(c - a);
      const Eigen::Vector3d mid = ((a + b + c) / 3.0f).cast<double>();
      // Convex shapes (and the torus' tube around its core circle) face away from the inside.
      Eigen::Vector3d inside = centre;
      if (m.NumTriangles() == 16 * 8 * 2) {  // the torus: nearest point of the core circle
        Eigen::Vector3d radial(mid.x(), mid.y(), 0);
        inside = radial.normalized();
      }
      EXPECT_GT(n.cast<double>().dot(mid - inside), 0.0) << "face " << f;
      for (int k = 0; k < 3; ++k) EXPECT_GT(m.corner_normals[3 * f + k].dot(n), 0.0f);
    }
  }
}

TEST(Mesh, TransformMovesVerticesAndKeepsOrientation) {
  TriangleMesh box = MakeBox(Eigen::Vector3d(1, 1, 1));
  Eigen::Affine3d t = Eigen::Affine3d::Identity();
  t.translate(Eigen::Vector3d(1, 2, 3));
  t.scale(Eigen::Vector3d(2, -1, 1));  // mirrors
  box.Transform(t);
  EXPECT_TRUE(box.IsWatertight());
  EXPECT_NEAR(Volume(box), 2.0, 1e-5);  // still outward-facing
  EXPECT_TRUE(box.BoundingBox().center().isApprox(Eigen::Vector3d(1, 2, 3), 1e-6));
}

TEST(Mesh, LoadsObjWithPolygonsAndNegativeIndices) {
  test::TempDir dir;
  {
    std::ofstream f(dir.File("quad.obj"));
    f << "# a unit square and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
         "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\nv 0 0 1\nf -1/1 1/2 2/3\n";
  }
  const TriangleMesh m = LoadMeshFile(dir.File("quad.obj"));
  ASSERT_EQ(m.NumTriangles(), 3u);
  EXPECT_EQ(m.faces[2], Eigen::Vector3i(4, 0, 1));
  EXPECT_TRUE(m.HasUvs());
  EXPECT_TRUE(m.HasNormals());  // computed
  EXPECT_TRUE(m.corner_uvs[3 * 1 + 2].isApprox(Eigen::Vector2f(0, 1)));
  {
    std::ofstream f(dir.File("bad.obj"));
    f << "v 0 0 0\nv 1 0 0\nf 1 2 7\n";
  }
  try {
    LoadMeshFile(dir.File("bad.obj"));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
}

TEST(Mesh, PlyRoundTripThroughMeshToPly) {
  test::TempDir dir;
  const TriangleMesh torus = MakeTorus(1.0, 0.3, 24, 12);
  WritePly(dir.File("t.ply"), MeshToPly(torus));
  const TriangleMesh back = LoadMeshFile(dir.File("t.ply"));
  EXPECT_EQ(back.faces, torus.faces);
  EXPECT_EQ(back.vertices, torus.vertices);
  EXPECT_TRUE(back.IsWatertight());
}

TEST(Mesh, PointTriangleDistanceMatchesDenseSampling) {
  Rng rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Vector3d a, b, c, p;
    for (int k = 0; k < 3; ++k) {
      a[k] = rng.Uniform(-1, 1);
      b[k] = rng.Uniform(-1, 1);
      c[k] = rng.Uniform(-1, 1);
      p[k] = rng.Uniform(-2, 2);
    }
    double best = 1e9;
    const int n = 200;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j)
        best = std::min(best, (p - (a + (b - a) * i / n + (c - a) * j / n)).norm());
    const double d = PointTriangleDistance(p, a, b, c);
    EXPECT_LE(d, best + 1e-12);
    EXPECT_NEAR(d, best, 0.02 * (b - a).norm() + 0.02 * (c - a).norm());
  }
}

TEST(Noise, Avx2KernelIsBitIdenticalToScalar) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "no AVX2";
  Rng rng(11);
  for (int trial = 0; trial < 2000; ++trial) {
    alignas(32) float x[8], y[8], z[8], out[8];
    alignas(32) uint32_t seeds[8];
    for (int i = 0; i < 8; ++i) {
      x[i] = static_cast<float>(rng.Uniform(-1000, 1000));
      y[i] = static_cast<float>(rng.Uniform(-1000, 1000));
      z[i] = static_cast<float>(rng.Uniform(-50, 50));
      seeds[i] = static_cast<uint32_t>(rng.UniformInt(0, 0xffffffffll));
    }
    synth::GradientNoise8Avx2(x, y, z, seeds, out);
    for (int i = 0; i < 8; ++i) {
      const float s = synth::GradientNoise(x[i], y[i], z[i], seeds[i]);
      ASSERT_EQ(std::memcmp(&s, &out[i], sizeof(float)), 0) << s << " vs " << out[i];
    }
  }
}

TEST(Noise, GradientNoiseIsBoundedContinuousAndDoesNotRepeat) {
  float lo = 0, hi = 0;
  Rng rng(5);
  double max_jump = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const float x = static_cast<float>(rng.Uniform(-300, 300)),
                y = static_cast<float>(rng.Uniform(-300, 300));
    const float n = synth::GradientNoise(x, y, 0.5f, 7);
    lo = std::min(lo, n);
    hi = std::max(hi, n);
    max_jump = std::max(
        max_jump, static_cast<double>(std::abs(synth::GradientNoise(x + 1e-3f, y, 0.5f, 7) - n)));
    // No period of 256 (as a permutation-table noise would have).
    EXPECT_FALSE(std::abs(n - synth::GradientNoise(x + 256.0f, y, 0.5f, 7)) < 1e-7f &&
                 std::abs(n) > 0.05f);
  }
  EXPECT_GT(hi, 0.5f);
  EXPECT_LT(lo, -0.5f);
  EXPECT_LE(hi, 1.5f);
  EXPECT_GE(lo, -1.5f);
  EXPECT_LT(max_jump, 0.02);
}

}  // namespace
}  // namespace mvr
