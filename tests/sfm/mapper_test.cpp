#include "mvr/sfm/incremental_mapper.h"

#include <gtest/gtest.h>

#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/mapping.h"
#include "sfm_test_scenes.h"

namespace mvr {
namespace {

void ExpectFinite(const Reconstruction& model) {
  for (image_t id : model.RegImageIds()) {
    EXPECT_TRUE(model.GetImage(id).cam_from_world.rotation.coeffs().allFinite());
    EXPECT_TRUE(model.GetImage(id).cam_from_world.translation.allFinite());
  }
  for (const auto& [id, p] : model.Points3D()) EXPECT_TRUE(p.xyz.allFinite());
}

TEST(Mapper, SmallOrbitIsAsAccurateAsTheOracle) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(12, 4000, 500, 640, 480, 1);
  test::SceneNoiseOptions noise;
  noise.random_seed = 2;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  const MappingResult result = RunMapping(input.matches, input.features, test::KnownIntrinsics(gt));
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  ASSERT_EQ(result.models.size(), 1u);
  const Reconstruction& model = result.models[0];
  model.Validate();
  ExpectFinite(model);
  EXPECT_EQ(model.NumRegImages(), 12u);
  EXPECT_TRUE(result.summary.unregistered.empty());
  const ModelComparison c = CompareModels(gt, model);
  const ModelComparison oracle = CompareModels(gt, test::OracleAdjustment(input));
  // Within 30% of what the true tracks and poses give (outliers, lost observations and a local
  // optimum cost a little).
  EXPECT_LT(c.rotation_error_deg.median, 1.3 * oracle.rotation_error_deg.median + 0.002)
      << FormatModelComparison(c, false) << "\noracle:\n"
      << FormatModelComparison(oracle, false);
  EXPECT_LT(c.center_error_rel.median, 1.3 * oracle.center_error_rel.median + 1e-5);
  EXPECT_LT(model.ComputeMeanReprojectionError(), 0.5);
  std::printf(
      "[   info   ] median rotation error %.4f deg (oracle %.4f), centre %.4f%% (oracle %.4f%%)\n",
      c.rotation_error_deg.median, oracle.rotation_error_deg.median,
      100 * c.center_error_rel.median, 100 * oracle.center_error_rel.median);
  // The report adds up.
  const MapperReport& r = result.summary.mapper;
  EXPECT_GT(r.bundle_adjustments.size(), 10u);
  EXPECT_GE(r.num_registration_attempts, 10u);
  for (const MapperBAEntry& e : r.bundle_adjustments) EXPECT_TRUE(e.summary.success) << e.kind;
  EXPECT_GT(r.times.total, 0.0);
  EXPECT_EQ(result.summary.models[0].num_registered, 12u);
}

TEST(Mapper, SameInputAndSeedGiveTheSameModel) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(8, 2500, 500, 640, 480, 3);
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  // Bit for bit on one thread; with several, Ceres sums in a varying order (last bits only).
  MappingOptions o = test::KnownIntrinsics(gt);
  o.num_threads = 1;
  const MappingResult a = RunMapping(input.matches, input.features, o);
  const MappingResult b = RunMapping(input.matches, input.features, o);
  o.num_threads = 2;
  const MappingResult c = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(a.summary.success && b.summary.success && c.summary.success);
  ASSERT_EQ(a.models[0].NumPoints3D(), b.models[0].NumPoints3D());
  for (image_t id : a.models[0].RegImageIds()) {
    EXPECT_EQ(a.models[0].GetImage(id).cam_from_world.translation,
              b.models[0].GetImage(id).cam_from_world.translation);
    EXPECT_LT((a.models[0].GetImage(id).cam_from_world.translation -
               c.models[0].GetImage(id).cam_from_world.translation)
                  .norm(),
              1e-6);
  }
}

