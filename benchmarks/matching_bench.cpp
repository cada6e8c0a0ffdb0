// Matching kernels against their peers, measured in the same run: one pair of 2,000 SIFT-like
// descriptors each (ratio test + mutual check) with our brute force (each instruction set), FLANN,
// and OpenCV's cv::BFMatcher::knnMatch(k = 2) (the ratio test and the mutual check on top of it are
// not even counted for OpenCV).
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "../tests/estimators/two_view_test_problem.h"
#include "matching/bruteforce_kernels.h"
#include "mvr/core/cpu.h"
#include "mvr/core/random.h"
#include "mvr/io/feature_file.h"
#include "mvr/matching/descriptor_matcher.h"
#include "mvr/matching/matching.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/matching/two_view_geometry.h"
#include "mvr/pipeline/workspace.h"
#include "mvr/synth/random_model.h"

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

// Verification of one pair: 1,000 putative matches, 30% outliers, 0.5 px noise.
void BM_VerifyPair(benchmark::State& state) {
  const bool calibrated = state.range(0) != 0;
  Rng rng(3);
  const test::PixelTwoViewProblem p =
      test::MakePixelProblem(&rng, 1000, test::SceneKind::kGeneral, 0.5, 0.3);
  std::vector<Keypoint> k1(p.x1.size()), k2(p.x1.size());
  FeatureMatches matches;
  for (size_t i = 0; i < p.x1.size(); ++i) {
    k1[i].x = static_cast<float>(p.x1[i].x()), k1[i].y = static_cast<float>(p.x1[i].y());
    k2[i].x = static_cast<float>(p.x2[i].x()), k2[i].y = static_cast<float>(p.x2[i].y());
    matches.push_back({static_cast<point2D_t>(i), static_cast<point2D_t>(i)});
  }
  Camera c1 = Camera::Create(1, CameraModelId::kPinhole, p.K1(0, 0), 640, 480);
  c1.params = {p.K1(0, 0), p.K1(1, 1), p.K1(0, 2), p.K1(1, 2)};
  Camera c2 = c1;
  c2.params = {p.K2(0, 0), p.K2(1, 1), p.K2(0, 2), p.K2(1, 2)};
  if (!calibrated) c1 = c2 = GuessCamera(640, 480);
  size_t inliers = 0;
  for (auto _ : state) {
    const TwoViewGeometry g =
        EstimateTwoViewGeometry(c1, c2, calibrated, k1, k2, matches, TwoViewGeometryOptions());
    inliers = g.inlier_matches.size();
  }
  state.counters["inliers"] = static_cast<double>(inliers);
}
BENCHMARK(BM_VerifyPair)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// The whole stage on 36 images of a synthetic ring (about 2,000 features each, a point seen only
// from the side it faces), exhaustive pairs, known intrinsics, threads = range(0). Wall time.
void BM_Exhaustive36(benchmark::State& state) {
  RandomModelOptions ro;
  ro.num_images = 36;
  ro.num_points3D = 5000;
  ro.camera_model = CameraModelId::kSimplePinhole;
  ro.random_seed = 1;
  const Reconstruction model = SynthesizeRandomModel(ro);
  SyntheticFeatureOptions fo;
  fo.keypoint_noise_px = 0.5;
  fo.random_seed = 1;
  const SyntheticFeatures f = SynthesizeFeatures(model, fo);
  size_t total = 0;
  for (const FeatureSet& s : f.features) total += s.keypoints.size();
  MatchingOptions o;
  o.cameras = {model.GetCamera(1)};
  o.num_threads = static_cast<int>(state.range(0));
  o.show_progress = false;
  MatchingSummary summary;
  for (auto _ : state) {
    const MatchSet m = MatchFeatureSets(f.names, f.features, o, &summary);
    benchmark::DoNotOptimize(m.pairs.data());
  }
  state.counters["features/image"] = static_cast<double>(total) / f.features.size();
  state.counters["verified_pairs"] = summary.num_pairs_verified;
  state.counters["matching_s"] = summary.seconds_matching;
  state.counters["verification_s"] = summary.seconds_verification;
}
BENCHMARK(BM_Exhaustive36)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// The same on a real workspace when MVR_BENCH_WORKSPACE names one (features of a rendered
// scene), with MVR_BENCH_CAMERA "MODEL:P1,P2,..." as the known intrinsics and
// MVR_BENCH_MAX_FEATURES keeping the strongest N features per image (by response; 0 = all).
void BM_ExhaustiveWorkspace(benchmark::State& state) {
  const char* ws = std::getenv("MVR_BENCH_WORKSPACE");
  if (ws == nullptr) {
    state.SkipWithError("set MVR_BENCH_WORKSPACE to a workspace with features/");
    return;
  }
  const Workspace workspace(ws);
  const std::vector<std::string> names = workspace.ListFeatureImages();
  std::vector<FeatureSet> features;
  const char* maxf = std::getenv("MVR_BENCH_MAX_FEATURES");
  const int max_features = maxf ? std::atoi(maxf) : 0;
  size_t total = 0;
  for (const std::string& n : names) {
    FeatureSet s = ReadFeatureFile(workspace.FeaturePath(n));
    if (max_features > 0 && static_cast<int>(s.keypoints.size()) > max_features) {
      std::vector<int> order(s.keypoints.size());
      for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        return s.keypoints[a].response > s.keypoints[b].response;
      });
      FeatureSet t = s;
      t.keypoints.clear();
      t.descriptors.resize(max_features, s.descriptors.cols());
      for (int k = 0; k < max_features; ++k) {
        t.keypoints.push_back(s.keypoints[order[k]]);
        t.descriptors.row(k) = s.descriptors.row(order[k]);
      }
      s = std::move(t);
    }
    total += s.keypoints.size();
    features.push_back(std::move(s));
  }
  MatchingOptions o;
  if (const char* cam = std::getenv("MVR_BENCH_CAMERA")) {
    const std::string spec(cam);
    Camera c;
    c.camera_id = 1;
    c.model_id = CameraModelIdFromName(spec.substr(0, spec.find(':')));
    c.SetParamsFromString(spec.substr(spec.find(':') + 1));
    o.cameras = {c};
  }
  o.num_threads = static_cast<int>(state.range(0));
  o.show_progress = false;
  MatchingSummary summary;
  for (auto _ : state) {
    const MatchSet m = MatchFeatureSets(names, features, o, &summary);
    benchmark::DoNotOptimize(m.pairs.data());
  }
  state.counters["images"] = static_cast<double>(names.size());
  state.counters["features/image"] = static_cast<double>(total) / std::max<size_t>(1, names.size());
  state.counters["verified_pairs"] = summary.num_pairs_verified;
  state.counters["matching_s"] = summary.seconds_matching;
  state.counters["verification_s"] = summary.seconds_verification;
}
BENCHMARK(BM_ExhaustiveWorkspace)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace mvr
