#include "mvr/sfm/bundle_adjustment.h"

#include <gtest/gtest.h>

#include <ceres/ceres.h>

#include <limits>

#include "mvr/core/random.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/incremental_mapper.h"
#include "mvr/synth/random_model.h"
#include "sfm/reprojection_cost.h"
#include "test_support.h"

namespace mvr {
namespace {

using internal::kPoseSize;

// A random pose / point / intrinsics with the point in front of the camera.
struct Sample {
  double pose[kPoseSize];
  double point[3];
  std::vector<double> params;
};

Sample RandomSample(Rng* rng, CameraModelId model) {
  Sample s;
  const Eigen::Vector3d axis =
      Eigen::Vector3d(rng->Normal(), rng->Normal(), rng->Normal()).normalized();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(rng->Uniform(-M_PI, M_PI), axis));
  const Eigen::Vector3d t(rng->Uniform(-1, 1), rng->Uniform(-1, 1), rng->Uniform(-1, 1));
  s.pose[0] = q.x();
  s.pose[1] = q.y();
  s.pose[2] = q.z();
  s.pose[3] = q.w();
  for (int k = 0; k < 3; ++k) s.pose[4 + k] = t[k];
  // A point 3..6 in front, within the field of view.
  const Eigen::Vector3d in_cam(rng->Uniform(-1, 1), rng->Uniform(-1, 1), rng->Uniform(3, 6));
  const Eigen::Vector3d X = q.conjugate() * (in_cam - t);
  for (int k = 0; k < 3; ++k) s.point[k] = X[k];
  Camera camera = Camera::Create(1, model, rng->Uniform(400, 900), 640, 480);
  VisitCameraModel(model, [&](auto m) {
    using M = decltype(m);
    camera.params[M::kCx] += rng->Uniform(-10, 10);
    camera.params[M::kCy] += rng->Uniform(-10, 10);
    if (M::kFx != M::kFy) camera.params[M::kFy] *= rng->Uniform(0.95, 1.05);
    for (int k = 0; k < M::kNumExtraParams; ++k)
      camera.params[M::kExtraIdx + k] = rng->Uniform(-0.05, 0.05);
  });
  s.params = camera.params;
  return s;
}

TEST(ReprojectionCost, QuaternionJacobianMatchesNumeric) {
  Rng rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Sample s = RandomSample(&rng, CameraModelId::kPinhole);
    double J[12];
    internal::RotatedPointQuaternionJacobian(s.pose, s.point, J);
    // Along the unit sphere only (the analytic formula assumes a unit quaternion): compare the
    // derivatives along tangent directions.
    const Eigen::Quaterniond q(s.pose[3], s.pose[0], s.pose[1], s.pose[2]);
    const Eigen::Vector3d X(s.point[0], s.point[1], s.point[2]);
    const Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> Jq(J);
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      const double h = 1e-6;
      w[k] = h;
      const Eigen::Quaterniond dq(Eigen::AngleAxisd(h, w / h));
      const Eigen::Quaterniond qp = dq * q, qm = dq.conjugate() * q;
      const Eigen::Vector3d numeric = (qp * X - qm * X) / (2 * h);
      const Eigen::Vector4d dcoeffs = (qp.coeffs() - qm.coeffs()) / (2 * h);  // x, y, z, w
      const Eigen::Vector3d analytic = Jq * dcoeffs;
      EXPECT_LT((numeric - analytic).norm(), 1e-6 * (1 + numeric.norm()));
    }
  }
}

template <typename Model>
void CheckModelJacobians(CameraModelId id) {
  Rng rng(static_cast<uint64_t>(id) + 10);
  ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>> pose_manifold;
  for (int trial = 0; trial < 30; ++trial) {
    Sample s = RandomSample(&rng, id);
    const Eigen::Vector2d observed(rng.Uniform(0, 640), rng.Uniform(0, 480));
    internal::ReprojectionCost<Model> analytic(observed);
    std::unique_ptr<ceres::CostFunction> autodiff(
        internal::ReprojectionCostAutoDiff<Model>::Create(observed));
    const double* params[3] = {s.pose, s.point, s.params.data()};
    // 1. Ambient Jacobians equal automatic differentiation of the templated projection.
    double r_a[2], r_b[2];
    double Ja0[2 * kPoseSize], Ja1[6], Ja2[2 * Model::kNumParams];
    double Jb0[2 * kPoseSize], Jb1[6], Jb2[2 * Model::kNumParams];
    double* Ja[3] = {Ja0, Ja1, Ja2};
    double* Jb[3] = {Jb0, Jb1, Jb2};
    ASSERT_TRUE(analytic.Evaluate(params, r_a, Ja));
    ASSERT_TRUE(autodiff->Evaluate(params, r_b, Jb));
    EXPECT_NEAR(r_a[0], r_b[0], 1e-9);
    EXPECT_NEAR(r_a[1], r_b[1], 1e-9);
    // The quaternion columns differ off the unit sphere's tangent (the formulas agree only for
    // unit quaternions), so compare the pose block through the manifold's PlusJacobian.
    double plus[kPoseSize * 6];
    pose_manifold.PlusJacobian(s.pose, plus);
    const Eigen::Map<Eigen::Matrix<double, kPoseSize, 6, Eigen::RowMajor>> P(plus);
    const Eigen::Matrix<double, 2, 6> La =
        Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>>(Ja0) * P;
    const Eigen::Matrix<double, 2, 6> Lb =
        Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>>(Jb0) * P;
    EXPECT_LT((La - Lb).norm(), 1e-8 * (1 + Lb.norm()));
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(Ja1[i], Jb1[i], 1e-8 * (1 + std::abs(Jb1[i])));
    for (int i = 0; i < 2 * Model::kNumParams; ++i) {
      EXPECT_NEAR(Ja2[i], Jb2[i], 1e-8 * (1 + std::abs(Jb2[i])));
    }
    // 2. Central differences on the ambient parameters of each block (test_support's
    // NumericJacobian). Ceres 2.1's GradientChecker is not used: on this cost it reports numeric
    // derivatives for the quaternion coordinates that disagree with central differences at every
    // step size (and it fails Ceres' own AutoDiffCostFunction of the same projection identically).
    const int sizes[3] = {kPoseSize, 3, Model::kNumParams};
    const double* jac[3] = {Ja0, Ja1, Ja2};
    for (int block = 0; block < 3; ++block) {
      Eigen::VectorXd x0 = Eigen::Map<const Eigen::VectorXd>(params[block], sizes[block]);
      const Eigen::MatrixXd numeric = test::NumericJacobian(
          [&](const Eigen::VectorXd& x) {
            const double* p[3] = {params[0], params[1], params[2]};
            p[block] = x.data();
            Eigen::VectorXd r(2);
            analytic.Evaluate(p, r.data(), nullptr);
            return r;
          },
          x0, 1e-7);
      const Eigen::MatrixXd user =
          Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              jac[block], 2, sizes[block]);
      EXPECT_LT((numeric - user).norm(), 1e-5 * (1 + user.norm())) << "block " << block;
    }
    // 3. Tangent space: central differences through the manifold's Plus.
    for (int k = 0; k < 6; ++k) {
      const double h = 1e-6;
      double delta[6] = {0, 0, 0, 0, 0, 0};
      double plus_pose[kPoseSize], minus_pose[kPoseSize];
      delta[k] = h;
      pose_manifold.Plus(s.pose, delta, plus_pose);
      delta[k] = -h;
      pose_manifold.Plus(s.pose, delta, minus_pose);
      double rp[2], rm[2];
      const double* pp[3] = {plus_pose, s.point, s.params.data()};
      const double* pm[3] = {minus_pose, s.point, s.params.data()};
      ASSERT_TRUE(analytic.Evaluate(pp, rp, nullptr));
      ASSERT_TRUE(analytic.Evaluate(pm, rm, nullptr));
      for (int r = 0; r < 2; ++r) {
        const double numeric = (rp[r] - rm[r]) / (2 * h);
        EXPECT_NEAR(La(r, k), numeric, 1e-5 * (1 + std::abs(numeric)))
            << "row " << r << " col " << k;
      }
    }
  }
}

