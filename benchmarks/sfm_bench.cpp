// Bundle adjustment and mapping speed (Release build):
//   BM_BundleAdjustment/THREADS/SOLVER   a random model of the target size (36 views, 2,000
//       points seen by every view: 72,000 observations), 10 Levenberg-Marquardt iterations
//       forced; counters: seconds per iteration, residuals.
//   BM_BundleAdjustmentOrbit/THREADS     the same on an orbit with realistic tracks (each point
//       seen by about a third of the 36 views, ~2,000 keypoints per view).
//   BM_Mapper/THREADS                    the whole incremental mapper on that orbit's keypoints and
//       verified matches (36 views, ~2,000 keypoints each, 20% outlier matches); counters: the
//       time per stage and the median rotation error.
//   BM_AbsolutePoseRansac                P3P RANSAC + refinement on 1,500 correspondences, 10%
//       outliers (one image registration).
#include <benchmark/benchmark.h>

#include "../tests/sfm/sfm_test_scenes.h"
#include "mvr/core/random.h"
#include "mvr/estimators/absolute_pose.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/mapping.h"
#include "mvr/synth/random_model.h"

namespace mvr {
namespace {

// Poses rotated by 0.3 degrees and moved by 1% of the distance, points by 1 cm: a model to adjust.
Reconstruction Perturbed(const Reconstruction& gt, uint64_t seed) {
  Reconstruction rec = gt;
  Rng rng(seed);
  for (image_t id : rec.RegImageIds()) {
    Image& image = rec.GetImage(id);
    for (Point2D& p : image.points2D) p.xy += 0.5 * Eigen::Vector2d(rng.Normal(), rng.Normal());
    if (id == 1) continue;
    const Eigen::Vector3d axis =
        Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    image.cam_from_world.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * M_PI / 180, axis)) *
                                    image.cam_from_world.rotation;
    image.cam_from_world.translation +=
        0.05 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  }
  std::vector<point3D_t> ids;
  for (const auto& [id, p] : rec.Points3D()) ids.push_back(id);
  for (point3D_t id : ids)
    rec.GetPoint3D(id).xyz += 0.01 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  return rec;
}

void RunBA(benchmark::State& state, const Reconstruction& start) {
  BundleAdjustmentOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  o.min_residuals_per_thread = 1;  // the threads asked for, whatever the size
  o.max_num_iterations = 10;
  o.function_tolerance = 0;
  o.gradient_tolerance = 0;
  o.parameter_tolerance = 0;
  if (state.range(1) == 1) o.linear_solver = BALinearSolver::kSparseSchur;
  BundleAdjustmentConfig c;
  for (image_t id : start.RegImageIds()) c.images.insert(id);
  c.constant_poses.insert(1);
  c.scale_fixed_image = 2;
  c.scale_reference_image = 1;
  double per_iteration = 0, setup = 0;
  int runs = 0;
  size_t residuals = 0;
  for (auto _ : state) {
    state.PauseTiming();
    Reconstruction rec = start;
    state.ResumeTiming();
    const BundleAdjustmentSummary s = RunBundleAdjustment(o, c, &rec);
    per_iteration += s.SecondsPerIteration();
    setup += s.seconds_setup + s.seconds_preprocess;
    residuals = s.num_residuals;
    ++runs;
  }
  state.counters["s_per_iteration"] = per_iteration / runs;
  state.counters["s_setup"] = setup / runs;
  state.counters["residuals"] = static_cast<double>(residuals);
}

void BM_BundleAdjustment(benchmark::State& state) {
  static const Reconstruction start = [] {
    RandomModelOptions o;
    o.num_images = 36;
    o.num_points3D = 2000;
    o.random_seed = 1;
    return Perturbed(SynthesizeRandomModel(o), 2);
  }();
  RunBA(state, start);
}
BENCHMARK(BM_BundleAdjustment)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "sparse"})
    ->Unit(benchmark::kMillisecond);

const test::SyntheticSfmInput& Orbit36() {
  static const test::SyntheticSfmInput input = [] {
    test::SceneNoiseOptions noise;
    noise.random_seed = 4;
    return test::MakeSfmInput(test::MakeOrbitGroundTruth(36, 9000, 500, 640, 480, 3), noise);
  }();
  return input;
}

void BM_BundleAdjustmentOrbit(benchmark::State& state) {
  static const Reconstruction start = Perturbed(Orbit36().gt, 3);
  RunBA(state, start);
}
BENCHMARK(BM_BundleAdjustmentOrbit)
    ->ArgsProduct({{1, 2}, {0}})
    ->ArgNames({"threads", "sparse"})
    ->Unit(benchmark::kMillisecond);

void BM_Mapper(benchmark::State& state) {
  const test::SyntheticSfmInput& input = Orbit36();
  MappingOptions o;
  o.camera.model = "SIMPLE_RADIAL";
  o.camera.params = input.gt.GetCamera(1).params;
  o.num_threads = static_cast<int>(state.range(0));
  MappingResult result;
  for (auto _ : state) result = RunMapping(input.matches, input.features, o);
  const MapperStageTimes& t = result.summary.mapper.times;
  state.counters["registered"] = result.models.empty() ? 0 : result.models[0].NumRegImages();
  state.counters["rot_err_deg"] =
      result.models.empty() ? -1
                            : CompareModels(input.gt, result.models[0]).rotation_error_deg.median;
  state.counters["s_local_ba"] = t.local_ba;
  state.counters["s_global_ba"] = t.global_ba;
  state.counters["s_registration"] = t.registration;
  state.counters["s_triangulation"] = t.triangulation + t.retriangulation;
  state.counters["s_filtering"] = t.filtering;
  state.counters["s_other"] = t.total - t.local_ba - t.global_ba - t.registration -
                              t.triangulation - t.retriangulation - t.filtering;
  size_t iterations = 0;
  double ba_seconds = 0;
  for (const MapperBAEntry& e : result.summary.mapper.bundle_adjustments) {
    iterations += e.summary.num_iterations;
    ba_seconds += e.summary.seconds;
  }
  state.counters["ba_runs"] = result.summary.mapper.bundle_adjustments.size();
  state.counters["s_per_ba_iteration"] = iterations ? ba_seconds / iterations : 0;
}
BENCHMARK(BM_Mapper)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

void BM_AbsolutePoseRansac(benchmark::State& state) {
  Rng rng(5);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  const Rigid3d truth(q, Eigen::Vector3d(0.3, -0.2, 0.5));
  std::vector<Eigen::Vector2d> x;
  std::vector<Eigen::Vector3d> X;
  for (int i = 0; i < 1500; ++i) {
    const Eigen::Vector2d xn(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
    X.push_back(truth.Inverse() * (rng.Uniform(3, 8) * xn.homogeneous()));
    x.push_back(rng.Uniform() < 0.1
                    ? Eigen::Vector2d(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45))
                    : Eigen::Vector2d(xn + 0.001 * Eigen::Vector2d(rng.Normal(), rng.Normal())));
  }
  RansacOptions o;
  o.max_error = 8.0 / 500;
  for (auto _ : state) benchmark::DoNotOptimize(EstimateAbsolutePose(x, X, o));
}
BENCHMARK(BM_AbsolutePoseRansac)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvr
