#include "mvr/sfm/loop_closure.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/eval/sfm_metrics.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/pose_graph.h"
#include "sfm_test_util.h"

namespace mvr {
namespace {

Sim3d Drift(double t) {
  // Grows along the sequence: up to 6 degrees of yaw, 8% scale and a 0.8 sideways shift.
  return Sim3d(
      1.0 + 0.08 * t,
      Eigen::Quaterniond(Eigen::AngleAxisd(6.0 * M_PI / 180 * t, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(0.8 * t, 0.0, 0.0));
}

TEST(PoseGraph, SpreadsALoopCorrectionOverTheChain) {
  // Ground truth: 24 poses on a circle; measured relative poses are exact; the start has
  // accumulated rotation and scale drift. A loop edge between the last and the first pose pulls
  // everything back.
  const int n = 24;
  std::map<image_t, Sim3d> truth, poses;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitZ()));
    const Eigen::Vector3d c(10 * std::cos(a), 10 * std::sin(a), 0);
    truth[i + 1] = Sim3d(1.0, q, -(q * c));
  }
  std::vector<PoseGraphEdge> edges;
  for (int i = 1; i <= n; ++i) {
    for (int d = 1; d <= 2; ++d) {
      const int j = i + d;
      if (j > n) continue;
      edges.push_back(
          {static_cast<image_t>(i), static_cast<image_t>(j), truth[i] * truth[j].Inverse(), 1.0});
    }
  }
  edges.push_back({static_cast<image_t>(n), 1, truth[n] * truth[1].Inverse(), 10.0});
  for (int i = 1; i <= n; ++i) {
    const double t = static_cast<double>(i - 1) / (n - 1);
    poses[i] = truth[i] * Drift(t).Inverse();  // cam_from_world in a drifting world
  }
  const Sim3d fixed_before = poses[1];
  const PoseGraphSummary s = OptimizeSim3PoseGraph(edges, {1}, {}, &poses);
  ASSERT_TRUE(s.success) << s.message;
  EXPECT_EQ(s.num_nodes, static_cast<size_t>(n));
  EXPECT_LT(s.final_cost, 1e-12 + 1e-6 * s.initial_cost);
  EXPECT_EQ(poses[1].translation, fixed_before.translation);
  for (int i = 1; i <= n; ++i) {
    EXPECT_LT(RotationDistanceDeg(poses[i].rotation, truth[i].rotation), 1e-3) << i;
    EXPECT_NEAR(poses[i].scale, 1.0, 1e-5) << i;
    const Eigen::Vector3d c_est = poses[i].Inverse().translation;
    const Eigen::Vector3d c_true = truth[i].Inverse().translation;
    EXPECT_LT((c_est - c_true).norm(), 1e-4) << i;
  }
}

TEST(LoopClosure, CorrectsInjectedDriftAndMergesTheDuplicates) {
  // A walk around a loop registered at drifted poses (a smoothly growing Sim(3), as monocular
  // drift) and triangulated in order: at the loop the last images' points duplicate the first
  // images' points, far apart.
  const int n = 40;
  const Reconstruction gt = test::MakeWalkGroundTruth(n, 12000, 500, 640, 480, 7);
  test::SceneNoiseOptions noise;
  noise.pixel_noise = 0.3;
  noise.random_seed = 8;
  test::GraphFixture f(gt, noise);
  Triangulator triangulator(f.graph, &f.rec, {});
  for (image_t id = 1; id <= static_cast<image_t>(n); ++id) {
    const double t = static_cast<double>(id - 1) / (n - 1);
    const Rigid3d truth = gt.GetImage(id).cam_from_world;
    f.rec.RegisterImage(id, Drift(t).TransformCamFromWorld(truth));
    triangulator.TriangulateImage(id);
  }
  const TrajectoryDrift before = ComputeTrajectoryDrift(gt, f.rec);
  ASSERT_TRUE(before.valid);
  EXPECT_GT(before.final_center_error_rel, 0.005);

  const size_t points_before = f.rec.NumPoints3D();
  const LoopClosureReport r =
      DetectAndCloseLoop(f.graph, static_cast<image_t>(n), 1, {}, 0, &triangulator, &f.rec);
  ASSERT_TRUE(r.detected) << r.reason;
  ASSERT_TRUE(r.closed) << r.reason;
  EXPECT_TRUE(r.corrected);
  EXPECT_LE(r.loop_image_id, 4u);  // the loop's other end: the first images
  EXPECT_GT(r.num_sim3_inliers, 30u);
  EXPECT_GT(r.num_merged, 30u);
  // Undoing the drift: the end grew by 8% and turned by 6 degrees (the points triangulated from
  // drifting cameras are distorted a little more than the cameras themselves).
  EXPECT_GT(r.correction_scale, 0.8);
  EXPECT_LT(r.correction_scale, 0.97);
  EXPECT_GT(r.correction_rotation_deg, 4.0);
  EXPECT_LT(r.correction_rotation_deg, 9.0);
  EXPECT_LT(f.rec.NumPoints3D(), points_before);
  f.rec.Validate();

  // The pose graph spread the correction; a global adjustment finishes it.
  BundleAdjustmentConfig config;
  for (image_t id : f.rec.RegImageIds()) config.images.insert(id);
  config.constant_poses.insert(1);
  config.scale_fixed_image = 2;
  config.scale_reference_image = 1;
  Triangulator(f.graph, &f.rec, {}).Retriangulate();
  BundleAdjustmentOptions ba;
  ba.loss = LossType::kSoftL1;
  ba.max_num_iterations = 100;
  ASSERT_TRUE(RunBundleAdjustment(ba, config, &f.rec).success);
  const TrajectoryDrift after = ComputeTrajectoryDrift(gt, f.rec);
  EXPECT_LT(after.final_center_error_rel, 0.2 * before.final_center_error_rel)
      << FormatTrajectoryDrift(before) << "\n"
      << FormatTrajectoryDrift(after);
  const ModelComparison c = CompareModels(gt, f.rec);
  EXPECT_LT(c.rotation_error_deg.median, 0.2);
}

TEST(LoopClosure, NothingToCloseOnAConsistentModel) {
  const int n = 24;
  const Reconstruction gt = test::MakeWalkGroundTruth(n, 8000, 500, 640, 480, 9);
  test::GraphFixture f(gt);
  Triangulator triangulator(f.graph, &f.rec, {});
  for (image_t id = 1; id <= static_cast<image_t>(n); ++id) {
    f.RegisterAtTruth(id);
    triangulator.TriangulateImage(id);
  }
  const LoopClosureReport r =
      DetectAndCloseLoop(f.graph, static_cast<image_t>(n), 1, {}, 0, &triangulator, &f.rec);
  EXPECT_FALSE(r.corrected) << r.reason;
}

}  // namespace
}  // namespace mvr
