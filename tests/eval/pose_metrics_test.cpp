#include "mvr/eval/pose_metrics.h"

#include <gtest/gtest.h>

#include <limits>

#include "mvr/eval/model_perturbation.h"
#include "mvr/synth/random_model.h"

namespace mvr {
namespace {

Reconstruction Model() {
  RandomModelOptions o;
  o.num_images = 30;
  o.num_points3D = 100;
  o.random_seed = 4;
  return SynthesizeRandomModel(o);
}

TEST(ComputeAuc, HandComputedCases) {
  // All errors zero: the recall is 1 from e = 0 on, AUC = 1.
  EXPECT_NEAR(ComputeAuc({0, 0, 0, 0}, {1})[0], 1.0, 1e-12);
  // All failed.
  EXPECT_NEAR(ComputeAuc({INFINITY, INFINITY}, {5})[0], 0.0, 1e-12);
  // Errors {1, 3}, threshold 4: recall rises linearly 0 -> 0.5 over [0, 1], 0.5 -> 1 over [1, 3],
  // then stays 1 to 4: area = 0.25 + 1.5 + 1 = 2.75, AUC = 2.75 / 4.
  EXPECT_NEAR(ComputeAuc({3, 1}, {4})[0], 2.75 / 4, 1e-12);
  // Same errors, threshold 2 cuts inside the second segment: area = 0.25 + (2 - 1) * 0.5 = 0.75.
  EXPECT_NEAR(ComputeAuc({3, 1}, {2})[0], 0.75 / 2, 1e-12);
  // Half of the pairs failed: AUC at most 0.5.
  EXPECT_LE(ComputeAuc({0, 0, INFINITY, INFINITY}, {10})[0], 0.5 + 1e-12);
}

TEST(Statistics, MedianAndPercentile) {
  const Statistics s = Statistics::Of({5, 1, 3, 2, 4});
  EXPECT_EQ(s.median, 3);
  EXPECT_EQ(s.mean, 3);
  EXPECT_EQ(s.max, 5);
  EXPECT_EQ(s.p90, 5);
  EXPECT_EQ(Statistics::Of({1, 2, 3, 4}).median, 2.5);
}

TEST(CompareModels, IdenticalModelsHaveZeroError) {
  const Reconstruction gt = Model();
  const ModelComparison c = CompareModels(gt, gt);
  EXPECT_TRUE(c.aligned);
  EXPECT_EQ(c.num_registered, 30u);
  EXPECT_DOUBLE_EQ(c.registration_rate, 1.0);
  EXPECT_LT(c.rotation_error_deg.max, 1e-6);
  EXPECT_LT(c.center_error_rel.max, 1e-10);
  for (double a : c.auc) EXPECT_GT(a, 0.9999);
  EXPECT_NEAR(c.extent, 10.0, 0.2);  // ring of radius 5
}

TEST(CompareModels, KnownSim3WithRotationNoiseReportsTheNoise) {
  const Reconstruction gt = Model();
  Reconstruction est = gt;
  ModelPerturbationOptions p;
  p.new_from_old =
      Sim3d(0.37, Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d(0, 0.6, 0.8))),
            Eigen::Vector3d(-4, 100, 3));
  p.rotation_noise_deg = 0.1;
  p.random_seed = 1;
  PerturbModel(p, &est);
  const ModelComparison c = CompareModels(gt, est);
  ASSERT_TRUE(c.aligned);
  EXPECT_NEAR(c.gt_from_est.scale, 1.0 / 0.37, 1e-9);
  EXPECT_NEAR(c.rotation_error_deg.median, 0.1, 1e-6);
  EXPECT_NEAR(c.rotation_error_deg.max, 0.1, 1e-6);
  EXPECT_LT(c.center_error.max, 1e-9);  // centres untouched by rotation noise
  // Relative rotations are off by up to 0.2 deg: AUC at 1 deg is high but below 1.
  EXPECT_GT(c.auc[0], 0.8);
  EXPECT_LT(c.auc[0], 0.95);
}

TEST(CompareModels, CentreNoiseAndMissingImages) {
  const Reconstruction gt = Model();
  Reconstruction est = gt;
  ModelPerturbationOptions p;
  p.center_noise = 0.01;
  p.random_seed = 2;
  PerturbModel(p, &est);
  est.DeRegisterImage(5);
  est.DeRegisterImage(6);
  const ModelComparison c = CompareModels(gt, est);
  EXPECT_EQ(c.num_registered, 28u);
  EXPECT_NEAR(c.registration_rate, 28.0 / 30.0, 1e-12);
  // Least squares alignment absorbs part of the noise; the median stays near the noise.
  EXPECT_GT(c.center_error.median, 0.003);
  EXPECT_LT(c.center_error.median, 0.015);
  // Pairs with an unregistered image fail: 57 of 435 pairs, so AUC < 1 - 57/435.
  for (double a : c.auc) EXPECT_LT(a, 1.0 - 57.0 / 435.0 + 1e-9);
}

TEST(CompareModels, RobustAlignmentResistsOutlierCameras) {
  const Reconstruction gt = Model();
  Reconstruction est = gt;
  // Three cameras moved far away (e.g. registered wrongly).
  for (image_t id : {3u, 9u, 17u}) {
    Image& im = est.GetImage(id);
    const Eigen::Vector3d c = im.ProjectionCenter() + Eigen::Vector3d(3, 0, 0);
    im.cam_from_world.translation = -(im.cam_from_world.rotation * c);
  }
  ModelComparisonOptions o;
  const ModelComparison plain = CompareModels(gt, est, o);
  o.robust_alignment = true;
  const ModelComparison robust = CompareModels(gt, est, o);
  EXPECT_EQ(robust.num_alignment_inliers, 27u);
  EXPECT_LT(robust.center_error.median, 1e-9);
  EXPECT_GT(plain.center_error.median, 1e-3);
}

TEST(CompareModels, TooFewCamerasCannotBeAligned) {
  const Reconstruction gt = Model();
  Reconstruction est = gt;
  for (image_t id : gt.RegImageIds()) {
    if (id > 2) est.DeRegisterImage(id);
  }
  const ModelComparison c = CompareModels(gt, est);
  EXPECT_FALSE(c.aligned);
  EXPECT_EQ(c.num_registered, 2u);
  EXPECT_NO_THROW(FormatModelComparison(c));
  EXPECT_NE(ModelComparisonToJson(c).find("\"aligned\": false"), std::string::npos);
}

}  // namespace
}  // namespace mvr
