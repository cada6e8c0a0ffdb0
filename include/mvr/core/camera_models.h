// Camera models with COLMAP's names, ids and parameter order, so that models read from and written
// to COLMAP mean the same thing:
//
//   id name            parameters
//   0  SIMPLE_PINHOLE  f, cx, cy
//   1  PINHOLE         fx, fy, cx, cy
//   2  SIMPLE_RADIAL   f, cx, cy, k
//   3  RADIAL          f, cx, cy, k1, k2
//   4  OPENCV          fx, fy, cx, cy, k1, k2, p1, p2
//
// Pixel convention (COLMAP's): the image's upper-left corner is (0, 0), so the centre of the
// upper-left pixel is (0.5, 0.5) and pixel (col, row) covers [col, col+1) x [row, row+1).
//
// A point (u, v, w) in camera coordinates projects to normalised coordinates (u/w, v/w), which the
// model distorts by adding (du, dv) and maps to pixels with x = fx * (u/w + du) + cx.
//
// Every model is a struct of static functions. The projection is templated on the scalar so that
// Ceres can differentiate it automatically; the analytic Jacobian (ImgFromCamJacobian) serves the
// hand-written bundle-adjustment costs and is checked against numeric differentiation in tests.
#pragma once

#include <cmath>
#include <string>
#include <string_view>

#include "mvr/core/error.h"

namespace mvr {

enum class CameraModelId : int {
  kInvalid = -1,
  kSimplePinhole = 0,
  kPinhole = 1,
  kSimpleRadial = 2,
  kRadial = 3,
  kOpenCV = 4,
};

// The behaviour common to all models, given the model's parameter layout and its distortion.
template <typename Model>
struct CameraModelBase {
  // params -> pixel (x, y) of the point (u, v, w) given in camera coordinates; w must be non-zero.
  template <typename T>
  static void ImgFromCam(const T* params, T u, T v, T w, T* x, T* y) {
    const T un = u / w;
    const T vn = v / w;
    T du, dv;
    Model::Distortion(params + Model::kExtraIdx, un, vn, &du, &dv);
    *x = params[Model::kFx] * (un + du) + params[Model::kCx];
    *y = params[Model::kFy] * (vn + dv) + params[Model::kCy];
  }

  // Pixel (x, y) -> normalised coordinates (u, v) on the plane w = 1, inverting the distortion by
  // Newton's method with the analytic Jacobian. Returns false if the inversion did not converge
  // (only possible for distortion so strong that the model folds over); (u, v) then holds the best
  // estimate found.
  static bool CamFromImg(const double* params, double x, double y, double* u, double* v) {
    const double ud = (x - params[Model::kCx]) / params[Model::kFx];
    const double vd = (y - params[Model::kCy]) / params[Model::kFy];
    return Undistort(params + Model::kExtraIdx, ud, vd, u, v);
  }

  // Undistorts normalised coordinates: finds (u, v) with (u, v) + Distortion(u, v) = (ud, vd).
  static bool Undistort(const double* extra, double ud, double vd, double* u, double* v) {
    double cu = ud, cv = vd;
    if constexpr (Model::kNumExtraParams == 0) {
      *u = cu;
      *v = cv;
      return true;
    }
    for (int iter = 0; iter < 100; ++iter) {
      double du, dv, J[4];
      Model::DistortionJacobian(extra, cu, cv, &du, &dv, J, nullptr);
      const double ru = cu + du - ud;
      const double rv = cv + dv - vd;
      // Jacobian of (u + du, v + dv) with respect to (u, v).
      const double a = 1.0 + J[0], b = J[1], c = J[2], d = 1.0 + J[3];
      const double det = a * d - b * c;
      if (!(std::abs(det) > 1e-12)) break;
      const double su = (d * ru - b * rv) / det;
      const double sv = (-c * ru + a * rv) / det;
      cu -= su;
      cv -= sv;
      if (su * su + sv * sv < 1e-24 * (1.0 + cu * cu + cv * cv)) {
        *u = cu;
        *v = cv;
        return std::isfinite(cu) && std::isfinite(cv);
      }
    }
    *u = cu;
    *v = cv;
    double du, dv;
    Model::Distortion(extra, cu, cv, &du, &dv);
    const double err = std::hypot(cu + du - ud, cv + dv - vd);
    return std::isfinite(err) && err < 1e-9;
  }

