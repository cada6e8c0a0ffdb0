#include "mvr/stereo/rectification.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/core/string_util.h"
#include "mvr/io/line_reader.h"

namespace mvr {

void RectificationOptions::Check() const {
  MVR_CHECK_OPTION(scale > 0 && scale <= 8, "scale", "must be in (0, 8]");
}

void DisparityRangeOptions::Check() const {
  MVR_CHECK_OPTION(quantile >= 0 && quantile < 0.5, "quantile", "must be in [0, 0.5)");
  MVR_CHECK_OPTION(margin_fraction >= 0, "margin_fraction", "must be >= 0");
  MVR_CHECK_OPTION(margin_pixels >= 0, "margin_pixels", "must be >= 0");
  MVR_CHECK_OPTION(min_points >= 1, "min_points", "must be >= 1");
}

namespace {

// "[a b c; d e f; g h i]" -> 9 numbers.
bool ParseMatrix3(const std::string& text, double* m) {
  std::string t;
  for (char c : text) t.push_back(c == '[' || c == ']' || c == ';' || c == ',' ? ' ' : c);
  const std::vector<std::string> tokens = Split(t, " \t");
  if (tokens.size() != 9) return false;
  for (int i = 0; i < 9; ++i) {
    if (!ParseDouble(tokens[i], &m[i])) return false;
  }
  return true;
}

}  // namespace

StereoCalibration ReadStereoCalibration(const std::string& path, int* ndisp) {
  LineReader reader(path);
  StereoCalibration c;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  c.cx = c.cy = nan;
  double cx1 = nan;
  bool has_doffs = false;
  std::string line;
  while (reader.NextData(&line)) {
    std::string key, value;
    const size_t eq = line.find('=');
    if (eq != std::string::npos) {
      key = Trim(line.substr(0, eq));
      value = Trim(line.substr(eq + 1));
    } else {
      const std::vector<std::string> t = Split(line, " \t");
      if (t.size() != 2) reader.Fail("line", "expected 'key=value' or 'key value'");
      key = t[0];
      value = t[1];
    }
    key = ToLower(key);
    if (key == "cam0" || key == "cam1") {
      double m[9];
      if (!ParseMatrix3(value, m))
        reader.Fail(key, "expected a 3x3 matrix [f 0 cx; 0 f cy; 0 0 1]");
      // Middlebury puts the centre of the first pixel at 0; COLMAP at 0.5.
      if (key == "cam0") {
        c.focal = m[0];
        c.cx = m[2] + 0.5;
        c.cy = m[5] + 0.5;
      } else {
        cx1 = m[2] + 0.5;
      }
    } else if (key == "focal" || key == "f" || key == "cx" || key == "cy" || key == "baseline" ||
               key == "doffs" || key == "ndisp") {
      const double v = reader.ParseDouble(value, key);
      if (key == "focal" || key == "f") c.focal = v;
      if (key == "cx") c.cx = v;
      if (key == "cy") c.cy = v;
      if (key == "baseline") c.baseline = v;
      if (key == "doffs") {
        c.doffs = v;
        has_doffs = true;
      }
      if (key == "ndisp" && ndisp) *ndisp = static_cast<int>(std::lround(v));
    }
    // Other keys (width, height, vmin, ...) are ignored.
  }
  if (!has_doffs && std::isfinite(cx1) && std::isfinite(c.cx)) c.doffs = cx1 - c.cx;
  if (!(c.focal > 0)) throw InputError(path, 0, "focal", "missing or not positive");
  if (!(c.baseline > 0)) throw InputError(path, 0, "baseline", "missing or not positive");
  return c;
}

StereoCalibration CalibrationOfRectifiedPair(const Camera& left, const Rigid3d& left_from_world,
                                             const Camera& right, const Rigid3d& right_from_world,
                                             double baseline) {
  StereoCalibration c;
  c.focal = left.MeanFocalLength();
  c.cx = left.PrincipalPointX();
  c.cy = left.PrincipalPointY();
  c.doffs = right.PrincipalPointX() - left.PrincipalPointX();
  c.baseline =
      baseline > 0 ? baseline : (right_from_world.Center() - left_from_world.Center()).norm();
  return c;
}

bool RectifiedStereoPair::RectifiedFromOriginal(int view, const Eigen::Vector2d& pixel,
                                                Eigen::Vector2d* out) const {
  const Camera& original = view == 0 ? left_original : right_original;
  const Camera& rect = view == 0 ? left_camera : right_camera;
  const Eigen::Matrix3d& R = view == 0 ? left_rect_from_cam : right_rect_from_cam;
  const Eigen::Vector2d n = original.CamFromImg(pixel);
  const Eigen::Vector3d ray = R * Eigen::Vector3d(n.x(), n.y(), 1.0);
  if (ray.z() <= 1e-12) return false;
  *out = rect.ImgFromCam(ray);
  return true;
}

namespace {

// Warps `image` of camera `original` into the rectified view (camera `rect`, rotation
// rect_from_cam) of size w x h.
BitmapU8 Warp(const BitmapU8& image, const Camera& original, const Camera& rect,
              const Eigen::Matrix3d& rect_from_cam, int w, int h) {
  if (image.empty()) return BitmapU8();
  cv::Mat map_x(h, w, CV_32F), map_y(h, w, CV_32F);
  const Eigen::Matrix3d cam_from_rect = rect_from_cam.transpose();
  const double f = rect.FocalLengthX(), cx = rect.PrincipalPointX(), cy = rect.PrincipalPointY();
  ParallelForRange(0, h, 16, [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y) {
      float* mx = map_x.ptr<float>(static_cast<int>(y));
      float* my = map_y.ptr<float>(static_cast<int>(y));
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3d ray =
            cam_from_rect * Eigen::Vector3d((x + 0.5 - cx) / f, (y + 0.5 - cy) / f, 1.0);
        if (ray.z() <= 1e-12) {
          mx[x] = my[x] = -1e6f;
          continue;
        }
        const Eigen::Vector2d p = original.ImgFromCam(ray);
        // OpenCV puts the centre of the first pixel at 0.
        mx[x] = static_cast<float>(p.x() - 0.5);
        my[x] = static_cast<float>(p.y() - 0.5);
      }
    }
  });
  const int type = CV_8UC(image.channels);
  const cv::Mat src(image.height, image.width, type, const_cast<uint8_t*>(image.data.data()));
  BitmapU8 out(w, h, image.channels);
  cv::Mat dst(h, w, type, out.data.data());
  cv::remap(src, dst, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  MVR_CHECK(dst.data == out.data.data());
  return out;
}

}  // namespace

