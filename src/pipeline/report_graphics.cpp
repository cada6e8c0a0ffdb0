#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "mvr/io/bitmap_io.h"
#include "mvr/pipeline/report.h"

namespace mvr {

std::string Base64Encode(const std::string& bytes) {
  static const char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t v = 0;
    for (size_t k = 0; k < 3; ++k) {
      v = v << 8 | (k < n ? static_cast<uint8_t>(bytes[i + k]) : 0u);
    }
    for (size_t k = 0; k < 4; ++k) {
      out += k <= n ? kAlphabet[(v >> (18 - 6 * k)) & 63] : '=';
    }
  }
  return out;
}

std::string ImageDataUri(const BitmapU8& image, int max_width, int* width, int* height) {
  MVR_CHECK(max_width > 0 && !image.empty());
  BitmapU8 scaled;
  const BitmapU8* shown = &image;
  if (image.width > max_width) {
    const int h = std::max(1, static_cast<int>(std::lround(static_cast<double>(image.height) *
                                                           max_width / image.width)));
    scaled = ResizeBitmap(image, max_width, h);
    shown = &scaled;
  }
  if (width) *width = shown->width;
  if (height) *height = shown->height;
  const std::string png = EncodeBitmap(*shown, ".png");
  const std::string jpeg = EncodeBitmap(*shown, ".jpg", 85);
  if (2 * jpeg.size() < png.size()) return "data:image/jpeg;base64," + Base64Encode(jpeg);
  return "data:image/png;base64," + Base64Encode(png);
}

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

namespace {

// "Nice" tick positions covering [lo, hi].
std::vector<double> Ticks(double lo, double hi, int target = 6) {
  std::vector<double> ticks;
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) ticks.push_back(t);
  return ticks;
}

}  // namespace

std::string SvgBarChart(const std::vector<std::string>& labels, const std::vector<double>& values,
                        const std::string& title, const std::string& unit,
                        const std::string& color) {
  const double label_width = 150, bar_width = 380, value_width = 110, row = 20, top = 28;
  const size_t n = std::min(labels.size(), values.size());
  double max_value = 0;
  for (size_t i = 0; i < n; ++i) {
    if (std::isfinite(values[i])) max_value = std::max(max_value, values[i]);
  }
  const double width = label_width + bar_width + value_width, height = top + row * n + 8;
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" "
      "viewBox=\"0 0 {0} {1}\" font-family=\"sans-serif\" font-size=\"12\">\n"
      "<text x=\"4\" y=\"16\" font-size=\"14\">{2}</text>\n",
      width, height, HtmlEscape(title));
  for (size_t i = 0; i < n; ++i) {
    const double y = top + row * i;
    const double v = std::isfinite(values[i]) ? std::max(values[i], 0.0) : 0.0;
    const double w = max_value > 0 ? bar_width * v / max_value : 0;
    // Values with 3 significant digits, and no exponent for counts people read.
    const std::string value =
        v >= 1000 || v == std::floor(v) ? fmt::format("{:.0f}", v) : fmt::format("{:.3g}", v);
    s += fmt::format(
        "<text x=\"{0}\" y=\"{1}\" text-anchor=\"end\">{2}</text>"
        "<rect x=\"{3}\" y=\"{4}\" width=\"{5:.1f}\" height=\"{6}\" fill=\"{7}\"/>"
        "<text x=\"{8:.1f}\" y=\"{1}\">{9} {10}</text>\n",
        label_width - 6, y + 14, HtmlEscape(labels[i]), label_width, y + 3, w, row - 6,
        HtmlEscape(color), label_width + w + 4, value, HtmlEscape(unit));
  }
  return s + "</svg>\n";
}

