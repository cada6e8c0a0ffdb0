// Feature extraction on one 640x480 image, single-threaded: our SIFT against cv::SIFT (OpenCV 4.6)
// at the same settings, our SIFT at COLMAP's settings, and Harris. The image is a procedural
// texture (blobs of many sizes + fine noise), or the grey version of the file named by the
// environment variable MVR_BENCH_IMAGE.
//
//   build/benchmarks/bench_features --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>

#include "mvr/core/random.h"
#include "mvr/features/extraction.h"
#include "mvr/io/bitmap_io.h"

namespace mvr {
namespace {

BitmapU8 MakeTexture(int w, int h, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> img(static_cast<size_t>(w) * h, 128.f);
  for (int b = 0; b < 1500; ++b) {
    const double cx = rng.Uniform(0, w), cy = rng.Uniform(0, h);
    const double s = std::exp(rng.Uniform(std::log(1.2), std::log(12.0)));
    const double a = rng.Uniform(-80, 80);
    const int r = static_cast<int>(3 * s) + 1;
    for (int y = std::max(0, static_cast<int>(cy) - r); y < std::min(h, static_cast<int>(cy) + r);
         ++y) {
      for (int x = std::max(0, static_cast<int>(cx) - r); x < std::min(w, static_cast<int>(cx) + r);
           ++x) {
        const double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
        img[static_cast<size_t>(y) * w + x] += static_cast<float>(a * std::exp(-d2 / (2 * s * s)));
      }
    }
  }
  BitmapU8 out(w, h, 1);
  for (size_t i = 0; i < img.size(); ++i) {
    const double v = img[i] + rng.Normal(0, 1.0);
    out.data[i] = static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
  }
  return out;
}

const BitmapU8& BenchImage() {
  static const BitmapU8 image = [] {
    const char* path = std::getenv("MVR_BENCH_IMAGE");
    if (path != nullptr && *path != '\0') return ReadBitmap(path, 1);
    return MakeTexture(640, 480, 7);
  }();
  return image;
}

// The settings cv::SIFT uses with its defaults: upsampled first octave, OpenCV's octave count,
// 3 layers, contrastThreshold 0.04 (= peak 0.04 / 3), edge 10, no budget.
FeatureOptions OpenCvSettings(const std::string& detector) {
  FeatureOptions o;
  o.detector = detector;
  o.first_octave = -1;
  o.num_octaves = 0;
  o.octave_resolution = 3;
  o.peak_threshold = 0.04 / 3.0;
  o.edge_threshold = 10.0;
  o.max_features = 0;
  o.num_threads = 1;
  return o;
}

// COLMAP 3.8's SiftExtraction defaults.
FeatureOptions ColmapSettings() {
  FeatureOptions o;
  o.detector = "sift";
  o.first_octave = -1;
  o.num_octaves = 4;
  o.octave_resolution = 3;
  o.peak_threshold = 0.02 / 3.0;
  o.edge_threshold = 10.0;
  o.max_features = 8192;
  o.max_orientations = 2;
  o.num_threads = 1;
  return o;
}

void Run(benchmark::State& state, const FeatureOptions& options) {
  SetOpenCvNumThreads(1);
  const BitmapU8& image = BenchImage();
  size_t n = 0;
  for (auto _ : state) {
    const FeatureSet f = ExtractFeatures(image, options);
    n = f.keypoints.size();
    benchmark::DoNotOptimize(f.descriptors.data());
  }
  state.counters["keypoints"] = static_cast<double>(n);
  state.counters["width"] = image.width;
  state.counters["height"] = image.height;
}

void BM_OpenCvSift(benchmark::State& s) {
  Run(s, OpenCvSettings("opencv-sift"));
}
void BM_Sift_OpenCvSettings(benchmark::State& s) {
  Run(s, OpenCvSettings("sift"));
}
void BM_Sift_OpenCvSettings_Scalar(benchmark::State& s) {
  FeatureOptions o = OpenCvSettings("sift");
  o.use_simd = false;
  Run(s, o);
}
void BM_Sift_ColmapSettings(benchmark::State& s) {
  Run(s, ColmapSettings());
}
void BM_Sift_ColmapSettings_2Threads(benchmark::State& s) {
  FeatureOptions o = ColmapSettings();
  o.num_threads = 2;
  Run(s, o);
}
void BM_Harris(benchmark::State& s) {
  FeatureOptions o;
  o.detector = "harris";
  o.max_features = static_cast<int>(s.range(0));
  Run(s, o);
}

BENCHMARK(BM_OpenCvSift)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sift_OpenCvSettings)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sift_OpenCvSettings_Scalar)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sift_ColmapSettings)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sift_ColmapSettings_2Threads)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Harris)->Arg(1000)->Arg(2000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvr
