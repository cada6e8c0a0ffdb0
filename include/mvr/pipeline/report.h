// The run report: report.json (machine-readable, every stage's time, peak memory, counts and
// errors against ground truth) and report.html (for people, one self-contained file: inline SVG
// charts, pictures inlined as data: URIs, and an interactive 3-D view with three.js inlined when
// Debian's libjs-three is installed; no network, no file beside it).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/bitmap.h"
#include "mvr/core/camera.h"
#include "mvr/core/rigid3.h"
#include "mvr/pipeline/stage.h"

namespace mvr {

// One series of a chart.
struct ChartSeries {
  std::string label;
  std::string color;  // CSS colour
  std::vector<Eigen::Vector2d> points;
  bool connect = true;                    // draw a polyline through the points
  bool markers = true;                    // draw a dot at each point
  std::vector<std::string> point_labels;  // optional, one per point (e.g. settings of a bench run)
};

struct ChartOptions {
  std::string title, x_label, y_label;
  int width = 640, height = 420;
  bool equal_aspect = false;  // same scale on both axes (maps, camera paths)
  bool log_x = false, log_y = false;
};

// A self-contained <svg> element.
std::string SvgChart(const std::vector<ChartSeries>& series, const ChartOptions& options);

// Horizontal bars, one per label, each with its value written beside it: stage times, the bins
// of a histogram. `unit` follows the values ("s", "points").
std::string SvgBarChart(const std::vector<std::string>& labels, const std::vector<double>& values,
                        const std::string& title, const std::string& unit,
                        const std::string& color = "#1f77b4");

// Top-down (x-z or x-y plane chosen by the largest spread) plot of true and estimated camera
// centres, the estimate already aligned to the truth.
std::string SvgCameraPaths(const std::vector<Eigen::Vector3d>& true_centers,
                           const std::vector<Eigen::Vector3d>& estimated_centers);

// Renders a coloured point cloud from a virtual camera as round splats with a z-buffer (dark
// background). Points behind the camera are skipped.
BitmapU8 RenderPointCloud(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Matrix<uint8_t, 3, 1>>& colors,
                          const Camera& camera, const Rigid3d& cam_from_world,
                          int splat_radius_px = 1);

// A camera looking at the centre of `points` from above and to the side (a "new viewpoint" for
// pictures of clouds and meshes), framing their bounding box.
Rigid3d ViewpointForPoints(const std::vector<Eigen::Vector3d>& points, const Camera& camera,
                           const Eigen::Vector3d& up_hint);

std::string HtmlEscape(const std::string& s);

// RFC 4648 base64 (with '=' padding).
std::string Base64Encode(const std::string& bytes);

// A picture for a self-contained page: the image scaled down to at most max_width pixels wide
// (never up), as a data: URI, PNG unless JPEG is less than half its size (photographs; drawings
// and renders on a plain background stay PNG). *width and *height receive the encoded size.
std::string ImageDataUri(const BitmapU8& image, int max_width, int* width = nullptr,
                         int* height = nullptr);

}  // namespace mvr