RectifiedStereoPair RectifyStereoPair(const Camera& camera1, const Rigid3d& cam1_from_world,
                                      const BitmapU8& image1, const Camera& camera2,
                                      const Rigid3d& cam2_from_world, const BitmapU8& image2,
                                      const RectificationOptions& options) {
  options.Check();
  RectifiedStereoPair r;
  const Eigen::Vector3d c1 = cam1_from_world.Center(), c2 = cam2_from_world.Center();
  const double baseline = (c2 - c1).norm();
  const double extent = std::max({1.0, c1.norm(), c2.norm()});
  if (!(baseline > 1e-9 * extent)) {
    r.message = "the camera centres coincide (no baseline)";
    return r;
  }
  // The left view is the camera the other one lies to the right of.
  const Eigen::Vector3d x1 = cam1_from_world.rotation.conjugate() * Eigen::Vector3d::UnitX();
  r.swapped = (c2 - c1).dot(x1) < 0;
  const Camera& cam_l = r.swapped ? camera2 : camera1;
  const Camera& cam_r = r.swapped ? camera1 : camera2;
  const Rigid3d& l_from_w = r.swapped ? cam2_from_world : cam1_from_world;
  const Rigid3d& r_from_w = r.swapped ? cam1_from_world : cam2_from_world;
  const BitmapU8& img_l = r.swapped ? image2 : image1;
  const BitmapU8& img_r = r.swapped ? image1 : image2;

  const Eigen::Vector3d cl = l_from_w.Center(), cr = r_from_w.Center();
  const Eigen::Vector3d ex = (cr - cl).normalized();
  const Eigen::Vector3d zl = l_from_w.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d zr = r_from_w.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d ez = zl + zr;
  ez -= ez.dot(ex) * ex;
  if (ez.norm() < 1e-6) {
    r.message = "the cameras look along the baseline";
    return r;
  }
  ez.normalize();
  const Eigen::Vector3d ey = ez.cross(ex);
  Eigen::Matrix3d rect_from_world;
  rect_from_world.row(0) = ex.transpose();
  rect_from_world.row(1) = ey.transpose();
  rect_from_world.row(2) = ez.transpose();
  r.left_rect_from_cam = rect_from_world * l_from_w.rotation.toRotationMatrix().transpose();
  r.right_rect_from_cam = rect_from_world * r_from_w.rotation.toRotationMatrix().transpose();

  const int w = std::max(1, static_cast<int>(std::lround(camera1.width * options.scale)));
  const int h = std::max(1, static_cast<int>(std::lround(camera1.height * options.scale)));
  const double f = 0.5 * (camera1.MeanFocalLength() + camera2.MeanFocalLength()) * options.scale;
  // Centre each rectified image on its camera's principal ray; one row for both.
  auto centre_ray = [](const Camera& cam, const Eigen::Matrix3d& R, Eigen::Vector3d* ray) {
    const Eigen::Vector2d n =
        cam.CamFromImg(Eigen::Vector2d(cam.PrincipalPointX(), cam.PrincipalPointY()));
    *ray = R * Eigen::Vector3d(n.x(), n.y(), 1.0);
    return ray->z() > 0.1 * ray->norm();
  };
  Eigen::Vector3d rl, rr;
  if (!centre_ray(cam_l, r.left_rect_from_cam, &rl) ||
      !centre_ray(cam_r, r.right_rect_from_cam, &rr)) {
    r.message = "a camera looks too far away from the common viewing direction (> 84 degrees)";
    return r;
  }
  const double cx_l = 0.5 * w - f * rl.x() / rl.z();
  const double cx_r = 0.5 * w - f * rr.x() / rr.z();
  const double cy = 0.5 * h - 0.5 * f * (rl.y() / rl.z() + rr.y() / rr.z());
  r.left_camera = Camera::Create(1, CameraModelId::kPinhole, f, w, h);
  r.left_camera.SetPrincipalPoint(cx_l, cy);
  r.right_camera = Camera::Create(2, CameraModelId::kPinhole, f, w, h);
  r.right_camera.SetPrincipalPoint(cx_r, cy);
  const Eigen::Quaterniond q(rect_from_world);
  r.left_from_world = Rigid3d(q, -(rect_from_world * cl));
  r.right_from_world = Rigid3d(q, -(rect_from_world * cr));
  r.left_original = cam_l;
  r.right_original = cam_r;
  r.calibration.focal = f;
  r.calibration.cx = cx_l;
  r.calibration.cy = cy;
  r.calibration.baseline = (cr - cl).norm();
  r.calibration.doffs = cx_r - cx_l;
  r.left = Warp(img_l, cam_l, r.left_camera, r.left_rect_from_cam, w, h);
  r.right = Warp(img_r, cam_r, r.right_camera, r.right_rect_from_cam, w, h);
  r.success = true;
  return r;
}