std::string SvgChart(const std::vector<ChartSeries>& series, const ChartOptions& o) {
  auto tx = [&](double v) { return o.log_x ? std::log10(std::max(v, 1e-300)) : v; };
  auto ty = [&](double v) { return o.log_y ? std::log10(std::max(v, 1e-300)) : v; };
  double x0 = std::numeric_limits<double>::max(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const ChartSeries& s : series) {
    for (const Eigen::Vector2d& p : s.points) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      x0 = std::min(x0, tx(p.x()));
      x1 = std::max(x1, tx(p.x()));
      y0 = std::min(y0, ty(p.y()));
      y1 = std::max(y1, ty(p.y()));
    }
  }
  if (x0 > x1) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-12) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-12) y0 -= 0.5, y1 += 0.5;
  const double padx = 0.05 * (x1 - x0), pady = 0.05 * (y1 - y0);
  x0 -= padx, x1 += padx, y0 -= pady, y1 += pady;
  const double left = 70, right = 20, top = 30, bottom = 50;
  double pw = o.width - left - right, ph = o.height - top - bottom;
  if (o.equal_aspect) {
    const double s = std::min(pw / (x1 - x0), ph / (y1 - y0));
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * pw / s, x1 = cx + 0.5 * pw / s;
    y0 = cy - 0.5 * ph / s, y1 = cy + 0.5 * ph / s;
  }
  auto px = [&](double v) { return left + (tx(v) - x0) / (x1 - x0) * pw; };
  auto py = [&](double v) { return top + (1.0 - (ty(v) - y0) / (y1 - y0)) * ph; };
  std::string s = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' viewBox='0 0 {} {}' "
      "font-family='sans-serif' font-size='11'>\n",
      o.width, o.height, o.width, o.height);
  s += fmt::format("<rect x='{}' y='{}' width='{}' height='{}' fill='#fafafa' stroke='#999'/>\n",
                   left, top, pw, ph);
  for (double t : Ticks(x0, x1)) {
    const double X = left + (t - x0) / (x1 - x0) * pw;
    s += fmt::format("<line x1='{:.1f}' y1='{}' x2='{:.1f}' y2='{}' stroke='#e3e3e3'/>", X, top, X,
                     top + ph);
    s += fmt::format("<text x='{:.1f}' y='{}' text-anchor='middle'>{:g}</text>\n", X, top + ph + 15,
                     o.log_x ? std::pow(10.0, t) : t);
  }
  for (double t : Ticks(y0, y1)) {
    const double Y = top + (1.0 - (t - y0) / (y1 - y0)) * ph;
    s += fmt::format("<line x1='{}' y1='{:.1f}' x2='{}' y2='{:.1f}' stroke='#e3e3e3'/>", left, Y,
                     left + pw, Y);
    s += fmt::format("<text x='{}' y='{:.1f}' text-anchor='end'>{:g}</text>\n", left - 5, Y + 4,
                     o.log_y ? std::pow(10.0, t) : t);
  }
  s += fmt::format(
      "<text x='{}' y='18' text-anchor='middle' font-size='13' font-weight='bold'>{}</text>\n",
      o.width / 2, HtmlEscape(o.title));
  s += fmt::format("<text x='{}' y='{}' text-anchor='middle'>{}</text>\n", left + pw / 2,
                   o.height - 12, HtmlEscape(o.x_label));
  s += fmt::format(
      "<text x='14' y='{}' text-anchor='middle' transform='rotate(-90 14 {})'>{}</text>\n",
      top + ph / 2, top + ph / 2, HtmlEscape(o.y_label));
  int legend_y = static_cast<int>(top) + 14;
  for (const ChartSeries& ser : series) {
    if (ser.connect && ser.points.size() > 1) {
      std::string pts;
      for (const auto& p : ser.points) {
        if (std::isfinite(p.x()) && std::isfinite(p.y()))
          pts += fmt::format("{:.1f},{:.1f} ", px(p.x()), py(p.y()));
      }
      s += fmt::format("<polyline points='{}' fill='none' stroke='{}' stroke-width='1.5'/>\n", pts,
                       ser.color);
    }
    if (ser.markers) {
      for (size_t i = 0; i < ser.points.size(); ++i) {
        const auto& p = ser.points[i];
        if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
        s += fmt::format("<circle cx='{:.1f}' cy='{:.1f}' r='3' fill='{}'>", px(p.x()), py(p.y()),
                         ser.color);
        if (i < ser.point_labels.size())
          s += "<title>" + HtmlEscape(ser.point_labels[i]) + "</title>";
        s += "</circle>\n";
      }
    }
    s += fmt::format("<rect x='{}' y='{}' width='10' height='10' fill='{}'/>", left + pw - 150,
                     legend_y - 9, ser.color);
    s += fmt::format("<text x='{}' y='{}'>{}</text>\n", left + pw - 135, legend_y,
                     HtmlEscape(ser.label));
    legend_y += 15;
  }
  s += "</svg>\n";
  return s;
}

