// A camera: intrinsics of one of the COLMAP models (see camera_models.h) and the image size.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/camera_models.h"
#include "mvr/core/types.h"

namespace mvr {

struct Camera {
  camera_t camera_id = kInvalidCameraId;
  CameraModelId model_id = CameraModelId::kInvalid;
  int width = 0;               // pixels
  int height = 0;              // pixels
  std::vector<double> params;  // in the model's parameter order (camera_models.h)
  // True when the focal length is known (given by the user or the scene), not guessed from the
  // image size; bundle adjustment then keeps it unless told to refine it.
  bool has_prior_focal_length = false;

  // A camera of the given model with focal length `focal`, principal point at the image centre
  // (width/2, height/2 in COLMAP's convention) and zero distortion.
  static Camera Create(camera_t camera_id, CameraModelId model_id, double focal, int width,
                       int height);

  const char* ModelName() const { return CameraModelName(model_id); }
  double FocalLengthX() const;
  double FocalLengthY() const;
  double MeanFocalLength() const { return 0.5 * (FocalLengthX() + FocalLengthY()); }
  double PrincipalPointX() const;
  double PrincipalPointY() const;
  void SetFocalLength(double f);  // sets fx and fy (or f)
  void SetPrincipalPoint(double cx, double cy);
  bool HasDistortion() const;  // any non-zero distortion parameter

  // The 3x3 calibration matrix K (distortion not included).
  Eigen::Matrix3d CalibrationMatrix() const;

  // Pixel of a point given in camera coordinates (point_in_cam.z() must be non-zero).
  Eigen::Vector2d ImgFromCam(const Eigen::Vector3d& point_in_cam) const;
  // Normalised coordinates (on the plane z = 1) of a pixel, with the distortion inverted.
  Eigen::Vector2d CamFromImg(const Eigen::Vector2d& pixel) const;
  // A pixel error threshold converted to the normalised image plane.
  double CamFromImgThreshold(double pixels) const { return pixels / MeanFocalLength(); }

  // True if the number of parameters fits the model and all are finite with positive focal lengths.
  bool VerifyParams(std::string* why = nullptr) const;
  // "p1,p2,..." with full precision; ParamsFromString accepts the same (commas or spaces).
  std::string ParamsToString() const;
  // Parses a comma- or space-separated list; returns false (and leaves params unchanged) on a
  // malformed number or an empty field between commas ("500,,240"), saying which in `why`.
  bool SetParamsFromString(const std::string& text, std::string* why = nullptr);
};

// Given intrinsics of one camera hold for one image size. Returns "" when every image (names[i]
// of widths[i] x heights[i]; a size of 0 is unknown and skipped) has the camera's size or, for a
// camera without one, the first known image's; else a message naming the first image of another
// size, both sizes and how many images have each.
std::string ImagesOfAnotherSize(const Camera& camera, const std::vector<std::string>& names,
                                const std::vector<int>& widths, const std::vector<int>& heights);

}  // namespace mvr
