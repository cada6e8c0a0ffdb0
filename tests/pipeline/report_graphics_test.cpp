#include <gtest/gtest.h>

#include "mvr/core/random.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/pipeline/report.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(ReportGraphics, Base64MatchesRfc4648AndRoundTrips) {
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foob"), "Zm9vYg==");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  Rng rng(1);
  for (const int n : {1, 2, 3, 100, 1001}) {
    std::string bytes;
    for (int i = 0; i < n; ++i) bytes += static_cast<char>(rng.UniformInt(0, 255));
    std::string back;
    ASSERT_TRUE(test::Base64Decode(Base64Encode(bytes), &back));
    EXPECT_EQ(back, bytes);
  }
}

// The data URI's image decoded: its media type, and the bitmap.
BitmapU8 DecodeDataUri(const std::string& uri, std::string* type) {
  const size_t comma = uri.find(";base64,");
  EXPECT_EQ(uri.rfind("data:image/", 0), 0u);
  EXPECT_NE(comma, std::string::npos);
  *type = uri.substr(5, comma - 5);
  std::string bytes;
  EXPECT_TRUE(test::Base64Decode(uri.substr(comma + 8), &bytes));
  return DecodeBitmap(bytes, "data uri", 3);
}

TEST(ReportGraphics, ImageDataUriScalesDownAndPicksTheFormat) {
  // A photograph-like image (texture and noise) shrinks to the width asked and goes as JPEG.
  BitmapU8 photo(2000, 1000, 3);
  Rng rng(2);
  for (int y = 0; y < photo.height; ++y) {
    for (int x = 0; x < photo.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double v = 128 + 60 * std::sin(x * 0.05 + c) * std::cos(y * 0.03) + rng.Normal(0, 12);
        photo(x, y, c) = static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
      }
    }
  }
  int w = 0, h = 0;
  std::string type;
  const std::string uri = ImageDataUri(photo, 500, &w, &h);
  EXPECT_EQ(w, 500);
  EXPECT_EQ(h, 250);
  BitmapU8 back = DecodeDataUri(uri, &type);
  EXPECT_EQ(type, "image/jpeg");
  EXPECT_EQ(back.width, 500);
  EXPECT_EQ(back.height, 250);
  EXPECT_LT(uri.size(), 200'000u);
  // The picture's content survives: a pixel is near the mean of the block it stands for.
  double block = 0;
  for (int y = 400; y < 404; ++y)
    for (int x = 800; x < 804; ++x) block += photo(x, y, 1);
  EXPECT_NEAR(back(200, 100, 1), block / 16, 25);

  // A render on a plain background stays PNG, exact; a small picture is not scaled up.
  BitmapU8 render(300, 200, 3, 20);
  for (int i = 0; i < 40; ++i) render(7 * i, 4 * i, 0) = 250;
  const std::string png_uri = ImageDataUri(render, 640, &w, &h);
  EXPECT_EQ(w, 300);
  EXPECT_EQ(h, 200);
  back = DecodeDataUri(png_uri, &type);
  EXPECT_EQ(type, "image/png");
  EXPECT_EQ(back.data, render.data);
}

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