TEST(Mapper, KeypointsAtOnePositionAreOneObservation) {
  // Every keypoint twice (as SIFT gives a location with two orientations), the matches spread
  // over both copies: the tracks must come out as long as without the copies.
  const Reconstruction gt = test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 21);
  test::SceneNoiseOptions noise;
  noise.random_seed = 22;
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, noise);
  std::vector<FeatureSet> doubled = input.features;
  for (FeatureSet& f : doubled) {
    const size_t n = f.keypoints.size();
    for (size_t k = 0; k < n; ++k) f.keypoints.push_back(f.keypoints[k]);
    FeatureDescriptors d(2 * n, f.descriptors.cols());
    d << f.descriptors, f.descriptors;
    f.descriptors = d;
  }
  MatchSet matches = input.matches;
  uint32_t flip = 0;
  for (ImagePairMatches& p : matches.pairs) {
    const uint32_t n1 = input.features[p.image_id1 - 1].keypoints.size();
    const uint32_t n2 = input.features[p.image_id2 - 1].keypoints.size();
    for (FeatureMatch& m : p.geometry.inlier_matches) {
      if (++flip % 3 == 0) m.idx1 += n1;
      if (flip % 2 == 0) m.idx2 += n2;
    }
  }
  const MappingResult plain = RunMapping(input.matches, input.features, test::KnownIntrinsics(gt));
  const MappingResult copies = RunMapping(matches, doubled, test::KnownIntrinsics(gt));
  ASSERT_TRUE(plain.summary.success && copies.summary.success);
  EXPECT_EQ(copies.models[0].NumRegImages(), 10u);
  EXPECT_EQ(copies.summary.mapper.graph.tracks.num_refused_matches,
            plain.summary.mapper.graph.tracks.num_refused_matches);
  EXPECT_NEAR(copies.models[0].ComputeMeanTrackLength(), plain.models[0].ComputeMeanTrackLength(),
              0.02 * plain.models[0].ComputeMeanTrackLength());
  EXPECT_LT(CompareModels(gt, copies.models[0]).rotation_error_deg.median,
            1.2 * CompareModels(gt, plain.models[0]).rotation_error_deg.median + 0.002);
}

TEST(Mapper, EstimatesUnknownIntrinsics) {
  // Focal 500 while the guess from the image size is 1.2 * 640 = 768: refined in global BA.
  const Reconstruction gt = test::MakeOrbitGroundTruth(16, 4000, 500, 640, 480, 4);
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  MappingOptions o;
  o.num_threads = 2;
  const MappingResult result = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  const Reconstruction& model = result.models[0];
  EXPECT_EQ(model.NumRegImages(), 16u);
  const Camera& camera = model.Cameras().begin()->second;
  EXPECT_EQ(camera.model_id, CameraModelId::kSimpleRadial);
  EXPECT_NEAR(camera.MeanFocalLength() / 500.0, 1.0, 0.01);
  EXPECT_LT(CompareModels(gt, model).rotation_error_deg.median, 0.1);
  ExpectFinite(model);
}

TEST(Mapper, NoPairsIsAClearFailure) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(6, 500, 500, 640, 480, 5);
  test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  input.matches.pairs.clear();
  const MappingResult result = RunMapping(input.matches, input.features, test::KnownIntrinsics(gt));
  EXPECT_FALSE(result.summary.success);
  EXPECT_TRUE(result.models.empty());
  ASSERT_FALSE(result.summary.messages.empty());
  EXPECT_NE(result.summary.messages[0].find("no verified image pair"), std::string::npos);
  EXPECT_EQ(result.summary.unregistered.size(), 6u);
}

TEST(Mapper, PureRotationHasNoValidInitialPair) {
  // All cameras at one centre (a panorama): no pair has a baseline to triangulate from.
  Reconstruction gt = test::MakeOrbitGroundTruth(8, 3000, 500, 640, 480, 6);
  for (image_t id : gt.RegImageIds()) {
    Image& image = gt.GetImage(id);
    image.cam_from_world.translation = -(image.cam_from_world.rotation * Eigen::Vector3d(5, 0, 0));
  }
  // Re-project the points into the moved cameras (visible ones only).
  Reconstruction pano;
  for (const auto& [id, c] : gt.Cameras()) pano.AddCamera(c);
  for (const auto& [id, g] : gt.Images()) {
    Image image = g;
    image.points2D.clear();
    pano.AddImage(image);
  }
  for (const auto& [pid, p] : gt.Points3D()) {
    Track track;
    std::vector<Eigen::Vector2d> obs;
    for (const auto& [id, image] : pano.Images()) {
      const Eigen::Vector3d pc = image.cam_from_world * p.xyz;
      if (pc.z() < 0.5) continue;
      const Eigen::Vector2d xy = pano.GetCamera(1).ImgFromCam(pc);
      if (xy.x() < 1 || xy.y() < 1 || xy.x() > 639 || xy.y() > 479) continue;
      track.push_back({id, kInvalidPoint2DIdx});
      obs.push_back(xy);
    }
    if (track.size() < 2) continue;
    for (size_t k = 0; k < track.size(); ++k) {
      Image& image = pano.GetImage(track[k].image_id);
      track[k].point2D_idx = static_cast<point2D_t>(image.points2D.size());
      Point2D pt;
      pt.xy = obs[k];
      image.points2D.push_back(pt);
    }
    pano.AddPoint3D(p.xyz, track);
  }
  const test::SyntheticSfmInput input = test::MakeSfmInput(pano, {});
  ASSERT_FALSE(input.matches.pairs.empty());
  const MappingResult result = RunMapping(input.matches, input.features, test::KnownIntrinsics(gt));
  EXPECT_FALSE(result.summary.success) << result.summary.Brief();
  ASSERT_FALSE(result.summary.messages.empty());
  EXPECT_NE(result.summary.messages.back().find("initial pair"), std::string::npos);
  EXPECT_EQ(result.summary.unregistered.size(), 8u);
}

