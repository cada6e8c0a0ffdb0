#include <gtest/gtest.h>
#include <filesystem>
#include "mvr/core/random.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/mapping.h"
#include "sfm_test_scenes.h"

namespace mvr {
TEST(Debug, Oracle) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(12, 1500, 500, 640, 480, 1);
  std::printf("gt points %zu mean track %.2f\n", gt.NumPoints3D(), gt.ComputeMeanTrackLength());
  // Oracle: gt poses, gt tracks, noisy observations, BA.
  Reconstruction rec = gt;
  Rng rng(5);
  const double sigma = 0.5 / std::sqrt(2.0);
  for (image_t id : rec.RegImageIds())
    for (auto& p : rec.GetImage(id).points2D)
      p.xy += Eigen::Vector2d(rng.Normal(0, sigma), rng.Normal(0, sigma));
  BundleAdjustmentOptions o;
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-10;
  BundleAdjustmentConfig c;
  for (image_t id : rec.RegImageIds()) c.images.insert(id);
  c.constant_poses.insert(1);
  c.scale_fixed_image = 2;
  c.scale_reference_image = 1;
  auto s = RunBundleAdjustment(o, c, &rec);
  std::printf("%s\n", s.Brief().c_str());
  const ModelComparison cmp = CompareModels(gt, rec);
  std::printf("%s\nreproj %.3f\n", FormatModelComparison(cmp, false).c_str(),
              rec.ComputeMeanReprojectionError());
}
}  // namespace mvr
namespace mvr {
TEST(Debug, Orbit36) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(36, 7000, 500, 640, 480, 3);
  test::SceneNoiseOptions noise;
  noise.random_seed = 4;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  size_t kp = 0;
  for (auto& f : input.features) kp += f.keypoints.size();
  std::printf("gt points %zu mean track %.2f, keypoints/image %.0f, pairs %zu\n", gt.NumPoints3D(),
              gt.ComputeMeanTrackLength(), kp / 36.0, input.matches.pairs.size());
  MappingOptions o;
  const Camera& c = gt.Cameras().begin()->second;
  o.camera.model = c.ModelName();
  o.camera.params = c.params;
  o.num_threads = 2;
  const MappingResult result = RunMapping(input.matches, input.features, o);
  const ModelComparison cmp = CompareModels(gt, result.models[0]);
  std::printf("%s\n%s\n", result.summary.Brief().c_str(),
              FormatModelComparison(cmp, false).c_str());
  std::printf("%s\n",
              [&] {
                auto j = result.summary.ToJson();
                auto p = j.find("\"seconds\": {");
                return j.substr(p, 700);
              }()
                  .c_str());
}
}  // namespace mvr
namespace mvr {
TEST(Debug, Orbit36BA) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(36, 7000, 500, 640, 480, 3);
  test::SceneNoiseOptions noise;
  noise.random_seed = 4;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  MappingOptions o;
  const Camera& c = gt.Cameras().begin()->second;
  o.camera.model = c.ModelName();
  o.camera.params = c.params;
  o.num_threads = 2;
  const MappingResult result = RunMapping(input.matches, input.features, o);
  for (const auto& e : result.summary.mapper.bundle_adjustments)
    std::printf("%-6s %2zu %s\n", e.kind.c_str(), e.num_registered, e.summary.Brief().c_str());
  std::printf(
      "attempts %zu failures %zu loops %zu\n", result.summary.mapper.num_registration_attempts,
      result.summary.mapper.num_registration_failures, result.summary.mapper.loop_closures.size());
  for (auto& l : result.summary.mapper.loop_closures)
    std::printf("loop %u-%u closed %d corrected %d dups %zu %s %.3fs\n", l.image_id,
                l.loop_image_id, l.closed, l.corrected, l.num_duplicates, l.reason.c_str(),
                l.seconds);
}
}  // namespace mvr
namespace mvr {
TEST(Debug, WriteWs36) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(36, 9000, 500, 640, 480, 3);
  test::SceneNoiseOptions noise;
  noise.random_seed = 4;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  size_t kp = 0;
  for (auto& f : input.features) kp += f.keypoints.size();
  std::printf("keypoints/image %.0f pairs %zu\n", kp / 36.0, input.matches.pairs.size());
  test::WriteSfmWorkspace(input, "/tmp/ws36");
}
}  // namespace mvr
#include "mvr/eval/sfm_metrics.h"
namespace mvr {
TEST(Debug, Walk) {
  const Reconstruction gt = test::MakeWalkGroundTruth(60, 20000, 500, 640, 480, 5);
  std::printf("gt points %zu mean track %.2f\n", gt.NumPoints3D(), gt.ComputeMeanTrackLength());
  test::SceneNoiseOptions noise;
  noise.random_seed = 6;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  size_t kp = 0;
  for (auto& f : input.features) kp += f.keypoints.size();
  std::printf("keypoints/image %.0f pairs %zu\n", kp / 60.0, input.matches.pairs.size());
  test::WriteSfmWorkspace(input, "/tmp/wswalk");
  for (bool loop : {false, true}) {
    MappingOptions o;
    const Camera& c = gt.Cameras().begin()->second;
    o.camera.model = c.ModelName();
    o.camera.params = c.params;
    o.num_threads = 2;
    o.loop_closing = loop;
    const MappingResult result = RunMapping(input.matches, input.features, o);
    std::printf("loop %d: %s\n", loop, result.summary.Brief().c_str());
    if (result.models.empty()) continue;
    const ModelComparison cmp = CompareModels(gt, result.models[0]);
    std::printf("%s\n%s\n", FormatModelComparison(cmp, false).c_str(),
                FormatTrajectoryDrift(ComputeTrajectoryDrift(gt, result.models[0])).c_str());
    for (auto& l : result.summary.mapper.loop_closures)
      std::printf(
          "loop %u-%u closed %d corrected %d dups %zu sim3 %zu reproj %zu rot %.3f scale %.4f tr "
          "%.4f merged %zu %s %.3fs\n",
          l.image_id, l.loop_image_id, l.closed, l.corrected, l.num_duplicates, l.num_sim3_inliers,
          l.num_reproj_inliers, l.correction_rotation_deg, l.correction_scale,
          l.correction_translation, l.num_merged, l.reason.c_str(), l.seconds);
  }
}
}  // namespace mvr
#include "mvr/estimators/essential_matrix.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/match_file.h"
namespace mvr {
TEST(Debug, WalkPairs) {
  const Reconstruction gt = ReadColmapText("/tmp/wswalk/gt");
  const MatchSet ms = ReadMatchFile("/tmp/wswalk/matches/matches.bin");
  int bad = 0;
  for (const auto& p : ms.pairs) {
    const Rigid3d rel =
        gt.GetImage(p.image_id2).cam_from_world * gt.GetImage(p.image_id1).cam_from_world.Inverse();
    const double rot = RotationDistanceDeg(rel.rotation, p.geometry.cam2_from_cam1.rotation);
    const double tdir =
        std::acos(std::clamp(
            rel.translation.normalized().dot(p.geometry.cam2_from_cam1.translation.normalized()),
            -1.0, 1.0)) *
        180 / M_PI;
    if (rot > 1 || tdir > 5) {
      ++bad;
      if (bad < 30)
        std::printf("pair %u-%u inliers %zu angle %.1f: rot err %.2f deg, t dir err %.2f deg\n",
                    p.image_id1, p.image_id2, p.geometry.inlier_matches.size(),
                    p.geometry.tri_angle_deg, rot, tdir);
    }
  }
  std::printf("%d bad of %zu\n", bad, ms.pairs.size());
}
}  // namespace mvr
#include "mvr/io/feature_file.h"
namespace mvr {
TEST(Debug, WalkPairCost) {
  const Reconstruction gt = ReadColmapText("/tmp/wswalk/gt");
  const MatchSet ms = ReadMatchFile("/tmp/wswalk/matches/matches.bin");
  const Camera& cam = gt.GetCamera(1);
  for (const auto& p : ms.pairs) {
    if (!((p.image_id1 == 4 && p.image_id2 == 7) || (p.image_id1 == 20 && p.image_id2 == 23)))
      continue;
    const FeatureSet f1 =
        ReadFeatureFile("/tmp/wswalk/features/" + ms.ImageName(p.image_id1) + ".feat");
    const FeatureSet f2 =
        ReadFeatureFile("/tmp/wswalk/features/" + ms.ImageName(p.image_id2) + ".feat");
    const Rigid3d rel =
        gt.GetImage(p.image_id2).cam_from_world * gt.GetImage(p.image_id1).cam_from_world.Inverse();
    const Eigen::Matrix3d Egt = EssentialMatrixFromPose(rel),
                          Eest = EssentialMatrixFromPose(p.geometry.cam2_from_cam1);
    std::vector<Eigen::Vector2d> x1, x2;
    for (auto& m : p.raw_matches) {
      x1.push_back(cam.CamFromImg(Eigen::Vector2d(f1.keypoints[m.idx1].x, f1.keypoints[m.idx1].y)));
      x2.push_back(cam.CamFromImg(Eigen::Vector2d(f2.keypoints[m.idx2].x, f2.keypoints[m.idx2].y)));
    }
    const double t = 2.0 / 500;
    int ngt = 0, nest = 0;
    double cgt = 0, cest = 0;
    for (size_t i = 0; i < x1.size(); ++i) {
      double a = SquaredSampsonError(Egt, x1[i], x2[i]),
             b = SquaredSampsonError(Eest, x1[i], x2[i]);
      ngt += a < t * t;
      nest += b < t * t;
      cgt += std::min(a, t * t);
      cest += std::min(b, t * t);
    }
    std::printf(
        "pair %u-%u raw %zu: gt inliers %d cost %.3g; stored inliers %d cost %.3g (stored inlier "
        "count %zu)\n",
        p.image_id1, p.image_id2, x1.size(), ngt, cgt, nest, cest,
        p.geometry.inlier_matches.size());
    Rigid3d pose;
    std::vector<char> mask;
    int nf = PoseFromEssentialMatrix(Eest, x1, x2, &pose, &mask);
    std::printf("  decomposition of stored E: %d in front; rot err %.2f\n", nf,
                RotationDistanceDeg(pose.rotation, rel.rotation));
    nf = PoseFromEssentialMatrix(Egt, x1, x2, &pose, &mask);
    std::printf("  decomposition of gt E: %d in front; rot err %.2f\n", nf,
                RotationDistanceDeg(pose.rotation, rel.rotation));
  }
}
}  // namespace mvr
#include "mvr/sfm/image_registration.h"
#include "mvr/sfm/triangulator.h"
#include "sfm_test_util.h"
namespace mvr {
TEST(Debug, Reg) {
  test::GraphFixture f(test::MakeOrbitGroundTruth(12, 3000, 500, 640, 480, 1));
  Triangulator triangulator(f.graph, &f.rec, {});
  for (image_t id = 1; id < 12; ++id) {
    f.RegisterAtTruth(id);
    triangulator.TriangulateImage(id);
  }
  std::printf("points %zu reproj %.3f\n", f.rec.NumPoints3D(),
              f.rec.ComputeMeanReprojectionError());
  // point accuracy: distance to surface
  const RegistrationReport r = RegisterImage(f.graph, 12, {}, 0, &f.rec);
  const Image& image = f.rec.GetImage(12);
  const Image& truth = f.input.gt.GetImage(12);
  std::printf("corr %zu inl %zu trials %d rot %.3f\n", r.num_correspondences, r.num_inliers,
              r.num_trials,
              RotationDistanceDeg(image.cam_from_world.rotation, truth.cam_from_world.rotation));
  // reprojection error of image 12 observations under the truth vs estimate
  double e_est = 0, e_true = 0;
  int n = 0;
  for (point2D_t i = 0; i < image.points2D.size(); ++i) {
    if (!image.points2D[i].HasPoint3D()) continue;
    const auto& X = f.rec.GetPoint3D(image.points2D[i].point3D_id).xyz;
    e_est +=
        (f.rec.GetCamera(1).ImgFromCam(image.cam_from_world * X) - image.points2D[i].xy).norm();
    e_true +=
        (f.rec.GetCamera(1).ImgFromCam(truth.cam_from_world * X) - image.points2D[i].xy).norm();
    ++n;
  }
  std::printf("n %d mean err est %.3f truth %.3f\n", n, e_est / n, e_true / n);
}
}  // namespace mvr
namespace mvr {
TEST(Debug, OrbitPairs) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(12, 3000, 500, 640, 480, 5);
  test::SceneNoiseOptions noise;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  int bad = 0;
  for (const auto& p : input.matches.pairs) {
    const Rigid3d rel =
        gt.GetImage(p.image_id2).cam_from_world * gt.GetImage(p.image_id1).cam_from_world.Inverse();
    const double rot = RotationDistanceDeg(rel.rotation, p.geometry.cam2_from_cam1.rotation);
    if (rot > 1) {
      ++bad;
      std::printf("pair %u-%u inliers %zu raw %zu angle %.1f: rot err %.2f\n", p.image_id1,
                  p.image_id2, p.geometry.inlier_matches.size(), p.raw_matches.size(),
                  p.geometry.tri_angle_deg, rot);
    }
  }
  std::printf("%d bad of %zu\n", bad, input.matches.pairs.size());
}
}  // namespace mvr
namespace mvr {
TEST(Debug, Ws10) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 11);
  test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  test::WriteSfmWorkspace(input, "/tmp/ws10");
}
}  // namespace mvr