std::string SvgCameraPaths(const std::vector<Eigen::Vector3d>& gt,
                           const std::vector<Eigen::Vector3d>& est) {
  // Project onto the plane of the two axes with the largest spread of the true centres.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& c : gt) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  const Eigen::Vector3d spread = gt.empty() ? Eigen::Vector3d(1, 1, 0) : Eigen::Vector3d(hi - lo);
  int a = 0, b = 1;
  if (spread[2] > spread[1] && spread[2] > spread[0]) {
    a = spread[0] > spread[1] ? 0 : 1;
    b = 2;
  } else if (spread[2] > std::min(spread[0], spread[1])) {
    a = spread[0] > spread[1] ? 0 : 1;
    b = 2;
  }
  const char* names = "xyz";
  ChartSeries t{"true cameras", "#1f77b4", {}, true, true, {}};
  ChartSeries e{"estimated (aligned)", "#d62728", {}, true, true, {}};
  for (const auto& c : gt) t.points.emplace_back(c[a], c[b]);
  for (const auto& c : est) e.points.emplace_back(c[a], c[b]);
  ChartOptions o;
  o.title = "Camera centres, top-down";
  o.x_label = std::string(1, names[a]);
  o.y_label = std::string(1, names[b]);
  o.equal_aspect = true;
  return SvgChart({t, e}, o);
}

BitmapU8 RenderPointCloud(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Matrix<uint8_t, 3, 1>>& colors,
                          const Camera& camera, const Rigid3d& cam_from_world, int r) {
  BitmapU8 img(camera.width, camera.height, 3, 24);
  std::vector<float> zbuf(static_cast<size_t>(camera.width) * camera.height,
                          std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = cam_from_world * points[i];
    if (p.z() <= 1e-9) continue;
    const Eigen::Vector2d xy = camera.ImgFromCam(p);
    const int cx = static_cast<int>(std::floor(xy.x())), cy = static_cast<int>(std::floor(xy.y()));
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        if (dx * dx + dy * dy > r * r) continue;
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= camera.width || y >= camera.height) continue;
        float& z = zbuf[static_cast<size_t>(y) * camera.width + x];
        if (p.z() >= z) continue;
        z = static_cast<float>(p.z());
        for (int c = 0; c < 3; ++c) img(x, y, c) = i < colors.size() ? colors[i][c] : 220;
      }
    }
  }
  return img;
}

Rigid3d ViewpointForPoints(const std::vector<Eigen::Vector3d>& points, const Camera& camera,
                           const Eigen::Vector3d& up_hint) {
  if (points.empty()) return Rigid3d();
  // Robust centre and size: the median and the 5-95% range of each axis.
  Eigen::Vector3d center, extent;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v;
    v.reserve(points.size());
    for (const auto& p : points) v.push_back(p[k]);
    std::sort(v.begin(), v.end());
    center[k] = v[v.size() / 2];
    extent[k] = v[v.size() * 95 / 100] - v[v.size() * 5 / 100];
  }
  const double radius = std::max(1e-9, 0.5 * extent.norm());
  const Eigen::Vector3d up = up_hint.norm() > 0 ? up_hint.normalized() : Eigen::Vector3d::UnitZ();
  Eigen::Vector3d side = up.unitOrthogonal();
  // From 35 degrees above the horizon, at a distance that frames the radius.
  const double fov =
      2.0 * std::atan(0.5 * std::min(camera.width, camera.height) / camera.MeanFocalLength());
  const double dist = 1.2 * radius / std::tan(0.5 * fov);
  const double elev = 35.0 * M_PI / 180.0;
  const Eigen::Vector3d eye = center + dist * (std::cos(elev) * side + std::sin(elev) * up);
  const Eigen::Vector3d z = (center - eye).normalized();
  const Eigen::Vector3d x = z.cross(up).normalized();  // image x to the right
  const Eigen::Vector3d y = z.cross(x);                // image y down
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  const Eigen::Quaterniond q(R);
  return Rigid3d(q.normalized(), -(q.normalized() * eye));
}

}  // namespace mvr