TEST(ReprojectionCost, AnalyticJacobiansOfEveryModel) {
  CheckModelJacobians<SimplePinholeCameraModel>(CameraModelId::kSimplePinhole);
  CheckModelJacobians<PinholeCameraModel>(CameraModelId::kPinhole);
  CheckModelJacobians<SimpleRadialCameraModel>(CameraModelId::kSimpleRadial);
  CheckModelJacobians<RadialCameraModel>(CameraModelId::kRadial);
  CheckModelJacobians<OpenCVCameraModel>(CameraModelId::kOpenCV);
}

// A random model with noisy observations and perturbed poses/points: the adjustment's input.
struct Problem {
  Reconstruction gt;
  Reconstruction start;
};

Problem MakeProblem(uint64_t seed, double pixel_noise, double rotation_noise_deg,
                    double center_noise, CameraModelId model = CameraModelId::kSimpleRadial) {
  RandomModelOptions o;
  o.num_images = 12;
  o.num_points3D = 400;
  o.camera_model = model;
  o.distortion =
      model == CameraModelId::kSimplePinhole || model == CameraModelId::kPinhole ? 0.0 : -0.05;
  o.random_seed = seed;
  Problem p;
  p.gt = SynthesizeRandomModel(o);
  p.start = p.gt;
  Rng rng(seed + 100);
  for (image_t id : p.start.RegImageIds()) {
    Image& image = p.start.GetImage(id);
    for (Point2D& pt : image.points2D)
      pt.xy += pixel_noise * Eigen::Vector2d(rng.Normal(), rng.Normal());
    if (id == 1) continue;  // the gauge image stays exact
    const Eigen::Vector3d axis =
        Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    const Eigen::Vector3d c =
        image.ProjectionCenter() +
        center_noise * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    image.cam_from_world.rotation =
        (Eigen::Quaterniond(Eigen::AngleAxisd(rotation_noise_deg * M_PI / 180, axis)) *
         image.cam_from_world.rotation)
            .normalized();
    image.cam_from_world.translation = -(image.cam_from_world.rotation * c);
  }
  std::vector<point3D_t> ids;
  for (const auto& [id, pt] : p.start.Points3D()) ids.push_back(id);
  for (point3D_t id : ids) {
    p.start.GetPoint3D(id).xyz += 0.02 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  }
  return p;
}

BundleAdjustmentConfig GlobalConfig(const Reconstruction& rec) {
  BundleAdjustmentConfig c;
  for (image_t id : rec.RegImageIds()) c.images.insert(id);
  c.constant_poses.insert(1);
  c.scale_fixed_image = 2;
  c.scale_reference_image = 1;
  return c;
}

TEST(BundleAdjustment, RecoversPerturbedModelAndHoldsTheGauge) {
  Problem p = MakeProblem(1, 0.5, 1.0, 0.05);
  const Rigid3d first = p.start.GetImage(1).cam_from_world;
  const double d0 =
      (p.start.GetImage(2).ProjectionCenter() - p.start.GetImage(1).ProjectionCenter()).norm();
  BundleAdjustmentOptions options;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-10;
  const BundleAdjustmentSummary s = RunBundleAdjustment(options, GlobalConfig(p.start), &p.start);
  ASSERT_TRUE(s.success) << s.message;
  EXPECT_GT(s.num_iterations, 0);
  EXPECT_LT(s.final_cost, s.initial_cost);
  EXPECT_EQ(s.num_variable_images, 11u);
  EXPECT_EQ(s.num_constant_images, 1u);
  EXPECT_EQ(s.num_residuals, 2 * p.start.ComputeNumObservations());
  // RMS of the residuals close to the noise (0.5 px per axis, fewer degrees of freedom).
  EXPECT_NEAR(s.FinalRms(), 0.5 * std::sqrt(2.0), 0.15);
  const ModelComparison c = CompareModels(p.gt, p.start);
  EXPECT_LT(c.rotation_error_deg.max, 0.1);
  EXPECT_LT(c.center_error_rel.max, 1e-3);
  // Gauge: the first pose is untouched, the scale reference distance kept.
  EXPECT_EQ(p.start.GetImage(1).cam_from_world.rotation.coeffs(), first.rotation.coeffs());
  EXPECT_EQ(p.start.GetImage(1).cam_from_world.translation, first.translation);
  const double d1 =
      (p.start.GetImage(2).ProjectionCenter() - p.start.GetImage(1).ProjectionCenter()).norm();
  EXPECT_NEAR(d1 / d0, 1.0, 1e-6);
}

