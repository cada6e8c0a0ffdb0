// A random sparse model with exact ground truth (no images rendered): cameras on a ring or in a
// volume looking at points in a box, with true observations and optional pixel noise. Drives the
// unit tests of estimators, bundle adjustment and evaluation, and the stress sweeps.
#pragma once

#include <cstdint>

#include "mvr/core/camera_models.h"
#include "mvr/core/reconstruction.h"

namespace mvr {

struct RandomModelOptions {
  int num_cameras = 1;  // shared intrinsics unless one camera per image
  int num_images = 10;
  int num_points3D = 200;
  int width = 640;
  int height = 480;
  double focal = 500.0;
  CameraModelId camera_model = CameraModelId::kSimpleRadial;
  double distortion = 0.0;          // value of the first distortion parameter, if any
  double ring_radius = 5.0;         // cameras on a horizontal ring of this radius...
  double ring_height_jitter = 0.5;  // ... at heights uniform in +-jitter, looking at the origin
  double points_half_extent = 1.5;  // points uniform in a cube of this half size
  double pixel_noise = 0.0;         // std. dev. of Gaussian noise added to observations (px)
  uint64_t random_seed = 0;
  void Check() const;
};

// Every point visible (in front of the camera, inside the image) in at least two images is added
// with its full track; images get one 2-D point per observation.
Reconstruction SynthesizeRandomModel(const RandomModelOptions& options);

}  // namespace mvr
