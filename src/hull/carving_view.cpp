#include "carving_view.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"

namespace mvr::hull_internal {
namespace {

// Canvases of distorted cameras are limited to this many image sizes on each side of the image
// (strong distortion can send the border of the undistorted image very far away).
constexpr double kMaxCanvasMargin = 0.5;

void SetProjection(const Rigid3d& cam_from_world, double fx, double fy, double cx, double cy,
                   CarvingView* v) {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = fx;
  K(1, 1) = fy;
  K(0, 2) = cx;
  K(1, 2) = cy;
  const Eigen::Matrix<double, 3, 4> P = K * cam_from_world.ToMatrix();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) v->P[4 * r + c] = P(r, c);
  v->focal = 0.5 * (fx + fy);
}

// Labels of the undistorted canvas: each canvas pixel is object if its centre or one of its
// corners lands on an object pixel of the original mask (so thin parts are not lost in the
// resampling), unknown if its centre lands outside the original image, background otherwise.
// certain_labels: object only if the centre and all four corners land on object pixels.
void BuildUndistortedCanvas(const HullView& view, CarvingView* v) {
  const Camera& cam = view.camera;
  const int W = cam.width, H = cam.height;
  const double fx = cam.FocalLengthX(), fy = cam.FocalLengthY();
  const double cx = cam.PrincipalPointX(), cy = cam.PrincipalPointY();
  // Bounds of the undistorted image border, in pinhole pixels.
  double xmin = std::numeric_limits<double>::max(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  auto add_border_point = [&](double x, double y) {
    const Eigen::Vector2d n = cam.CamFromImg(Eigen::Vector2d(x, y));
    if (!n.allFinite()) return;
    const double px = fx * n.x() + cx, py = fy * n.y() + cy;
    xmin = std::min(xmin, px);
    xmax = std::max(xmax, px);
    ymin = std::min(ymin, py);
    ymax = std::max(ymax, py);
  };
  for (int x = 0; x <= W; ++x) {
    add_border_point(x, 0);
    add_border_point(x, H);
  }
  for (int y = 0; y <= H; ++y) {
    add_border_point(0, y);
    add_border_point(W, y);
  }
  xmin = std::max(std::floor(xmin), -kMaxCanvasMargin * W);
  ymin = std::max(std::floor(ymin), -kMaxCanvasMargin * H);
  xmax = std::min(std::ceil(xmax), (1.0 + kMaxCanvasMargin) * W);
  ymax = std::min(std::ceil(ymax), (1.0 + kMaxCanvasMargin) * H);
  if (!(xmax > xmin) || !(ymax > ymin)) {
    xmin = 0;
    ymin = 0;
    xmax = W;
    ymax = H;
  }
  v->width = static_cast<int>(xmax - xmin);
  v->height = static_cast<int>(ymax - ymin);
  const double ccx = cx - xmin, ccy = cy - ymin;  // principal point on the canvas
  SetProjection(view.cam_from_world, fx, fy, ccx, ccy, v);

  const int CW = v->width, CH = v->height;
  // Original-image pixel hit by a canvas position, or -1 outside the image.
  auto source_pixel = [&](double xc, double yc) -> int {
    const Eigen::Vector3d ray((xc - ccx) / fx, (yc - ccy) / fy, 1.0);
    const Eigen::Vector2d p = cam.ImgFromCam(ray);
    if (!(p.x() >= 0 && p.x() < W && p.y() >= 0 && p.y() < H)) return -1;
    return static_cast<int>(p.y()) * W + static_cast<int>(p.x());
  };
  auto is_object = [&](int idx) { return idx >= 0 && view.silhouette.data[idx] != 0; };
  // Object flags at the canvas pixel corners, one row at a time.
  std::vector<uint8_t> corner_above(CW + 1), corner_below(CW + 1);
  for (int x = 0; x <= CW; ++x) corner_above[x] = is_object(source_pixel(x, 0));
  v->labels.assign(static_cast<size_t>(CW) * CH, kBackground);
  v->certain_labels.assign(static_cast<size_t>(CW) * CH, kBackground);
  for (int y = 0; y < CH; ++y) {
    for (int x = 0; x <= CW; ++x) corner_below[x] = is_object(source_pixel(x, y + 1));
    for (int x = 0; x < CW; ++x) {
      const int centre = source_pixel(x + 0.5, y + 0.5);
      const bool c = is_object(centre);
      const int corners =
          corner_above[x] + corner_above[x + 1] + corner_below[x] + corner_below[x + 1];
      const uint8_t other = centre < 0 ? kUnknown : kBackground;
      const size_t i = static_cast<size_t>(y) * CW + x;
      v->labels[i] = c || corners > 0 ? kObject : other;           // possibly object
      v->certain_labels[i] = c && corners == 4 ? kObject : other;  // certainly object
    }
    std::swap(corner_above, corner_below);
  }
}

}  // namespace

float CarvingView::SignedDistanceAt(double x, double y) const {
  // Sample positions are pixel centres (i + 0.5, j + 0.5); clamped to the outermost ones.
  if (field_width < 2 || field_height < 2) {
    const int i = std::clamp(static_cast<int>(x), 0, field_width - 1);
    const int j = std::clamp(static_cast<int>(y), 0, field_height - 1);
    return signed_distance[static_cast<size_t>(j) * field_width + i];
  }
  const float u = std::clamp(static_cast<float>(x) - 0.5f, 0.0f, field_width - 1.0f);
  const float w = std::clamp(static_cast<float>(y) - 0.5f, 0.0f, field_height - 1.0f);
  const int i0 = std::min(static_cast<int>(u), field_width - 2);
  const int j0 = std::min(static_cast<int>(w), field_height - 2);
  const float a = u - i0, b = w - j0;
  const float* row0 = signed_distance.data() + static_cast<size_t>(j0) * field_width + i0;
  const float* row1 = row0 + field_width;
  const float top = row0[0] + a * (row0[1] - row0[0]);
  const float bottom = row1[0] + a * (row1[1] - row1[0]);
  return top + b * (bottom - top);
}

CarvingView PrepareCarvingView(const HullView& view, OutsideImage outside_image) {
  const Camera& cam = view.camera;
  MVR_CHECK_MSG(view.silhouette.width == cam.width && view.silhouette.height == cam.height &&
                    view.silhouette.channels == 1,
                "silhouette of " + view.name + " does not match its camera");
  CarvingView v;
  v.name = view.name;
  v.outside_image = outside_image;
  v.center = view.cam_from_world.Center();
  v.has_distortion = cam.HasDistortion();
  if (v.has_distortion) {
    BuildUndistortedCanvas(view, &v);
    v.field_width = cam.width;
    v.field_height = cam.height;
    v.camera = cam;
    v.cam_from_world = view.cam_from_world;
    v.field_labels.resize(view.silhouette.data.size());
    for (size_t i = 0; i < v.field_labels.size(); ++i)
      v.field_labels[i] = view.silhouette.data[i] != 0 ? kObject : kBackground;
  } else {
    v.width = cam.width;
    v.height = cam.height;
    SetProjection(view.cam_from_world, cam.FocalLengthX(), cam.FocalLengthY(),
                  cam.PrincipalPointX(), cam.PrincipalPointY(), &v);
    v.labels.resize(view.silhouette.data.size());
    for (size_t i = 0; i < v.labels.size(); ++i)
      v.labels[i] = view.silhouette.data[i] != 0 ? kObject : kBackground;
    v.field_width = v.width;
    v.field_height = v.height;
  }
  const int W = v.width, H = v.height;
  const bool unknown_is_background = outside_image == OutsideImage::kBackground;

  // Integral images of background pixels, object statistics.
  auto integrate = [&](const std::vector<uint8_t>& labels, std::vector<uint32_t>* integral) {
    integral->assign(static_cast<size_t>(W + 1) * (H + 1), 0);
    for (int y = 0; y < H; ++y) {
      uint32_t row_sum = 0;
      const uint8_t* lab = labels.data() + static_cast<size_t>(y) * W;
      const uint32_t* above = integral->data() + static_cast<size_t>(y) * (W + 1);
      uint32_t* out = integral->data() + static_cast<size_t>(y + 1) * (W + 1);
      for (int x = 0; x < W; ++x) {
        row_sum += lab[x] == kBackground || (unknown_is_background && lab[x] == kUnknown);
        out[x + 1] = above[x + 1] + row_sum;
      }
    }
  };
  integrate(v.labels, &v.background_integral);
  if (!v.certain_labels.empty()) {
    integrate(v.certain_labels, &v.uncertain_integral);
    v.certain_labels.clear();
    v.certain_labels.shrink_to_fit();
  }
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      if (v.labels[static_cast<size_t>(y) * W + x] != kObject) continue;
      ++v.num_object_pixels;
      v.object_x0 = v.num_object_pixels == 1 ? x : std::min(v.object_x0, x);
      v.object_x1 = std::max(v.object_x1, x);
      v.object_y0 = v.num_object_pixels == 1 ? y : std::min(v.object_y0, y);
      v.object_y1 = std::max(v.object_y1, y);
      bool border = x == 0 || y == 0 || x == W - 1 || y == H - 1;
      if (!border) {
        const size_t i = static_cast<size_t>(y) * W + x;
        border = v.labels[i - 1] == kUnknown || v.labels[i + 1] == kUnknown ||
                 v.labels[i - W] == kUnknown || v.labels[i + W] == kUnknown;
      }
      v.object_touches_border |= border;
    }
  }

  return v;
}

