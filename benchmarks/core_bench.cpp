// Kernels of core: camera projection and undistortion (inner loops of BA and triangulation).
#include <benchmark/benchmark.h>

#include "mvr/core/camera.h"

namespace mvr {
namespace {

void BM_ProjectOpenCV(benchmark::State& state) {
  Camera cam = Camera::Create(1, CameraModelId::kOpenCV, 500, 640, 480);
  cam.params[4] = -0.1;
  cam.params[5] = 0.01;
  Eigen::Vector3d p(0.1, 0.2, 1.0);
  for (auto _ : state) {
    p.x() += 1e-9;
    benchmark::DoNotOptimize(cam.ImgFromCam(p));
  }
}
BENCHMARK(BM_ProjectOpenCV);

void BM_UndistortOpenCV(benchmark::State& state) {
  Camera cam = Camera::Create(1, CameraModelId::kOpenCV, 500, 640, 480);
  cam.params[4] = -0.1;
  cam.params[5] = 0.01;
  Eigen::Vector2d px(600, 450);
  for (auto _ : state) {
    px.x() += 1e-9;
    benchmark::DoNotOptimize(cam.CamFromImg(px));
  }
}
BENCHMARK(BM_UndistortOpenCV);

}  // namespace
}  // namespace mvr