  // Pixel of the point xyz (camera coordinates, xyz[2] != 0) together with its Jacobians:
  // J_point (2x3, row-major) with respect to xyz and J_params (2 x kNumParams, row-major) with
  // respect to the parameters. Either Jacobian may be nullptr.
  static void ImgFromCamJacobian(const double* params, const double* xyz, double* xy,
                                 double* J_point, double* J_params) {
    const double iz = 1.0 / xyz[2];
    const double un = xyz[0] * iz, vn = xyz[1] * iz;
    double du, dv, D[4];
    double Jextra[2 * (Model::kNumExtraParams > 0 ? Model::kNumExtraParams : 1)];
    Model::DistortionJacobian(params + Model::kExtraIdx, un, vn, &du, &dv, D,
                              J_params ? Jextra : nullptr);
    const double fx = params[Model::kFx], fy = params[Model::kFy];
    xy[0] = fx * (un + du) + params[Model::kCx];
    xy[1] = fy * (vn + dv) + params[Model::kCy];
    if (J_point) {
      // d(ud, vd)/d(un, vn) = I + D; d(un, vn)/dxyz = [iz 0 -un*iz; 0 iz -vn*iz].
      const double a = 1.0 + D[0], b = D[1], c = D[2], d = 1.0 + D[3];
      J_point[0] = fx * a * iz;
      J_point[1] = fx * b * iz;
      J_point[2] = -fx * (a * un + b * vn) * iz;
      J_point[3] = fy * c * iz;
      J_point[4] = fy * d * iz;
      J_point[5] = -fy * (c * un + d * vn) * iz;
    }
    if (J_params) {
      constexpr int N = Model::kNumParams;
      for (int i = 0; i < 2 * N; ++i) J_params[i] = 0.0;
      J_params[Model::kFx] += un + du;
      J_params[N + Model::kFy] += vn + dv;
      J_params[Model::kCx] = 1.0;
      J_params[N + Model::kCy] = 1.0;
      for (int k = 0; k < Model::kNumExtraParams; ++k) {
        J_params[Model::kExtraIdx + k] = fx * Jextra[k];
        J_params[N + Model::kExtraIdx + k] = fy * Jextra[Model::kNumExtraParams + k];
      }
    }
  }
};

struct SimplePinholeCameraModel : CameraModelBase<SimplePinholeCameraModel> {
  static constexpr CameraModelId kId = CameraModelId::kSimplePinhole;
  static constexpr const char* kName = "SIMPLE_PINHOLE";
  static constexpr const char* kParamsInfo = "f, cx, cy";
  static constexpr int kNumParams = 3;
  static constexpr int kFx = 0, kFy = 0, kCx = 1, kCy = 2, kExtraIdx = 3, kNumExtraParams = 0;

  template <typename T>
  static void Distortion(const T*, T, T, T* du, T* dv) {
    *du = T(0);
    *dv = T(0);
  }
  // (du, dv), D = d(du, dv)/d(u, v) (2x2 row-major), J_extra = d(du, dv)/d(extra) (2 x kNumExtra).
  static void DistortionJacobian(const double*, double, double, double* du, double* dv, double* D,
                                 double*) {
    *du = *dv = 0.0;
    D[0] = D[1] = D[2] = D[3] = 0.0;
  }
};

struct PinholeCameraModel : CameraModelBase<PinholeCameraModel> {
  static constexpr CameraModelId kId = CameraModelId::kPinhole;
  static constexpr const char* kName = "PINHOLE";
  static constexpr const char* kParamsInfo = "fx, fy, cx, cy";
  static constexpr int kNumParams = 4;
  static constexpr int kFx = 0, kFy = 1, kCx = 2, kCy = 3, kExtraIdx = 4, kNumExtraParams = 0;

  template <typename T>
  static void Distortion(const T*, T, T, T* du, T* dv) {
    *du = T(0);
    *dv = T(0);
  }
  static void DistortionJacobian(const double*, double, double, double* du, double* dv, double* D,
                                 double*) {
    *du = *dv = 0.0;
    D[0] = D[1] = D[2] = D[3] = 0.0;
  }
};

struct SimpleRadialCameraModel : CameraModelBase<SimpleRadialCameraModel> {
  static constexpr CameraModelId kId = CameraModelId::kSimpleRadial;
  static constexpr const char* kName = "SIMPLE_RADIAL";
  static constexpr const char* kParamsInfo = "f, cx, cy, k";
  static constexpr int kNumParams = 4;
  static constexpr int kFx = 0, kFy = 0, kCx = 1, kCy = 2, kExtraIdx = 3, kNumExtraParams = 1;

  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T radial = extra[0] * (u * u + v * v);
    *du = u * radial;
    *dv = v * radial;
  }
  static void DistortionJacobian(const double* extra, double u, double v, double* du, double* dv,
                                 double* D, double* J_extra) {
    const double k = extra[0], r2 = u * u + v * v, radial = k * r2;
    *du = u * radial;
    *dv = v * radial;
    D[0] = radial + 2.0 * k * u * u;
    D[1] = 2.0 * k * u * v;
    D[2] = D[1];
    D[3] = radial + 2.0 * k * v * v;
    if (J_extra) {
      J_extra[0] = u * r2;
      J_extra[1] = v * r2;
    }
  }
};

