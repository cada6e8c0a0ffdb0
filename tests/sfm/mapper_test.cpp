#include "mvr/sfm/incremental_mapper.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/sfm/mapping.h"
#include "mvr/synth/random_model.h"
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

// Adds X as a point of rec with an exact observation in every image that sees it (at least
// min_depth in front, inside the image by margin pixels); returns false (nothing added) when
// fewer than two images see it.
bool AddPointSeenByTheImages(const Eigen::Vector3d& X, double min_depth, double margin,
                             Reconstruction* rec) {
  Track track;
  std::vector<Eigen::Vector2d> obs;
  for (const auto& [id, image] : rec->Images()) {
    const Camera& camera = rec->GetCamera(image.camera_id);
    const Eigen::Vector3d pc = image.cam_from_world * X;
    if (pc.z() < min_depth) continue;
    const Eigen::Vector2d xy = camera.ImgFromCam(pc);
    if (xy.x() < margin || xy.y() < margin || xy.x() > camera.width - margin ||
        xy.y() > camera.height - margin) {
      continue;
    }
    track.push_back({id, kInvalidPoint2DIdx});
    obs.push_back(xy);
  }
  if (track.size() < 2) return false;
  for (size_t k = 0; k < track.size(); ++k) {
    Image& image = rec->GetImage(track[k].image_id);
    track[k].point2D_idx = static_cast<point2D_t>(image.points2D.size());
    Point2D pt;
    pt.xy = obs[k];
    image.points2D.push_back(pt);
  }
  rec->AddPoint3D(X, std::move(track));
  return true;
}

// The ground truth with its camera's principal point moved and every observation projected anew.
Reconstruction WithPrincipalPoint(Reconstruction gt, double cx, double cy) {
  gt.GetCamera(1).SetPrincipalPoint(cx, cy);
  const Camera& camera = gt.GetCamera(1);
  for (const auto& [pid, point] : gt.Points3D()) {
    for (const TrackElement& el : point.track) {
      Image& image = gt.GetImage(el.image_id);
      image.points2D[el.point2D_idx].xy = camera.ImgFromCam(image.cam_from_world * point.xyz);
    }
  }
  return gt;
}

TEST(Mapper, AnOffCentrePrincipalPointIsRefinedWhereTheViewsDetermineIt) {
  // Cameras around a cloud of points at very different heights, so that they look at it from
  // many tilts; the true principal point is 9 and 7 px off the centre, where estimates start.
  RandomModelOptions ro;
  ro.num_images = 16;
  ro.num_points3D = 800;
  ro.ring_height_jitter = 3.0;
  ro.random_seed = 2;
  const Reconstruction gt = WithPrincipalPoint(SynthesizeRandomModel(ro), 329, 233);
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  MappingOptions o;
  o.num_threads = 2;
  const MappingResult on = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(on.summary.success) << on.summary.Brief();
  ASSERT_EQ(on.models[0].NumRegImages(), 16u);
  const PrincipalPointRefinement& r = on.summary.models[0].principal_point;
  ASSERT_TRUE(r.tried);
  ASSERT_EQ(r.cameras.size(), 1u);
  EXPECT_TRUE(r.kept) << r.reason << ": (" << r.cameras[0].cx << ", " << r.cameras[0].cy
                      << "), std " << r.cameras[0].std_cx << ", " << r.cameras[0].std_cy;
  EXPECT_GT(r.cameras[0].std_cx, 0.0);
  const Camera& camera = on.models[0].Cameras().begin()->second;
  EXPECT_NEAR(camera.PrincipalPointX(), 329, 1.5);
  EXPECT_NEAR(camera.PrincipalPointY(), 233, 1.5);
  o.camera.principal_point_if_determined = false;
  const MappingResult off = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(off.summary.success);
  EXPECT_FALSE(off.summary.models[0].principal_point.tried);
  EXPECT_EQ(off.models[0].Cameras().begin()->second.PrincipalPointX(), 320);
  const double err_on = CompareModels(gt, on.models[0]).rotation_error_deg.median;
  const double err_off = CompareModels(gt, off.models[0]).rotation_error_deg.median;
  EXPECT_LT(err_on, 0.5 * err_off) << err_on << " against " << err_off;
}