TEST(BundleAdjustment, FinalAdjustmentTakesThePosesFromTheLongTracks) {
  Problem p = MakeProblem(7, 0.5, 0.5, 0.02);
  // Cut a third of the points down to two observations: short tracks.
  size_t k = 0;
  std::vector<point3D_t> short_ids;
  for (auto& [id, pt] : p.start.Points3D()) {
    if (++k % 3 || pt.track.size() < 3) continue;
    short_ids.push_back(id);
  }
  for (point3D_t id : short_ids) {
    while (p.start.GetPoint3D(id).track.size() > 2) {
      const TrackElement el = p.start.GetPoint3D(id).track.back();
      p.start.DeleteObservation(el.image_id, el.point2D_idx);
    }
  }
  ASSERT_GT(short_ids.size(), 50u);
  // The poses equal those of an adjustment without the short tracks at all.
  Reconstruction without = p.start;
  for (point3D_t id : short_ids) without.DeletePoint3D(id);
  BundleAdjustmentOptions options;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-12;
  options.num_threads = 1;
  ASSERT_TRUE(RunBundleAdjustment(options, GlobalConfig(without), &without).success);
  const BundleAdjustmentSummary s =
      RunFinalBundleAdjustment(options, GlobalConfig(p.start), 3, &p.start);
  ASSERT_TRUE(s.success) << s.message;
  for (image_t id : p.start.RegImageIds()) {
    EXPECT_LT((p.start.GetImage(id).cam_from_world.translation -
               without.GetImage(id).cam_from_world.translation)
                  .norm(),
              1e-9);
  }
  // The short tracks' points were adjusted to the final poses (their perturbation removed).
  p.start.UpdatePointErrors();
  for (point3D_t id : short_ids) EXPECT_LT(p.start.GetPoint3D(id).error, 2.0) << id;
  // min_track_length 2 is the plain adjustment.
  Reconstruction plain = without;
  const BundleAdjustmentSummary s2 =
      RunFinalBundleAdjustment(options, GlobalConfig(plain), 2, &plain);
  EXPECT_EQ(s2.num_residuals, 2 * plain.ComputeNumObservations());
}

TEST(BundleAdjustment, EveryLinearSolverReachesTheSameOptimum) {
  Problem p = MakeProblem(2, 0.5, 0.5, 0.02);
  std::vector<Reconstruction> results;
  for (BALinearSolver solver : {BALinearSolver::kDenseSchur, BALinearSolver::kSparseSchur,
                                BALinearSolver::kIterativeSchur}) {
    Reconstruction rec = p.start;
    BundleAdjustmentOptions options;
    options.linear_solver = solver;
    options.max_num_iterations = 200;
    options.function_tolerance = 1e-12;
    options.gradient_tolerance = 1e-12;
    options.parameter_tolerance = 1e-12;
    const BundleAdjustmentSummary s = RunBundleAdjustment(options, GlobalConfig(rec), &rec);
    ASSERT_TRUE(s.success) << s.linear_solver << ": " << s.message;
    results.push_back(rec);
  }
  for (size_t k = 1; k < results.size(); ++k) {
    for (image_t id : results[0].RegImageIds()) {
      EXPECT_LT(
          (results[k].GetImage(id).ProjectionCenter() - results[0].GetImage(id).ProjectionCenter())
              .norm(),
          1e-5);
    }
  }
  BundleAdjustmentOptions o;
  EXPECT_EQ(ChooseLinearSolver(o, 10), BALinearSolver::kDenseSchur);
  EXPECT_EQ(ChooseLinearSolver(o, 500), BALinearSolver::kSparseSchur);
  EXPECT_EQ(ChooseLinearSolver(o, 5000), BALinearSolver::kIterativeSchur);
}

