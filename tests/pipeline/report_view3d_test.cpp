#include "report_view3d.h"

#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

namespace mvr::internal {
namespace {

TEST(ReportView3d, ReadableNumbers) {
  EXPECT_EQ(ReadableNumber(12904, 0), "12,904");
  EXPECT_EQ(ReadableNumber(999, 0), "999");
  EXPECT_EQ(ReadableNumber(1000, 0), "1,000");
  EXPECT_EQ(ReadableNumber(-1234567, 0), "-1,234,567");
  EXPECT_EQ(ReadableNumber(1234.56, 1), "1,234.6");
  EXPECT_EQ(ReadableNumber(0.5, 3), "0.500");
  EXPECT_EQ(ReadableNumber(-0.0001, 2), "0.00");
}

// A UV sphere of radius 1 with rings x segments quads, two triangles each.
PlyData Sphere(int rings, int segments) {
  PlyData m;
  for (int i = 0; i <= rings; ++i) {
    const double theta = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * M_PI * j / segments;
      m.vertices.emplace_back(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                              std::cos(theta));
      m.colors.emplace_back(200, static_cast<uint8_t>(i % 256), 10);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = i * segments + j, b = i * segments + (j + 1) % segments;
      const int c = a + segments, d = b + segments;
      m.faces.emplace_back(a, c, b);
      m.faces.emplace_back(b, c, d);
    }
  }
  return m;
}

TEST(ReportView3d, DecimatedMeshKeepsItsShapeWithinTheBudget) {
  const PlyData sphere = Sphere(150, 300);
  ASSERT_EQ(sphere.faces.size(), 90000u);
  const PlyData small = DecimateMesh(sphere, 5000);
  EXPECT_LE(small.faces.size(), 5000u);
  EXPECT_GT(small.faces.size(), 1500u) << "the budget is used, not thrown away";
  ASSERT_EQ(small.colors.size(), small.vertices.size());
  for (const Eigen::Vector3i& f : small.faces) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(f[k], 0);
      ASSERT_LT(f[k], static_cast<int>(small.vertices.size()));
    }
  }
  // Cluster means lie inside the sphere, close to its surface.
  for (const Eigen::Vector3f& v : small.vertices) {
    EXPECT_NEAR(v.norm(), 1.0, 0.08);
  }
  EXPECT_EQ(DecimateMesh(sphere, 100000).faces.size(), sphere.faces.size());
}

TEST(ReportView3d, EmbedsAtMostTheLimitOfPoints) {
  if (ThreeJsSource().empty()) GTEST_SKIP() << "libjs-three is not installed";
  View3dScene scene;
  for (int i = 0; i < 1000; ++i) {
    scene.sparse_points.emplace_back(i * 0.01, std::sin(i * 0.1), 1e5);  // far from the origin
    scene.sparse_colors.emplace_back(static_cast<uint8_t>(i % 256), 0, 0);
  }
  View3dLimits limits;
  limits.max_sparse_points = 100;
  const std::string html = View3dSection(scene, limits);
  const std::string open = "<script type=\"application/json\" id=\"mvr-view3d-data\">";
  const size_t at = html.find(open);
  ASSERT_NE(at, std::string::npos);
  const size_t begin = at + open.size();
  const nlohmann::json d =
      nlohmann::json::parse(html.substr(begin, html.find("</script>", begin) - begin));
  EXPECT_EQ(d.at("sparse").at("n").get<int>(), 100);
  // 100 points of 3 float32: 1200 bytes, 1600 base64 characters; relative to the view's centre.
  EXPECT_EQ(d.at("sparse").at("pos").get<std::string>().size(), 1600u);
  EXPECT_EQ(d.at("sparse").at("rgb").get<std::string>().size(), 400u);
  EXPECT_LT(d.at("radius").get<double>(), 10.0);
}

}  // namespace
}  // namespace mvr::internal
