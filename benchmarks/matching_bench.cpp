// Matching kernels against their peers, measured in the same run: one pair of 2,000 SIFT-like
// descriptors each (ratio test + mutual check) with our brute force (each instruction set), FLANN,
// and OpenCV's cv::BFMatcher::knnMatch(k = 2) (the ratio test and the mutual check on top of it are
// not even counted for OpenCV).
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <cmath>

#include "matching/bruteforce_kernels.h"
#include "mvr/core/cpu.h"
#include "mvr/core/random.h"
#include "mvr/matching/descriptor_matcher.h"

namespace mvr {
namespace {

// SIFT-like uint8 descriptors: non-negative, unit length scaled by 512, clipped at 255; image 2
// holds noisy copies of 60% of image 1's descriptors plus others.
void MakeSiftLike(int n, uint64_t seed, FeatureDescriptors* d1, FeatureDescriptors* d2) {
  Rng rng(seed);
  auto make = [&](Eigen::VectorXf v, FeatureDescriptors* d, int row) {
    v = v.cwiseMax(0.f);
    v /= std::max(1e-6f, v.norm());
    for (int k = 0; k < 128; ++k)
      (*d)(row, k) = static_cast<uint8_t>(std::min(255.f, 512.f * v[k]));
  };
  d1->resize(n, 128);
  d2->resize(n, 128);
  std::vector<Eigen::VectorXf> base(n);
  for (int i = 0; i < n; ++i) {
    base[i].resize(128);
    for (int k = 0; k < 128; ++k) base[i][k] = static_cast<float>(std::pow(rng.Uniform(), 3.0));
    make(base[i], d1, i);
  }
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXf v(128);
    if (j % 5 < 3) {
      for (int k = 0; k < 128; ++k) v[k] = base[j][k] + static_cast<float>(rng.Normal(0, 0.05));
    } else {
      for (int k = 0; k < 128; ++k) v[k] = static_cast<float>(std::pow(rng.Uniform(), 3.0));
    }
    make(v, d2, (j * 7919) % n);
  }
}

void BM_MatchPairOurs(benchmark::State& state, internal::KernelIsa isa) {
  if ((isa == internal::KernelIsa::kAvx2 && !CpuHasAvx2()) ||
      (isa == internal::KernelIsa::kAvx512Vnni &&
       internal::BestKernelIsa() != internal::KernelIsa::kAvx512Vnni)) {
    state.SkipWithError("instruction set not available");
    return;
  }
  const int n = static_cast<int>(state.range(0));
  FeatureDescriptors d1, d2;
  MakeSiftLike(n, 1, &d1, &d2);
  internal::NearestTwo<int32_t> rows, cols;
  for (auto _ : state) {
    internal::NearestTwoU8(d1.data(), n, d2.data(), n, 128, isa, &rows, &cols);
    benchmark::DoNotOptimize(rows.idx.data());
  }
  state.counters["pairs/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_MatchPairOurs, avx512vnni, internal::KernelIsa::kAvx512Vnni)
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MatchPairOurs, avx2, internal::KernelIsa::kAvx2)
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MatchPairOurs, scalar, internal::KernelIsa::kScalar)
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// The whole public call: nearest two both ways + ratio test + distance + mutual check.
void BM_MatchDescriptorsBruteForce(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  FeatureDescriptors d1, d2;
  MakeSiftLike(n, 1, &d1, &d2);
  MatcherOptions o;
  o.type = MatcherType::kBruteForce;
  size_t matches = 0;
  for (auto _ : state) {
    const FeatureMatches m = MatchDescriptors(d1, d2, o);
    matches = m.size();
    benchmark::DoNotOptimize(m.data());
  }
  state.counters["matches"] = static_cast<double>(matches);
}
BENCHMARK(BM_MatchDescriptorsBruteForce)->Arg(2000)->Arg(8000)->Unit(benchmark::kMillisecond);

void BM_MatchDescriptorsFlann(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  FeatureDescriptors d1, d2;
  MakeSiftLike(n, 1, &d1, &d2);
  MatcherOptions o;
  o.type = MatcherType::kFlann;
  // Indices are built once per image in a run; only the queries are per pair.
  const FlannDescriptorIndex i1(d1, o), i2(d2, o);
  size_t matches = 0;
  for (auto _ : state) {
    const FeatureMatches m = MatchDescriptors(d1, d2, o, &i1, &i2);
    matches = m.size();
    benchmark::DoNotOptimize(m.data());
  }
  state.counters["matches"] = static_cast<double>(matches);
}
BENCHMARK(BM_MatchDescriptorsFlann)->Arg(2000)->Arg(8000)->Unit(benchmark::kMillisecond);

// OpenCV's brute force, k = 2 in one direction (ratio test and mutual check not included).
void BM_OpenCvBFMatcherKnn(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  FeatureDescriptors d1, d2;
  MakeSiftLike(n, 1, &d1, &d2);
  cv::Mat m1(n, 128, CV_8U, d1.data()), m2(n, 128, CV_8U, d2.data());
  cv::Mat f1, f2;
  m1.convertTo(f1, CV_32F);
  m2.convertTo(f2, CV_32F);
  cv::setNumThreads(1);
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  for (auto _ : state) {
    matcher.knnMatch(f1, f2, knn, 2);
    benchmark::DoNotOptimize(knn.data());
  }
}
BENCHMARK(BM_OpenCvBFMatcherKnn)->Arg(2000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvr

BENCHMARK_MAIN();