TEST(BundleAdjustment, RefinesOnlyTheRequestedIntrinsics) {
  Problem p = MakeProblem(3, 0.3, 0.2, 0.01);
  Camera& camera = p.start.GetCamera(1);
  const double true_f = camera.params[0];
  const double true_k = camera.params[3];
  camera.params[0] *= 1.03;  // focal 3% off
  camera.params[3] = 0.0;    // distortion unknown
  const std::vector<double> start = camera.params;
  {
    Reconstruction rec = p.start;
    BundleAdjustmentOptions o;  // intrinsics fixed
    ASSERT_TRUE(RunBundleAdjustment(o, GlobalConfig(rec), &rec).success);
    EXPECT_EQ(rec.GetCamera(1).params, start);
  }
  {
    Reconstruction rec = p.start;
    BundleAdjustmentOptions o;
    o.refine_focal_length = true;
    o.refine_extra_params = true;
    o.max_num_iterations = 100;
    ASSERT_TRUE(RunBundleAdjustment(o, GlobalConfig(rec), &rec).success);
    const std::vector<double>& r = rec.GetCamera(1).params;
    EXPECT_NEAR(r[0] / true_f, 1.0, 2e-3);
    EXPECT_NEAR(r[3], true_k, 5e-3);
    EXPECT_EQ(r[1], start[1]);  // principal point held
    EXPECT_EQ(r[2], start[2]);
  }
}

