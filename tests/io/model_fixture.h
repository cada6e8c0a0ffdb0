#pragma once

#include "mvr/core/reconstruction.h"
#include "mvr/synth/random_model.h"

namespace mvr::test {

// A small model with every camera model, unregistered images and awkward numbers.
inline Reconstruction MakeTestModel(int num_points = 60) {
  RandomModelOptions o;
  o.num_images = 5;
  o.num_cameras = 5;
  o.num_points3D = num_points;
  o.camera_model = CameraModelId::kOpenCV;
  o.distortion = -0.05;
  o.pixel_noise = 0.3;
  o.random_seed = 11;
  Reconstruction rec = SynthesizeRandomModel(o);
  // Give the cameras different models (keeping their focal lengths).
  Reconstruction out;
  int k = 0;
  for (const auto& [id, cam] : rec.Cameras()) {
    const CameraModelId model = kAllCameraModels[k++ % 5];
    Camera c = Camera::Create(id, model, cam.FocalLengthX() + 0.123456789, cam.width, cam.height);
    VisitCameraModel(model, [&](auto m) {
      using M = decltype(m);
      for (int e = 0; e < M::kNumExtraParams; ++e)
        c.params[M::kExtraIdx + e] = -0.01 * (e + 1) / 3.0;
    });
    out.AddCamera(c);
  }
  for (const auto& [id, image] : rec.Images()) out.AddImage(image);
  for (const auto& [id, p] : rec.Points3D()) out.AddPoint3DWithId(id, p);
  return out;
}

}  // namespace mvr::test