DisparityRange DisparityRangeFromPoints(const std::vector<Eigen::Vector3d>& points,
                                        const Camera& left, const Rigid3d& left_from_world,
                                        const Camera& right, const Rigid3d& right_from_world,
                                        const DisparityRangeOptions& options) {
  options.Check();
  DisparityRange range;
  std::vector<double> d;
  d.reserve(points.size());
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d pl = left_from_world * p, pr = right_from_world * p;
    if (pl.z() <= 0 || pr.z() <= 0) continue;
    const Eigen::Vector2d xl = left.ImgFromCam(pl), xr = right.ImgFromCam(pr);
    if (xl.x() < 0 || xl.y() < 0 || xl.x() > left.width || xl.y() > left.height) continue;
    if (xr.x() < 0 || xr.y() < 0 || xr.x() > right.width || xr.y() > right.height) continue;
    d.push_back(xl.x() - xr.x());
  }
  range.num_points = d.size();
  if (static_cast<int>(d.size()) < options.min_points) return range;
  std::sort(d.begin(), d.end());
  const size_t drop = static_cast<size_t>(options.quantile * d.size());
  const double lo = d[drop], hi = d[d.size() - 1 - drop];
  const double margin =
      std::max<double>(options.margin_pixels, options.margin_fraction * (hi - lo));
  range.min_seen = lo;
  range.max_seen = hi;
  range.min_disparity = static_cast<int>(std::floor(lo - margin));
  range.num_disparities = static_cast<int>(std::ceil(hi + margin)) - range.min_disparity + 1;
  range.valid = true;
  return range;
}

}  // namespace mvr
