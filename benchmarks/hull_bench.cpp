// Visual hull kernels: 24 views of a unit sphere (640x480 masks, cameras on a sphere of radius 4)
// carved at 256^3, on 1 and 2 threads. The peer is a brute-force carving of the same grid (every
// voxel centre projected into the views until one rejects it), which gives a voxel set but
// neither conservative cell tests nor a surface.
#include <benchmark/benchmark.h>

#include <cmath>

#include "mvr/hull/marching_cubes.h"
#include "mvr/hull/visual_hull.h"

namespace mvr {
namespace {

Rigid3d LookAtOrigin(const Eigen::Vector3d& center) {
  const Eigen::Vector3d z = (-center).normalized();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(z.dot(up)) > 0.99) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = z.cross(up).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return Rigid3d(Eigen::Quaterniond(R), -(R * center));
}

const std::vector<HullView>& SphereViews() {
  static const std::vector<HullView> views = [] {
    std::vector<HullView> out;
    const int n = 24;
    const Camera cam = Camera::Create(1, CameraModelId::kPinhole, 800, 640, 480);
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1 - z * z);
      const Eigen::Vector3d c =
          4.0 * Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z);
      HullView v;
      v.name = std::to_string(i);
      v.camera = cam;
      v.cam_from_world = LookAtOrigin(c);
      v.silhouette = BitmapU8(cam.width, cam.height, 1, 0);
      const Eigen::Matrix3d world_from_cam =
          v.cam_from_world.rotation.conjugate().toRotationMatrix();
      for (int y = 0; y < cam.height; ++y)
        for (int x = 0; x < cam.width; ++x) {
          const Eigen::Vector2d nrm = cam.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
          const Eigen::Vector3d d =
              (world_from_cam * Eigen::Vector3d(nrm.x(), nrm.y(), 1)).normalized();
          const double b = c.dot(d), disc = b * b - (c.squaredNorm() - 1.0);
          v.silhouette(x, y) = disc >= 0 ? 255 : 0;
        }
      out.push_back(std::move(v));
    }
    return out;
  }();
  return views;
}

// Silhouettes to mesh: view preparation, bounding box, carving, field and marching cubes.
void BM_VisualHull256(benchmark::State& state) {
  const auto& views = SphereViews();
  VisualHullOptions options;
  options.resolution = 256;
  options.num_threads = static_cast<int>(state.range(0));
  SurfaceOptions surface;
  surface.num_threads = options.num_threads;
  VisualHullReport report;
  size_t faces = 0;
  for (auto _ : state) {
    const VisualHull hull = CarveVisualHull(views, options, &report);
    const PlyData mesh = ExtractHullSurface(hull, surface);
    faces = mesh.faces.size();
    benchmark::DoNotOptimize(mesh.vertices.data());
  }
  state.counters["prepare_ms"] = 1e3 * report.time_prepare_s;
  state.counters["carve_ms"] = 1e3 * report.time_carve_s;
  state.counters["field_ms"] = 1e3 * report.time_field_s;
  state.counters["faces"] = static_cast<double>(faces);
  state.counters["surface_voxels"] = static_cast<double>(report.num_surface_voxels);
  state.counters["field_samples"] = static_cast<double>(report.num_field_samples);
}
BENCHMARK(BM_VisualHull256)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_HullSurface256(benchmark::State& state) {
  VisualHullOptions options;
  options.resolution = 256;
  const VisualHull hull = CarveVisualHull(SphereViews(), options);
  SurfaceOptions surface;
  surface.num_threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const PlyData mesh = ExtractHullSurface(hull, surface);
    benchmark::DoNotOptimize(mesh.vertices.data());
  }
}
BENCHMARK(BM_HullSurface256)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The peer: dense point carving of the same 256^3 grid (single thread), with the box the octree
// carving derived.
void BM_DensePointCarving256(benchmark::State& state) {
  const auto& views = SphereViews();
  VisualHullOptions options;
  options.resolution = 256;
  VisualHullReport report;
  CarveVisualHull(views, options, &report);
  const Eigen::Vector3d o = report.bounding_box.min();
  const double h = report.voxel_size;
  const Eigen::Vector3i d = report.dims;
  std::vector<Eigen::Matrix<double, 3, 4>> P;
  for (const auto& v : views)
    P.push_back(v.camera.CalibrationMatrix() * v.cam_from_world.ToMatrix());
  std::vector<uint8_t> occ(static_cast<size_t>(d.prod()));
  size_t kept = 0;
  for (auto _ : state) {
    kept = 0;
    size_t idx = 0;
    for (int k = 0; k < d.z(); ++k)
      for (int j = 0; j < d.y(); ++j)
        for (int i = 0; i < d.x(); ++i, ++idx) {
          const Eigen::Vector4d X(o.x() + (i + 0.5) * h, o.y() + (j + 0.5) * h,
                                  o.z() + (k + 0.5) * h, 1);
          bool in = true;
          for (size_t v = 0; v < views.size() && in; ++v) {
            const Eigen::Vector3d p = P[v] * X;
            const int x = static_cast<int>(std::floor(p.x() / p.z()));
            const int y = static_cast<int>(std::floor(p.y() / p.z()));
            const BitmapU8& m = views[v].silhouette;
            in = x >= 0 && y >= 0 && x < m.width && y < m.height && m(x, y) != 0;
          }
          occ[idx] = in;
          kept += in;
        }
    benchmark::DoNotOptimize(occ.data());
  }
  state.counters["voxels_kept"] = static_cast<double>(kept);
}
BENCHMARK(BM_DensePointCarving256)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mvr