TEST(Mapper, DisconnectedScenesGiveTwoModelsAndLoneImagesAreListed) {
  const test::SyntheticSfmInput a =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(10, 3000, 500, 640, 480, 7), {});
  const test::SyntheticSfmInput b =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(8, 3000, 500, 640, 480, 8), {});
  test::SyntheticSfmInput input = test::ConcatenateInputs(a, b);
  // And an image that matches nothing.
  FeatureSet lone = input.features[0];
  input.features.push_back(lone);
  input.matches.image_names.push_back("lone.png");
  const MappingResult result =
      RunMapping(input.matches, input.features, test::KnownIntrinsics(a.gt));
  ASSERT_TRUE(result.summary.success);
  ASSERT_EQ(result.models.size(), 2u) << result.summary.Brief();
  EXPECT_EQ(result.models[0].NumRegImages(), 10u);  // largest first
  EXPECT_EQ(result.models[1].NumRegImages(), 8u);
  ASSERT_EQ(result.summary.unregistered.size(), 1u);
  EXPECT_EQ(result.summary.unregistered[0], "lone.png");
  for (const Reconstruction& m : result.models) {
    m.Validate();
    ExpectFinite(m);
  }
  // Model 1 holds b's images only.
  for (image_t id : result.models[1].RegImageIds()) {
    EXPECT_EQ(result.models[1].GetImage(id).name.rfind("b_", 0), 0u);
  }
  bool fell_apart = false;
  for (const std::string& m : result.summary.messages)
    fell_apart |= m.find("2 models") != std::string::npos;
  EXPECT_TRUE(fell_apart);
}

TEST(Mapper, InconsistentInputIsAnInputError) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(4, 300, 500, 640, 480, 9);
  test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  std::vector<FeatureSet> fewer(input.features.begin(), input.features.end() - 1);
  EXPECT_THROW(RunMapping(input.matches, fewer, test::KnownIntrinsics(gt)), InputError);
  input.features[0].image_width = 0;
  EXPECT_THROW(RunMapping(input.matches, input.features, test::KnownIntrinsics(gt)), InputError);
  MappingOptions bad = test::KnownIntrinsics(gt);
  bad.camera.params = {500, 320};
  EXPECT_THROW(bad.Check(), OptionError);
  bad.camera.model = "FISHEYE_42";
  EXPECT_THROW(bad.Check(), OptionError);
}

TEST(MappingInput, PriorFocalLengthsStartTheCameras) {
  const test::SyntheticSfmInput input =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(4, 300, 500, 640, 480, 1), {});
  CameraOptions c;
  c.prior_focal_px[input.matches.image_names[0]] = 480;
  c.camera_group[input.matches.image_names[0]] = "x";
  const Reconstruction rec = MakeMappingInput(input.matches, input.features, c);
  ASSERT_EQ(rec.NumCameras(), 2u);  // the image with a prior and the three without
  const Camera& first = rec.GetCamera(rec.GetImage(1).camera_id);
  EXPECT_TRUE(first.has_prior_focal_length);
  EXPECT_DOUBLE_EQ(first.MeanFocalLength(), 480.0);
  const Camera& other = rec.GetCamera(rec.GetImage(2).camera_id);
  EXPECT_FALSE(other.has_prior_focal_length);
  EXPECT_DOUBLE_EQ(other.MeanFocalLength(), 1.2 * 640);
}

}  // namespace
}  // namespace mvr
