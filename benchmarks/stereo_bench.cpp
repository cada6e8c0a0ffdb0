// Stereo matching speed: this module's SGM against OpenCV's StereoSGBM (MODE_SGBM_3WAY, MODE_SGBM,
// MODE_HH) and StereoBM on the same pair, disparity range and thread count. Each benchmark keeps
// its matcher (and so its buffers) across iterations, as OpenCV's objects do.
//
// The pair: the rendered `stereo` scene when MVR_STEREO_SCENE names its folder (first pair of
// stereo_pairs.txt), otherwise a synthetic 640x480 pair of textured slanted layers
// (ClutteredStereoScene). Counters: Gdisp/s (pixels x disparities per second), bad2 and
// coverage against the true disparity (non-occluded pixels, stereo_metrics.h).
//
//   build/benchmarks/bench_stereo --benchmark_filter='Stereo/' --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "mvr/eval/stereo_metrics.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/pfm.h"
#include "mvr/stereo/stereo_matcher.h"
#include "mvr/stereo/synthetic_pair.h"

namespace {

struct Pair {
  mvr::BitmapU8 left, right;
  mvr::BitmapF gt;
  mvr::BitmapU8 occlusion;
  std::string name;
};

const Pair& TestPair() {
  static const Pair pair = [] {
    Pair p;
    const char* dir = std::getenv("MVR_STEREO_SCENE");
    if (dir && *dir) {
      std::ifstream in(std::string(dir) + "/stereo_pairs.txt");
      std::string line, l, r;
      while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ss(line);
        ss >> l >> r;
        break;
      }
      p.left = mvr::ReadBitmap(std::string(dir) + "/images/" + l, 1);
      p.right = mvr::ReadBitmap(std::string(dir) + "/images/" + r, 1);
      p.gt = mvr::ReadPfm(std::string(dir) + "/gt/disparity/" + l.substr(0, l.rfind('.')) + ".pfm");
      p.name = std::string(dir) + ":" + l;
    } else {
      const mvr::SyntheticStereoPair s =
          mvr::MakeSyntheticStereoPair(mvr::ClutteredStereoScene(640, 480, 128));
      p.left = s.left;
      p.right = s.right;
      p.gt = s.disparity;
      p.name = "synthetic 640x480";
    }
    p.occlusion = mvr::ComputeOcclusionMask(p.gt);
    return p;
  }();
  return pair;
}

void BM_Stereo(benchmark::State& state) {
  const Pair& pair = TestPair();
  mvr::StereoMatchOptions o;
  o.method = static_cast<mvr::StereoMethod>(state.range(0));
  o.num_threads = static_cast<int>(state.range(1));
  o.num_disparities = static_cast<int>(state.range(2));
  if (o.method == mvr::StereoMethod::kSgm) {
    o.sgm.num_paths = static_cast<int>(state.range(3));
    if (state.range(4) == 1) o.sgm.cost = mvr::StereoCost::kCensus9x7;
    o.sgm.store_cost_volume = state.range(5) == 1;
    o.sgm.use_avx512 = state.range(6) == 0;
  }
  mvr::StereoMatcher matcher(o);
  mvr::BitmapF d;
  for (auto _ : state) {
    d = matcher.Compute(pair.left, pair.right);
    benchmark::DoNotOptimize(d.data.data());
  }
  const mvr::DisparityMetrics m = mvr::EvaluateDisparity(d, pair.gt, pair.occlusion);
  state.counters["bad2"] = m.bad2;
  state.counters["coverage"] = m.coverage;
  state.counters["Gdisp/s"] = benchmark::Counter(
      static_cast<double>(pair.left.width) * pair.left.height * o.num_disparities * 1e-9,
      benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(
      std::string(mvr::StereoMethodName(o.method)) +
      (o.method == mvr::StereoMethod::kSgm
           ? "/" + std::to_string(o.sgm.num_paths) + "paths" + (o.sgm.use_avx512 ? "" : "/avx2")
           : "") +
      " " + pair.name);
}

void StereoArgs(benchmark::internal::Benchmark* b) {
  using M = mvr::StereoMethod;
  for (int threads : {1, 2}) {
    b->Args({static_cast<int>(M::kSgm), threads, 128, 4, 0, 0, 0});  // the defaults
    b->Args({static_cast<int>(M::kSgm), threads, 128, 4, 0, 0, 1});  // AVX2 kernels only
    b->Args({static_cast<int>(M::kSgm), threads, 128, 4, 0, 1, 0});  // cost rows made once
    b->Args({static_cast<int>(M::kSgm), threads, 128, 8, 0, 0, 0});
    b->Args({static_cast<int>(M::kSgm), threads, 128, 4, 1, 0, 0});  // full 62-bit census
    b->Args({static_cast<int>(M::kOpenCvSgbm3Way), threads, 128, 0, 0, 0, 0});
    b->Args({static_cast<int>(M::kOpenCvSgbm), threads, 128, 0, 0, 0, 0});
    b->Args({static_cast<int>(M::kOpenCvSgbmHH), threads, 128, 0, 0, 0, 0});
    b->Args({static_cast<int>(M::kOpenCvBm), threads, 128, 0, 0, 0, 0});
    // Narrower ranges (Middlebury cones at 64, motorcycle at quarter size at 96) on the same pair.
    for (int disp : {64, 96}) {
      b->Args({static_cast<int>(M::kSgm), threads, disp, 4, 0, 0, 0});
      b->Args({static_cast<int>(M::kOpenCvSgbm3Way), threads, disp, 0, 0, 0, 0});
    }
  }
  b->ArgNames({"method", "threads", "disp", "paths", "census64", "stored", "avx2only"});
}

BENCHMARK(BM_Stereo)
    ->Name("Stereo")
    ->Apply(StereoArgs)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

}  // namespace