void ComputeSignedDistance(double max_distance_px, CarvingView* v) {
  const int W = v->field_width, H = v->field_height;
  const std::vector<uint8_t>& labels = v->has_distortion ? v->field_labels : v->labels;
  const bool unknown_is_background = v->outside_image == OutsideImage::kBackground;
  // Only the rectangle around the inside pixels grown by max_distance_px matters: every pixel
  // outside it is farther than that from the inside.
  int x0 = W, x1 = -1, y0 = H, y1 = -1;
  for (int y = 0; y < H; ++y) {
    const uint8_t* row = labels.data() + static_cast<size_t>(y) * W;
    int first = -1, last = -1;
    for (int x = 0; x < W; ++x) {
      const bool in = row[x] == kObject || (row[x] == kUnknown && !unknown_is_background);
      if (in) {
        if (first < 0) first = x;
        last = x;
      }
    }
    if (first < 0) continue;
    x0 = std::min(x0, first);
    x1 = std::max(x1, last);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  }
  const float far = static_cast<float>(std::min(max_distance_px, 1e6));
  v->signed_distance.assign(static_cast<size_t>(W) * H, -far);
  if (x1 < 0) return;  // no inside pixel
  const int m = static_cast<int>(std::ceil(std::min(max_distance_px, 1e6))) + 1;
  x0 = std::max(0, x0 - m);
  y0 = std::max(0, y0 - m);
  x1 = std::min(W - 1, x1 + m);
  y1 = std::min(H - 1, y1 + m);
  const int RW = x1 - x0 + 1, RH = y1 - y0 + 1;
  // Distance to the nearest pixel centre of the other side, less half a pixel (the outline runs
  // between the two centres), clamped to +-far.
  cv::Mat inside(RH, RW, CV_8U), outside(RH, RW, CV_8U);
  for (int y = 0; y < RH; ++y) {
    uint8_t* in_row = inside.ptr<uint8_t>(y);
    uint8_t* out_row = outside.ptr<uint8_t>(y);
    const uint8_t* lab = labels.data() + static_cast<size_t>(y + y0) * W + x0;
    for (int x = 0; x < RW; ++x) {
      const bool in = lab[x] == kObject || (lab[x] == kUnknown && !unknown_is_background);
      in_row[x] = in ? 255 : 0;
      out_row[x] = in ? 0 : 255;
    }
  }
  cv::Mat dist_in, dist_out;
  cv::distanceTransform(inside, dist_in, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  cv::distanceTransform(outside, dist_out, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  for (int y = 0; y < RH; ++y) {
    float* out = v->signed_distance.data() + static_cast<size_t>(y + y0) * W + x0;
    const uint8_t* in_row = inside.ptr<uint8_t>(y);
    const float* din = dist_in.ptr<float>(y);
    const float* dout = dist_out.ptr<float>(y);
    for (int x = 0; x < RW; ++x) {
      const bool in = in_row[x] != 0;
      const float d = std::min((in ? din[x] : dout[x]) - 0.5f, far);
      out[x] = in ? d : -d;
    }
  }
}

namespace {

using Polygon = std::vector<Eigen::Vector3d>;

// Clips a convex polyhedron (its faces) by the half-space n.x + d >= 0.
void ClipPolyhedron(const Eigen::Vector3d& n, double d, double eps, std::vector<Polygon>* faces) {
  std::vector<Polygon> out;
  std::vector<Eigen::Vector3d> cap;
  for (const Polygon& face : *faces) {
    Polygon clipped;
    const size_t m = face.size();
    for (size_t i = 0; i < m; ++i) {
      const Eigen::Vector3d& a = face[i];
      const Eigen::Vector3d& b = face[(i + 1) % m];
      const double da = n.dot(a) + d, db = n.dot(b) + d;
      if (da >= -eps) clipped.push_back(a);
      if ((da >= -eps) != (db >= -eps)) {
        const double t = da / (da - db);
        const Eigen::Vector3d p = a + t * (b - a);
        clipped.push_back(p);
        cap.push_back(p);
      } else if (std::abs(da) <= eps) {
        cap.push_back(a);
      }
    }
    if (clipped.size() >= 3) out.push_back(std::move(clipped));
  }
  if (cap.size() >= 3) {
    // Order the cap's points by angle around their centroid in the plane.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : cap) c += p;
    c /= cap.size();
    const Eigen::Vector3d u = n.unitOrthogonal(), w = n.normalized().cross(u);
    std::sort(cap.begin(), cap.end(), [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      return std::atan2((a - c).dot(w), (a - c).dot(u)) <
             std::atan2((b - c).dot(w), (b - c).dot(u));
    });
    Polygon unique;
    for (const auto& p : cap) {
      if (unique.empty() || (p - unique.back()).norm() > eps) unique.push_back(p);
    }
    if (unique.size() >= 3 && (unique.front() - unique.back()).norm() <= eps) unique.pop_back();
    if (unique.size() >= 3) out.push_back(std::move(unique));
  }
  *faces = std::move(out);
}

}  // namespace

bool SilhouetteBoundingBox(const std::vector<CarvingView>& views, Eigen::AlignedBox3d* box,
                           bool* bounded) {
  if (bounded) *bounded = false;
  box->setEmpty();
  if (views.empty()) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : views) mean += v.center;
  mean /= views.size();
  double spread = 0;
  for (const auto& v : views) spread = std::max(spread, (v.center - mean).norm());
  if (!(spread > 0)) spread = 1.0;
  const double R = 100.0 * spread;
  const double eps = 1e-9 * R;

  // Start from a cube of half-size R around the cameras.
  std::vector<Polygon> faces;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      Polygon f;
      const double s = side ? R : -R;
      const double corners[4][2] = {{-R, -R}, {R, -R}, {R, R}, {-R, R}};
      for (const auto& c : corners) {
        Eigen::Vector3d p;
        p[axis] = s;
        p[a1] = c[0];
        p[a2] = c[1];
        f.push_back(mean + p);
      }
      faces.push_back(f);
    }
  }
  for (const CarvingView& v : views) {
    if (v.num_object_pixels == 0) return false;
    const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> P(v.P);
    std::vector<Eigen::Vector4d> planes;  // a . (X, 1) >= 0
    planes.push_back(P.row(2).transpose());
    if (!(v.object_touches_border && v.outside_image == OutsideImage::kUnknown)) {
      // The object pixels cover [x0, x1 + 1] x [y0, y1 + 1]; one pixel of margin on every side.
      const double x0 = v.object_x0 - 1.0, x1 = v.object_x1 + 2.0;
      const double y0 = v.object_y0 - 1.0, y1 = v.object_y1 + 2.0;
      planes.push_back((P.row(0) - x0 * P.row(2)).transpose());
      planes.push_back((x1 * P.row(2) - P.row(0)).transpose());
      planes.push_back((P.row(1) - y0 * P.row(2)).transpose());
      planes.push_back((y1 * P.row(2) - P.row(1)).transpose());
    }
    for (const Eigen::Vector4d& a : planes) {
      const double norm = a.head<3>().norm();
      if (!(norm > 0)) continue;
      ClipPolyhedron(a.head<3>() / norm, a[3] / norm, eps, &faces);
      if (faces.empty()) return false;
    }
  }
  for (const Polygon& f : faces)
    for (const auto& p : f) box->extend(p);
  if (box->isEmpty()) return false;
  if (bounded) {
    const Eigen::Vector3d lo = mean - Eigen::Vector3d::Constant(R * (1 - 1e-6));
    const Eigen::Vector3d hi = mean + Eigen::Vector3d::Constant(R * (1 - 1e-6));
    *bounded = (box->min().array() > lo.array()).all() && (box->max().array() < hi.array()).all();
  }
  return true;
}

}  // namespace mvr::hull_internal