// The covariance's standard deviations must describe how the refined intrinsics actually vary
// with the noise: compared with their spread over many noise draws of one scene.
TEST(BundleAdjustment, IntrinsicsStdMatchesTheSpreadOverNoiseDraws) {
  RandomModelOptions ro;
  ro.num_images = 12;
  ro.num_points3D = 200;
  ro.random_seed = 5;
  const Reconstruction gt = SynthesizeRandomModel(ro);
  const double noise = 0.5;
  const int draws = 30;
  std::vector<std::vector<double>> values(3), stds(3);  // f, cx, cy
  for (int d = 0; d < draws; ++d) {
    Reconstruction rec = gt;
    Rng rng(1000 + d);
    for (image_t id : rec.RegImageIds()) {
      for (Point2D& pt : rec.GetImage(id).points2D)
        pt.xy += noise * Eigen::Vector2d(rng.Normal(), rng.Normal());
    }
    BundleAdjustmentOptions o;
    o.refine_focal_length = o.refine_principal_point = true;
    o.max_num_iterations = 100;
    o.function_tolerance = 1e-12;
    o.compute_intrinsics_std = true;
    o.num_threads = 1;
    const BundleAdjustmentSummary s = RunBundleAdjustment(o, GlobalConfig(rec), &rec);
    ASSERT_TRUE(s.success) << s.message;
    ASSERT_EQ(s.intrinsics_std.count(1), 1u);
    const std::vector<double>& sd = s.intrinsics_std.at(1);
    ASSERT_EQ(sd.size(), 4u);  // SIMPLE_RADIAL: f, cx, cy, k
    EXPECT_EQ(sd[3], 0.0);     // held
    const std::vector<double>& params = rec.GetCamera(1).params;
    for (int k = 0; k < 3; ++k) {
      values[k].push_back(params[k]);
      stds[k].push_back(sd[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    double mean = 0, var = 0, reported = 0;
    for (double v : values[k]) mean += v / draws;
    for (double v : values[k]) var += (v - mean) * (v - mean) / (draws - 1);
    for (double v : stds[k]) reported += v / draws;
    ASSERT_GT(reported, 0.0);
    // 30 draws estimate a standard deviation within about 13 % (one sigma).
    EXPECT_NEAR(std::sqrt(var) / reported, 1.0, 0.4) << "parameter " << k;
  }
  // Not asked for: not computed.
  Reconstruction rec = gt;
  BundleAdjustmentOptions o;
  o.refine_focal_length = true;
  EXPECT_TRUE(RunBundleAdjustment(o, GlobalConfig(rec), &rec).intrinsics_std.empty());
}

TEST(BundleAdjustment, LocalAdjustmentHoldsTheOtherPoses) {
  Problem p = MakeProblem(4, 0.5, 0.5, 0.02);
  BundleAdjustmentConfig c;
  c.images = {5, 6, 7};
  const Reconstruction before = p.start;
  const BundleAdjustmentSummary s = RunBundleAdjustment({}, c, &p.start);
  ASSERT_TRUE(s.success);
  EXPECT_EQ(s.num_variable_images, 3u);
  for (image_t id : p.start.RegImageIds()) {
    const bool moved = !(p.start.GetImage(id).cam_from_world.translation ==
                         before.GetImage(id).cam_from_world.translation);
    EXPECT_EQ(moved, c.images.count(id) > 0) << "image " << id;
  }
}

TEST(BundleAdjustment, RobustLossResistsGrossOutliers) {
  Problem p = MakeProblem(5, 0.3, 0.3, 0.01);
  Rng rng(9);
  for (image_t id : p.start.RegImageIds()) {
    for (Point2D& pt : p.start.GetImage(id).points2D) {
      if (rng.Uniform() < 0.05)
        pt.xy += Eigen::Vector2d(rng.Uniform(-30, 30), rng.Uniform(-30, 30));
    }
  }
  double errors[2];
  int k = 0;
  for (LossType loss : {LossType::kTrivial, LossType::kCauchy}) {
    Reconstruction rec = p.start;
    BundleAdjustmentOptions o;
    o.loss = loss;
    o.loss_scale = 1.0;
    o.max_num_iterations = 100;
    ASSERT_TRUE(RunBundleAdjustment(o, GlobalConfig(rec), &rec).success);
    errors[k++] = CompareModels(p.gt, rec).rotation_error_deg.median;
  }
  EXPECT_LT(errors[1], 0.5 * errors[0]) << "trivial " << errors[0] << " cauchy " << errors[1];
  EXPECT_EQ(LossTypeFromName("soft_l1"), LossType::kSoftL1);
  EXPECT_THROW(LossTypeFromName("l3"), OptionError);
}

TEST(BundleAdjustment, ResidualSigmaIsTheNoiseOfOneAxis) {
  for (const double noise : {0.3, 0.8}) {
    Problem p = MakeProblem(11, noise, 0, 0);
    Reconstruction rec = p.gt;  // exact poses and points, noisy observations
    for (image_t id : rec.RegImageIds()) rec.GetImage(id).points2D = p.start.GetImage(id).points2D;
    std::vector<point3D_t> ids;
    for (const auto& [id, pt] : rec.Points3D()) ids.push_back(id);
    EXPECT_NEAR(ResidualSigma(rec, ids), noise, 0.05 * noise);
    // Gross outliers hardly move it (a median, not a mean).
    Rng rng(3);
    for (image_t id : rec.RegImageIds()) {
      for (Point2D& pt : rec.GetImage(id).points2D) {
        if (rng.Uniform() < 0.05) pt.xy += Eigen::Vector2d(rng.Uniform(-30, 30), 25);
      }
    }
    EXPECT_NEAR(ResidualSigma(rec, ids), noise, 0.12 * noise);
  }
  EXPECT_EQ(ResidualSigma(Reconstruction(), {}), 0.0);
}

// A fifth of one image's observations a few pixels off in one direction (wrong matches the
// 4 px filter keeps): least squares tilts that image towards them; the final adjustment's
// residual-scaled Huber loss holds it on the rest.
TEST(BundleAdjustment, ResidualScaledLossHoldsAnImageAgainstBiasedObservations) {
  Problem p = MakeProblem(12, 0.15, 0.2, 0.01, CameraModelId::kPinhole);
  Rng rng(4);
  constexpr image_t kPulled = 6;
  Reconstruction clean = p.start;  // the same model without the biased observations
  std::vector<point2D_t> biased;
  Image& pulled = p.start.GetImage(kPulled);
  for (point2D_t k = 0; k < pulled.points2D.size(); ++k) {
    if (!pulled.points2D[k].HasPoint3D() || rng.Uniform() >= 0.2) continue;
    pulled.points2D[k].xy += Eigen::Vector2d(3.0, 1.5);
    biased.push_back(k);
  }
  ASSERT_GT(biased.size(), 50u);
  for (point2D_t k : biased) clean.DeleteObservation(kPulled, k);
  BundleAdjustmentOptions robust = IncrementalMapperOptions::DefaultFinalBA();
  robust.num_threads = 1;
  ASSERT_EQ(robust.loss, LossType::kHuber);
  ASSERT_GT(robust.loss_scale_sigmas, 0);
  BundleAdjustmentOptions squares = robust;
  squares.loss = LossType::kTrivial;
  // The final adjustment follows the mapper's adjustments: its scale comes from a model that has
  // converged once.
  ASSERT_TRUE(RunBundleAdjustment(squares, GlobalConfig(p.start), &p.start).success);
  ASSERT_TRUE(RunBundleAdjustment(squares, GlobalConfig(clean), &clean).success);
  Reconstruction a = p.start, b = p.start;
  ASSERT_TRUE(RunFinalBundleAdjustment(squares, GlobalConfig(a), 3, &a).success);
  ASSERT_TRUE(RunFinalBundleAdjustment(robust, GlobalConfig(b), 3, &b).success);
  // How far the biased observations moved the image from where the others put it.
  auto pull_deg = [&](const Reconstruction& rec) {
    const Eigen::Quaterniond d = rec.GetImage(kPulled).cam_from_world.rotation *
                                 clean.GetImage(kPulled).cam_from_world.rotation.inverse();
    return Eigen::AngleAxisd(d).angle() * 180 / M_PI;
  };
  EXPECT_GT(pull_deg(a), 0.01);  // the bias matters to least squares
  EXPECT_LT(pull_deg(b), 0.5 * pull_deg(a))
      << "least squares " << pull_deg(a) << " deg, robust " << pull_deg(b) << " deg";
  // The other images lose nothing.
  EXPECT_LT(CompareModels(p.gt, b).rotation_error_deg.median,
            1.1 * CompareModels(p.gt, a).rotation_error_deg.median + 1e-4);
}

// On plain Gaussian noise, wide or narrow, the residual-scaled loss bends beyond the bulk of the
// residuals and gives the least-squares answer's accuracy.
TEST(BundleAdjustment, ResidualScaledLossKeepsLeastSquaresAccuracyOnNoise) {
  for (const double noise : {0.2, 0.9}) {
    Problem p = MakeProblem(13, noise, 0.3, 0.01, CameraModelId::kPinhole);
    BundleAdjustmentOptions robust = IncrementalMapperOptions::DefaultFinalBA();
    robust.num_threads = 1;
    BundleAdjustmentOptions squares = robust;
    squares.loss = LossType::kTrivial;
    ASSERT_TRUE(RunBundleAdjustment(squares, GlobalConfig(p.start), &p.start).success);
    Reconstruction a = p.start, b = p.start;
    ASSERT_TRUE(RunFinalBundleAdjustment(squares, GlobalConfig(a), 3, &a).success);
    ASSERT_TRUE(RunFinalBundleAdjustment(robust, GlobalConfig(b), 3, &b).success);
    const double ea = CompareModels(p.gt, a).rotation_error_deg.median;
    const double eb = CompareModels(p.gt, b).rotation_error_deg.median;
    EXPECT_LT(eb, 1.1 * ea) << "noise " << noise << ": least squares " << ea << ", robust " << eb;
  }
}

TEST(BundleAdjustment, FailedSolveLeavesNoNaN) {
  Problem p = MakeProblem(6, 0.3, 0.3, 0.01);
  p.start.GetImage(3).points2D[0].xy.x() = std::numeric_limits<double>::quiet_NaN();
  const Reconstruction before = p.start;
  const BundleAdjustmentSummary s = RunBundleAdjustment({}, GlobalConfig(p.start), &p.start);
  EXPECT_FALSE(s.success);
  for (image_t id : p.start.RegImageIds()) {
    EXPECT_TRUE(p.start.GetImage(id).cam_from_world.translation.allFinite());
    EXPECT_EQ(p.start.GetImage(id).cam_from_world.translation,
              before.GetImage(id).cam_from_world.translation);
  }
  for (const auto& [id, pt] : p.start.Points3D()) EXPECT_TRUE(pt.xyz.allFinite());
}

TEST(BundleAdjustment, OptionsAreChecked) {
  BundleAdjustmentOptions o;
  o.loss_scale = 0;
  EXPECT_THROW(o.Check(), OptionError);
  o = {};
  o.loss_scale_sigmas = -1;
  EXPECT_THROW(o.Check(), OptionError);
  o = {};
  o.max_images_sparse_schur = 1;
  EXPECT_THROW(o.Check(), OptionError);
}

}  // namespace
}  // namespace mvr
