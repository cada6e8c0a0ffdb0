// Known poses: triangulation against given cameras instead of mapping (sfm/mapping.h).
#include <gtest/gtest.h>

#include "mvr/eval/pose_metrics.h"
#include "mvr/matching/matching.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/sfm/mapping.h"
#include "mvr/synth/random_model.h"

namespace mvr {
namespace {

TEST(KnownPoses, PointsTriangulatedAgainstTheGivenCamerasMatchTheTruth) {
  RandomModelOptions ro;
  ro.num_images = 12;
  ro.num_points3D = 1500;
  ro.camera_model = CameraModelId::kPinhole;
  ro.random_seed = 4;
  const Reconstruction gt = SynthesizeRandomModel(ro);
  SyntheticFeatureOptions fo;
  fo.keypoint_noise_px = 0.5;
  fo.random_seed = 4;
  const SyntheticFeatures f = SynthesizeFeatures(gt, fo);
  MatchingOptions mo;
  mo.cameras = {gt.Cameras().begin()->second};
  mo.show_progress = false;
  const MatchSet matches = MatchFeatureSets(f.names, f.features, mo);
  // One image has no known pose: it stays unregistered.
  Reconstruction known = gt;
  const image_t dropped = known.RegImageIds().back();
  const std::string dropped_name = known.GetImage(dropped).name;
  known.DeRegisterImage(dropped);
  MappingOptions o;
  o.camera.model = "PINHOLE";
  o.camera.params = gt.Cameras().begin()->second.params;
  const MappingResult r = TriangulateWithKnownPoses(matches, f.features, known, o);
  ASSERT_TRUE(r.summary.success);
  ASSERT_EQ(r.models.size(), 1u);
  const Reconstruction& model = r.models[0];
  EXPECT_EQ(model.NumRegImages(), gt.NumRegImages() - 1);
  ASSERT_EQ(r.summary.unregistered.size(), 1u);
  EXPECT_EQ(r.summary.unregistered[0], dropped_name);
  // The poses are the given ones, exactly.
  for (image_t id : model.RegImageIds()) {
    const Image& im = model.GetImage(id);
    const Image* g = gt.FindImageWithName(im.name);
    ASSERT_NE(g, nullptr);
    EXPECT_LT(RotationDistanceDeg(im.cam_from_world.rotation, g->cam_from_world.rotation), 1e-9);
    EXPECT_LT((im.cam_from_world.translation - g->cam_from_world.translation).norm(), 1e-9);
  }
  // Most true points are recovered, each near its true position (same frame: no alignment).
  EXPECT_GT(model.NumPoints3D(), gt.NumPoints3D() / 2);
  std::vector<double> errors;
  for (const auto& [pid, p] : model.Points3D()) {
    // The true point of the first observation's keypoint.
    const TrackElement& el = p.track.front();
    const std::string& name = model.GetImage(el.image_id).name;
    const size_t image_index = el.image_id - 1;
    ASSERT_EQ(f.names[image_index], name);
    const point3D_t true_id = f.point3D_ids[image_index][el.point2D_idx];
    if (true_id == kInvalidPoint3DId) continue;  // a distractor: counted below
    errors.push_back((p.xyz - gt.GetPoint3D(true_id).xyz).norm());
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.01);  // scene of 3 units, 0.5 px noise
  EXPECT_GT(errors.size(), model.NumPoints3D() * 95 / 100);
}

}  // namespace
}  // namespace mvr
