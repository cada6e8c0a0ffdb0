#include <gtest/gtest.h>

#include "mvr/pipeline/report.h"

namespace mvr {
namespace {

TEST(ReportGraphics, SvgChartHasSeriesLabelsAndEscapes) {
  ChartSeries a{"ours <fast>", "#f00", {{1, 2}, {2, 3}, {3, 1}}, true, true, {"p1", "p2", "p3"}};
  ChartOptions o;
  o.title = "time & error";
  const std::string svg = SvgChart({a}, o);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("ours &lt;fast&gt;"), std::string::npos);
  EXPECT_NE(svg.find("time &amp; error"), std::string::npos);
  EXPECT_NE(svg.find("<polyline"), std::string::npos);
  EXPECT_EQ(std::count(svg.begin(), svg.end(), '\n') > 5, true);
  size_t circles = 0;
  for (size_t p = svg.find("<circle"); p != std::string::npos; p = svg.find("<circle", p + 1))
    ++circles;
  EXPECT_EQ(circles, 3u);
  // Non-finite points are dropped, not drawn at NaN.
  ChartSeries b{"nan", "#00f", {{1, NAN}, {INFINITY, 2}}, true, true, {}};
  EXPECT_EQ(SvgChart({b}, o).find("nan,"), std::string::npos);
}

TEST(ReportGraphics, BarChartBarsAreProportionalToTheValues) {
  const std::string svg = SvgBarChart({"sparse <1>", "hull"}, {2.0, 8.0}, "time & bars", "s");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("sparse &lt;1&gt;"), std::string::npos);
  EXPECT_NE(svg.find("time &amp; bars"), std::string::npos);
  std::vector<double> widths;
  for (size_t p = svg.find("<rect"); p != std::string::npos; p = svg.find("<rect", p + 1)) {
    const size_t w = svg.find("width=\"", p) + 7;
    widths.push_back(std::stod(svg.substr(w, svg.find('"', w) - w)));
  }
  ASSERT_EQ(widths.size(), 2u);
  EXPECT_GT(widths[1], 100);
  EXPECT_NEAR(widths[0] / widths[1], 0.25, 1e-3);
  EXPECT_NE(svg.find(">8 s<"), std::string::npos);
}

TEST(ReportGraphics, PointCloudRendersAtTheProjectedPixel) {
  Camera cam = Camera::Create(1, CameraModelId::kSimplePinhole, 100, 64, 48);
  const Rigid3d cam_from_world;  // identity: world = camera
  const std::vector<Eigen::Vector3d> pts = {{0.1, 0.05, 1.0}, {0.1, 0.05, 2.0}};
  const std::vector<Eigen::Matrix<uint8_t, 3, 1>> colors = {{255, 0, 0}, {0, 255, 0}};
  const BitmapU8 img = RenderPointCloud(pts, colors, cam, cam_from_world, 0);
  // (0.1, 0.05, 1) projects to (42, 29): the nearer red point wins the z-test over the green one
  // (which projects to (37, 26.5)).
  EXPECT_EQ(img(42, 29, 0), 255);
  EXPECT_EQ(img(37, 26, 1), 255);
  EXPECT_EQ(img(0, 0, 0), 24);
}

TEST(ReportGraphics, ViewpointSeesAllPoints) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 100; ++i) pts.emplace_back(i % 10, i / 10, 0.1 * (i % 3));
  Camera cam = Camera::Create(1, CameraModelId::kSimplePinhole, 300, 320, 240);
  const Rigid3d pose = ViewpointForPoints(pts, cam, Eigen::Vector3d::UnitZ());
  int inside = 0;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = pose * p;
    if (q.z() <= 0) continue;
    const Eigen::Vector2d xy = cam.ImgFromCam(q);
    inside += xy.x() >= 0 && xy.y() >= 0 && xy.x() < 320 && xy.y() < 240;
  }
  EXPECT_GE(inside, 95);
}

}  // namespace
}  // namespace mvr
