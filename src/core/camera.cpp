#include "mvr/core/camera.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "mvr/core/string_util.h"

namespace mvr {

Camera Camera::Create(camera_t camera_id, CameraModelId model_id, double focal, int width,
                      int height) {
  Camera camera;
  camera.camera_id = camera_id;
  camera.model_id = model_id;
  camera.width = width;
  camera.height = height;
  camera.params.assign(CameraModelNumParams(model_id), 0.0);
  camera.SetFocalLength(focal);
  camera.SetPrincipalPoint(0.5 * width, 0.5 * height);
  return camera;
}

double Camera::FocalLengthX() const {
  return VisitCameraModel(model_id, [&](auto m) { return params[decltype(m)::kFx]; });
}
double Camera::FocalLengthY() const {
  return VisitCameraModel(model_id, [&](auto m) { return params[decltype(m)::kFy]; });
}
double Camera::PrincipalPointX() const {
  return VisitCameraModel(model_id, [&](auto m) { return params[decltype(m)::kCx]; });
}
double Camera::PrincipalPointY() const {
  return VisitCameraModel(model_id, [&](auto m) { return params[decltype(m)::kCy]; });
}
void Camera::SetFocalLength(double f) {
  VisitCameraModel(model_id, [&](auto m) {
    params[decltype(m)::kFx] = f;
    params[decltype(m)::kFy] = f;
  });
}
void Camera::SetPrincipalPoint(double cx, double cy) {
  VisitCameraModel(model_id, [&](auto m) {
    params[decltype(m)::kCx] = cx;
    params[decltype(m)::kCy] = cy;
  });
}
bool Camera::HasDistortion() const {
  return VisitCameraModel(model_id, [&](auto m) {
    using M = decltype(m);
    for (int k = 0; k < M::kNumExtraParams; ++k) {
      if (params[M::kExtraIdx + k] != 0.0) return true;
    }
    return false;
  });
}

Eigen::Matrix3d Camera::CalibrationMatrix() const {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = FocalLengthX();
  K(1, 1) = FocalLengthY();
  K(0, 2) = PrincipalPointX();
  K(1, 2) = PrincipalPointY();
  return K;
}

Eigen::Vector2d Camera::ImgFromCam(const Eigen::Vector3d& p) const {
  Eigen::Vector2d xy;
  VisitCameraModel(model_id, [&](auto m) {
    decltype(m)::ImgFromCam(params.data(), p.x(), p.y(), p.z(), &xy.x(), &xy.y());
  });
  return xy;
}

Eigen::Vector2d Camera::CamFromImg(const Eigen::Vector2d& pixel) const {
  Eigen::Vector2d uv;
  VisitCameraModel(model_id, [&](auto m) {
    decltype(m)::CamFromImg(params.data(), pixel.x(), pixel.y(), &uv.x(), &uv.y());
  });
  return uv;
}

bool Camera::VerifyParams(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (model_id == CameraModelId::kInvalid) return fail("invalid camera model");
  const int n = CameraModelNumParams(model_id);
  if (static_cast<int>(params.size()) != n) {
    return fail(std::string(ModelName()) + " takes " + std::to_string(n) + " parameters (" +
                VisitCameraModel(model_id, [](auto m) { return decltype(m)::kParamsInfo; }) +
                "), got " + std::to_string(params.size()));
  }
  for (double p : params) {
    if (!std::isfinite(p)) return fail("parameter is not finite");
  }
  if (!(FocalLengthX() > 0.0) || !(FocalLengthY() > 0.0)) return fail("focal length must be > 0");
  if (width <= 0 || height <= 0) return fail("image size must be positive");
  return true;
}

std::string Camera::ParamsToString() const {
  std::string s;
  for (size_t i = 0; i < params.size(); ++i) {
    if (i) s += ",";
    s += FormatDouble(params[i]);
  }
  return s;
}

bool Camera::SetParamsFromString(const std::string& text, std::string* why) {
  std::vector<double> values;
  const std::vector<std::string> fields = Split(text, ",", /*skip_empty=*/false);
  for (size_t f = 0; f < fields.size(); ++f) {
    // A comma with nothing before or after it is a value left out, not a separator to skip:
    // counting the rest would report the wrong number of parameters.
    const std::vector<std::string> tokens = Split(fields[f], " \t");
    if (tokens.empty() && fields.size() > 1) {
      if (why) *why = "field " + std::to_string(f + 1) + " of \"" + text + "\" is empty";
      return false;
    }
    for (const std::string& token : tokens) {
      double v;
      if (!ParseDouble(token, &v)) {
        if (why) *why = "'" + token + "' is not a number";
        return false;
      }
      values.push_back(v);
    }
  }
  params = std::move(values);
  return true;
}

std::string ImagesOfAnotherSize(const Camera& camera, const std::vector<std::string>& names,
                                const std::vector<int>& widths, const std::vector<int>& heights) {
  using Size = std::pair<int, int>;
  const size_t n = std::min({names.size(), widths.size(), heights.size()});
  std::map<Size, size_t> count;
  std::map<Size, std::string> first;
  Size first_size;  // of the first image with a known size
  for (size_t i = 0; i < n; ++i) {
    if (widths[i] <= 0 || heights[i] <= 0) continue;
    const Size size(widths[i], heights[i]);
    if (count.empty()) first_size = size;
    if (count[size]++ == 0) first[size] = names[i];
  }
  if (count.empty()) return "";
  // The camera's size, or without one the first image's.
  const bool sized = camera.width > 0 && camera.height > 0;
  const Size reference = sized ? Size(camera.width, camera.height) : first_size;
  auto text = [](const Size& s) {
    return std::to_string(s.first) + "x" + std::to_string(s.second);
  };
  auto images = [&](const Size& s) {
    const size_t k = count.count(s) ? count.at(s) : 0;
    return std::to_string(k) + (k == 1 ? " image" : " images");
  };
  for (size_t i = 0; i < n; ++i) {
    const Size size(widths[i], heights[i]);
    if (widths[i] <= 0 || heights[i] <= 0 || size == reference) continue;
    return names[i] + " is " + text(size) + " (" + images(size) +
           ") but the given intrinsics are of " +
           (sized ? "a " + text(reference) + " camera"
                  : text(reference) + " images like " + first.at(reference) + " (" +
                        images(reference) + ")") +
           ": one camera's intrinsics hold for one image size (resize the images to one size, "
           "or leave the intrinsics out to estimate one camera per size)";
  }
  return "";
}

}  // namespace mvr