namespace mvr {
TEST(Debug, WriteRendered) {
  for (std::string scene : {"turntable"}) {
    const std::string dir = "/tmp/sfm_scenes/" + scene;
    if (!std::filesystem::exists(dir + "/gt/points3D.txt")) continue;
    const Reconstruction gt = ReadColmapText(dir + "/gt");
    test::SceneNoiseOptions noise;
    noise.random_seed = 7;
    noise.point_keep_ratio = scene == "turntable" ? 1.0 : 0.25;
    const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
    size_t kp = 0;
    for (auto& f : input.features) kp += f.keypoints.size();
    std::printf("%s: keypoints/image %.0f pairs %zu\n", scene.c_str(),
                kp / double(input.features.size()), input.matches.pairs.size());
    test::WriteSfmWorkspace(input, "/tmp/sfm_ws_" + scene);
  }
}
}  // namespace mvr
namespace mvr {
TEST(Debug, WriteHardWalk) {
  const Reconstruction gt = test::MakeWalkGroundTruth(100, 14000, 500, 640, 480, 15);
  test::SceneNoiseOptions noise;
  noise.random_seed = 16;
  noise.pixel_noise = 1.0;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  size_t kp = 0; for (auto& f : input.features) kp += f.keypoints.size();
  std::printf("keypoints/image %.0f pairs %zu\n", kp / 100.0, input.matches.pairs.size());
  test::WriteSfmWorkspace(input, "/tmp/wswalk_hard");
}
}