TEST(Mapper, APrincipalPointTheRingCannotResolveVerticallyStaysPut) {
  // A horizontal ring (heights within +-0.5 at radius 5): every camera turns about the vertical
  // axis, so a vertical shift of the principal point is nearly a common tilt of all of them.
  const Reconstruction gt =
      WithPrincipalPoint(test::MakeOrbitGroundTruth(16, 4000, 500, 640, 480, 4), 329, 233);
  const test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  MappingOptions o;
  o.num_threads = 2;
  const MappingResult result = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  const PrincipalPointRefinement& r = result.summary.models[0].principal_point;
  ASSERT_TRUE(r.tried);
  ASSERT_EQ(r.cameras.size(), 1u);
  EXPECT_FALSE(r.kept) << r.reason;
  // The horizontal position is resolved, the vertical one is not: far more uncertain.
  EXPECT_GT(r.cameras[0].std_cy, 3 * r.cameras[0].std_cx);
  EXPECT_EQ(result.models[0].Cameras().begin()->second.PrincipalPointY(), 240);
}

TEST(Mapper, APrincipalPointThatTheViewsCannotTellFromARotationStaysPut) {
  // Every camera looks the same way (a sideways walk along a wall of points): a shift of the
  // principal point is the same as one rotation of all cameras, so no model can resolve it.
  Reconstruction gt;
  gt.AddCamera(Camera::Create(1, CameraModelId::kSimpleRadial, 500, 640, 480));
  for (int i = 0; i < 12; ++i) {
    Image image;
    image.image_id = i + 1;
    image.camera_id = 1;
    image.name = "walk" + std::to_string(i) + ".png";
    image.cam_from_world =
        Rigid3d(Eigen::Quaterniond::Identity(), -Eigen::Vector3d(0.4 * i - 2.2, 0, 0));
    image.registered = true;
    gt.AddImage(image);
  }
  Rng rng(3);
  for (int p = 0; p < 1500; ++p) {
    AddPointSeenByTheImages(
        Eigen::Vector3d(rng.Uniform(-8, 8), rng.Uniform(-3, 3), rng.Uniform(6, 12)), 0.5, 0, &gt);
  }
  const test::SyntheticSfmInput input = test::MakeSfmInput(WithPrincipalPoint(gt, 329, 233), {});
  MappingOptions o;
  o.num_threads = 2;
  const MappingResult result = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  const PrincipalPointRefinement& r = result.summary.models[0].principal_point;
  ASSERT_TRUE(r.tried);
  ASSERT_EQ(r.cameras.size(), 1u);
  EXPECT_FALSE(r.kept) << r.reason << ": std " << r.cameras[0].std_cx << ", "
                       << r.cameras[0].std_cy;
  const Camera& camera = result.models[0].Cameras().begin()->second;
  EXPECT_EQ(camera.PrincipalPointX(), 320);
  EXPECT_EQ(camera.PrincipalPointY(), 240);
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
  for (const auto& [pid, p] : gt.Points3D()) AddPointSeenByTheImages(p.xyz, 0.5, 1, &pano);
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

// One camera's images at two sizes: without given intrinsics a camera per size; with them (they
// hold for one size) an OptionError that names an image of the other size.
TEST(MappingInput, ImagesOfTwoSizesGetTwoCamerasOrTheGivenIntrinsicsAreRefused) {
  test::SyntheticSfmInput input =
      test::MakeSfmInput(test::MakeOrbitGroundTruth(4, 300, 500, 640, 480, 1), {});
  input.features[2].image_width = 320;
  input.features[2].image_height = 240;
  const Reconstruction rec = MakeMappingInput(input.matches, input.features, CameraOptions());
  ASSERT_EQ(rec.NumCameras(), 2u);
  EXPECT_EQ(rec.GetCamera(rec.GetImage(3).camera_id).width, 320);
  EXPECT_EQ(rec.GetCamera(rec.GetImage(1).camera_id).width, 640);
  CameraOptions known;
  known.model = "PINHOLE";
  known.params = {500, 500, 320, 240};
  try {
    MakeMappingInput(input.matches, input.features, known);
    FAIL() << "intrinsics of one size were applied to images of two";
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "camera.params");
    EXPECT_NE(std::string(e.what()).find(input.matches.image_names[2] + " is 320x240"),
              std::string::npos)
        << e.what();
  }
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
