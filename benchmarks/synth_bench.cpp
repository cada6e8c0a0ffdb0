// The synthetic-scene renderer: one 640x480 image of a ~100k-triangle scene at 4 samples per pixel
// on 1 and 2 threads (the figure issue 3 asks for), the same rays cast bare through Embree (the
// floor any renderer on Embree pays: the ratio shows what shading, textures and shadows cost),
// and the noise kernel (AVX2 against scalar).
//
//   ./build/benchmarks/bench_synth --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cmath>

#include "mvr/core/cpu.h"
#include "mvr/core/random.h"
#include "mvr/synth/renderer.h"
#include "synth/noise.h"
#include "synth/ray_scene.h"

namespace mvr {
namespace {

MaterialDesc Textured(uint64_t seed, const std::vector<Eigen::Vector3d>& colors, double scale) {
  MaterialDesc m;
  m.texture.type = TextureType::kFbm;
  m.texture.scale = scale;
  m.texture.octaves = 10;
  m.texture.gain = 0.75;
  m.texture.contrast = 2.0;
  m.texture.colors = colors;
  m.texture.seed = seed;
  return m;
}

// Terrain (84k triangles), a torus and a sphere (9k each): 102k triangles, all textured, lit by
// an ambient light, a soft-shadowed sun and a point light.
const SceneDescription& Scene100k() {
  static const SceneDescription scene = [] {
    SceneDescription s;
    s.name = "bench100k";
    s.camera = Camera::Create(1, CameraModelId::kSimpleRadial, 540, 640, 480);
    s.camera.params[3] = -0.04;
    HeightfieldParams h;
    h.size_x = h.size_y = 30;
    h.resolution_x = h.resolution_y = 205;
    h.amplitude = 0.4;
    h.flat_radius = 2.5;
    SceneObject terrain;
    terrain.mesh = MakeHeightfield(h);
    terrain.material = Textured(1, {{0.05, 0.04, 0.02}, {0.3, 0.25, 0.15}, {0.6, 0.55, 0.4}}, 1.0);
    s.objects.push_back(terrain);
    SceneObject torus;
    torus.mesh = MakeTorus(0.6, 0.2, 96, 48);
    Eigen::Affine3d t = Eigen::Affine3d::Identity();
    t.translate(Eigen::Vector3d(-0.6, 0.3, 0.8));
    t.rotate(Eigen::AngleAxisd(1.4, Eigen::Vector3d::UnitX()));
    torus.mesh.Transform(t);
    torus.object_from_world = t.inverse();
    torus.material = Textured(2, {{0.05, 0.1, 0.2}, {0.3, 0.5, 0.7}, {0.8, 0.9, 0.95}}, 3.0);
    torus.material.specular = Eigen::Vector3d::Constant(0.4);
    torus.material.shininess = 60;
    s.objects.push_back(torus);
    SceneObject sphere;
    sphere.mesh = MakeSphere(0.5, 96, 48);
    Eigen::Affine3d u = Eigen::Affine3d::Identity();
    u.translate(Eigen::Vector3d(0.7, -0.4, 0.5));
    sphere.mesh.Transform(u);
    sphere.object_from_world = u.inverse();
    sphere.material = Textured(3, {{0.3, 0.1, 0.05}, {0.7, 0.35, 0.15}, {0.9, 0.7, 0.4}}, 3.0);
    s.objects.push_back(sphere);
    LightDesc ambient;
    ambient.type = LightType::kAmbient;
    ambient.intensity = 0.3;
    LightDesc sun;
    sun.direction = Eigen::Vector3d(-0.45, -0.35, -1.0).normalized();
    sun.intensity = 0.9;
    sun.angle_deg = 1.5;
    LightDesc lamp;
    lamp.type = LightType::kPoint;
    lamp.position = Eigen::Vector3d(3, -4, 4);
    lamp.intensity = 6.0;
    lamp.radius = 0.15;
    s.lights = {ambient, sun, lamp};
    s.views.push_back(
        {"0000.png", LookAt(Eigen::Vector3d(5.0, -2.0, 2.4), Eigen::Vector3d(0, 0, 0.4)), {}});
    s.render.samples_per_pixel = 4;
    s.render.read_noise = 1.2;
    s.render.shot_noise = 2.0;
    return s;
  }();
  return scene;
}

// CPU time of the whole process (all threads), seconds.
double ProcessCpuSeconds() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void BM_Render100kTriangles640x480Spp4(benchmark::State& state) {
  const SceneDescription& scene = Scene100k();
  const SceneRenderer renderer(scene);
  RenderOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  const double cpu0 = ProcessCpuSeconds();
  for (auto _ : state) benchmark::DoNotOptimize(renderer.RenderView(0, options).image.data.data());
  // On a busy machine the wall time says little; the CPU time of all threads per image does
  // (on idle cores, wall time = this / threads when the threads scale).
  state.counters["cpu_s_all_threads"] = (ProcessCpuSeconds() - cpu0) / state.iterations();
  state.counters["triangles"] = static_cast<double>(scene.NumTriangles());
  state.counters["Msamples/s"] =
      benchmark::Counter(640.0 * 480 * 4 * state.iterations() / 1e6, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Render100kTriangles640x480Spp4)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The floor: the same primary rays (pixel centres and 4 jittered samples per pixel) and one
// shadow ray per sample, cast through Embree's stream interface without any shading.
void BM_BareEmbree640x480Spp4(benchmark::State& state) {
  const SceneDescription& scene = Scene100k();
  const synth::RayScene rays(scene);
  const Rigid3d& cam = scene.views[0].cam_from_world;
  const Eigen::Matrix3f world_from_cam = cam.rotation.conjugate().toRotationMatrix().cast<float>();
  const Eigen::Vector3f center = cam.Center().cast<float>();
  const Eigen::Vector3f to_sun = -scene.lights[1].direction.cast<float>();
  std::vector<synth::RayQuery> queries(256 * 5), shadows(256 * 4);
  std::vector<synth::RayHit> hits(queries.size());
  std::vector<uint8_t> occluded(shadows.size());
  for (auto _ : state) {
    for (int ty = 0; ty < 480; ty += 16) {
      for (int tx = 0; tx < 640; tx += 16) {
        int k = 0;
        for (int y = ty; y < ty + 16; ++y) {
          for (int x = tx; x < tx + 16; ++x) {
            for (int s = 0; s < 5; ++s) {
              const float dx = s == 0 ? 0.5f : 0.25f + 0.5f * (s % 2),
                          dy = s == 0 ? 0.5f : 0.25f + 0.5f * ((s - 1) / 2);
              const Eigen::Vector2d uv = scene.camera.CamFromImg(Eigen::Vector2d(x + dx, y + dy));
              queries[k].origin = center;
              queries[k].dir = world_from_cam * Eigen::Vector3f(uv.x(), uv.y(), 1.0f);
              ++k;
            }
          }
        }
        rays.IntersectMany(queries.data(), k, hits.data());
        int n = 0;
        for (int i = 0; i < k; ++i) {
          if (i % 5 == 0) continue;
          shadows[n].origin = queries[i].origin + hits[i].t * queries[i].dir;
          shadows[n].dir = to_sun;
          shadows[n].tnear = 1e-3f;
          shadows[n].tfar = hits[i].hit ? std::numeric_limits<float>::infinity() : 0.0f;
          ++n;
        }
        rays.OccludedMany(shadows.data(), n, occluded.data());
        benchmark::DoNotOptimize(occluded.data());
      }
    }
  }
}
BENCHMARK(BM_BareEmbree640x480Spp4)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_GradientNoise8(benchmark::State& state) {
  const bool avx2 = state.range(0) == 1;
  if (avx2 && !CpuHasAvx2()) {
    state.SkipWithError("no AVX2");
    return;
  }
  Rng rng(1);
  alignas(32) float x[8], y[8], z[8], out[8];
  alignas(32) uint32_t seeds[8];
  for (int i = 0; i < 8; ++i) {
    x[i] = static_cast<float>(rng.Uniform(-50, 50));
    y[i] = static_cast<float>(rng.Uniform(-50, 50));
    z[i] = static_cast<float>(rng.Uniform(-50, 50));
    seeds[i] = 17u * i;
  }
  for (auto _ : state) {
    x[0] += 1e-3f;
    if (avx2) {
      synth::GradientNoise8Avx2(x, y, z, seeds, out);
    } else {
      for (int i = 0; i < 8; ++i) out[i] = synth::GradientNoise(x[i], y[i], z[i], seeds[i]);
    }
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations() * 8);
}
BENCHMARK(BM_GradientNoise8)->Arg(0)->Arg(1);

}  // namespace
}  // namespace mvr