struct RadialCameraModel : CameraModelBase<RadialCameraModel> {
  static constexpr CameraModelId kId = CameraModelId::kRadial;
  static constexpr const char* kName = "RADIAL";
  static constexpr const char* kParamsInfo = "f, cx, cy, k1, k2";
  static constexpr int kNumParams = 5;
  static constexpr int kFx = 0, kFy = 0, kCx = 1, kCy = 2, kExtraIdx = 3, kNumExtraParams = 2;

  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T r2 = u * u + v * v;
    const T radial = extra[0] * r2 + extra[1] * r2 * r2;
    *du = u * radial;
    *dv = v * radial;
  }
  static void DistortionJacobian(const double* extra, double u, double v, double* du, double* dv,
                                 double* D, double* J_extra) {
    const double k1 = extra[0], k2 = extra[1];
    const double r2 = u * u + v * v, radial = k1 * r2 + k2 * r2 * r2;
    const double dr = 2.0 * (k1 + 2.0 * k2 * r2);  // d radial / d u = dr * u
    *du = u * radial;
    *dv = v * radial;
    D[0] = radial + dr * u * u;
    D[1] = dr * u * v;
    D[2] = D[1];
    D[3] = radial + dr * v * v;
    if (J_extra) {  // row 0: d du / d(k1, k2); row 1: d dv / d(k1, k2)
      J_extra[0] = u * r2;
      J_extra[1] = u * r2 * r2;
      J_extra[2] = v * r2;
      J_extra[3] = v * r2 * r2;
    }
  }
};

struct OpenCVCameraModel : CameraModelBase<OpenCVCameraModel> {
  static constexpr CameraModelId kId = CameraModelId::kOpenCV;
  static constexpr const char* kName = "OPENCV";
  static constexpr const char* kParamsInfo = "fx, fy, cx, cy, k1, k2, p1, p2";
  static constexpr int kNumParams = 8;
  static constexpr int kFx = 0, kFy = 1, kCx = 2, kCy = 3, kExtraIdx = 4, kNumExtraParams = 4;

  template <typename T>
  static void Distortion(const T* extra, T u, T v, T* du, T* dv) {
    const T k1 = extra[0], k2 = extra[1], p1 = extra[2], p2 = extra[3];
    const T uu = u * u, vv = v * v, uv = u * v, r2 = uu + vv;
    const T radial = k1 * r2 + k2 * r2 * r2;
    *du = u * radial + T(2) * p1 * uv + p2 * (r2 + T(2) * uu);
    *dv = v * radial + T(2) * p2 * uv + p1 * (r2 + T(2) * vv);
  }
  static void DistortionJacobian(const double* extra, double u, double v, double* du, double* dv,
                                 double* D, double* J_extra) {
    const double k1 = extra[0], k2 = extra[1], p1 = extra[2], p2 = extra[3];
    const double uu = u * u, vv = v * v, uv = u * v, r2 = uu + vv;
    const double radial = k1 * r2 + k2 * r2 * r2;
    const double dr = 2.0 * (k1 + 2.0 * k2 * r2);
    *du = u * radial + 2.0 * p1 * uv + p2 * (r2 + 2.0 * uu);
    *dv = v * radial + 2.0 * p2 * uv + p1 * (r2 + 2.0 * vv);
    D[0] = radial + dr * uu + 2.0 * p1 * v + 6.0 * p2 * u;
    D[1] = dr * uv + 2.0 * p1 * u + 2.0 * p2 * v;
    D[2] = dr * uv + 2.0 * p2 * v + 2.0 * p1 * u;
    D[3] = radial + dr * vv + 2.0 * p2 * u + 6.0 * p1 * v;
    if (J_extra) {
      J_extra[0] = u * r2;
      J_extra[1] = u * r2 * r2;
      J_extra[2] = 2.0 * uv;
      J_extra[3] = r2 + 2.0 * uu;
      J_extra[4] = v * r2;
      J_extra[5] = v * r2 * r2;
      J_extra[6] = r2 + 2.0 * vv;
      J_extra[7] = 2.0 * uv;
    }
  }
};

// Calls fn(Model{}) with the model struct of the given id; throws InternalError for kInvalid.
template <typename Fn>
decltype(auto) VisitCameraModel(CameraModelId id, Fn&& fn) {
  switch (id) {
    case CameraModelId::kSimplePinhole:
      return fn(SimplePinholeCameraModel{});
    case CameraModelId::kPinhole:
      return fn(PinholeCameraModel{});
    case CameraModelId::kSimpleRadial:
      return fn(SimpleRadialCameraModel{});
    case CameraModelId::kRadial:
      return fn(RadialCameraModel{});
    case CameraModelId::kOpenCV:
      return fn(OpenCVCameraModel{});
    default:
      throw InternalError("VisitCameraModel: invalid camera model id " +
                          std::to_string(static_cast<int>(id)));
  }
}

// All supported model ids, in COLMAP id order.
constexpr CameraModelId kAllCameraModels[] = {CameraModelId::kSimplePinhole,
                                              CameraModelId::kPinhole, CameraModelId::kSimpleRadial,
                                              CameraModelId::kRadial, CameraModelId::kOpenCV};

// "SIMPLE_RADIAL" -> kSimpleRadial; kInvalid for an unknown name.
CameraModelId CameraModelIdFromName(std::string_view name);
// kSimpleRadial -> "SIMPLE_RADIAL"; "INVALID" for kInvalid.
const char* CameraModelName(CameraModelId id);
// Number of parameters of the model; -1 for kInvalid.
int CameraModelNumParams(CameraModelId id);
// COLMAP's integer id (the value of the enum); kInvalid if it is not a supported model.
CameraModelId CameraModelIdFromInt(int id);

}  // namespace mvr
