// Two pinhole views of a textured plane (z = 5 in the frame of camera 1 = world): the second
// image is the first warped by the plane's homography; both true depth maps are analytic.
#pragma once

#include <limits>

#include "feature_test_images.h"
#include "mvr/core/camera.h"
#include "mvr/eval/feature_metrics.h"

namespace mvr::test {

constexpr double kPlaneZ = 5.0;  // plane z = 5 in the frame of camera 1 (= world)

struct PlanePair {
  Camera camera;
  Rigid3d cam2_from_world;
  Eigen::Matrix3d H;  // view 1 pixels -> view 2 pixels
  BitmapU8 image1, image2;
  BitmapF depth1, depth2;
  FeatureEvalView v1, v2;
};

inline PlanePair MakePlanePair(double yaw_deg, const Eigen::Vector3d& t, uint64_t seed) {
  PlanePair p;
  p.camera = Camera::Create(1, CameraModelId::kPinhole, 300.0, 320, 240);
  p.cam2_from_world = Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY())), t);
  const Eigen::Matrix3d K = p.camera.CalibrationMatrix();
  const Eigen::Matrix3d R = p.cam2_from_world.rotation.toRotationMatrix();
  p.H = K * (R + t * Eigen::Vector3d(0, 0, 1).transpose() / kPlaneZ) * K.inverse();
  p.image1 = MakeBlobTexture(320, 240, seed);
  p.image2 = WarpHomography(p.image1, p.H, 320, 240);
  p.depth1 = BitmapF(320, 240, 1, static_cast<float>(kPlaneZ));
  p.depth2 = BitmapF(320, 240, 1, std::numeric_limits<float>::infinity());
  const Eigen::Matrix3d Hinv = p.H.inverse();
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      const Eigen::Vector2d q = (Hinv * Eigen::Vector3d(x + 0.5, y + 0.5, 1)).hnormalized();
      if (q.x() < 1 || q.y() < 1 || q.x() > 319 || q.y() > 239) continue;
      const Eigen::Vector3d r = K.inverse() * Eigen::Vector3d(x + 0.5, y + 0.5, 1);
      const Eigen::Vector3d rr = R.transpose() * r, rt = R.transpose() * t;
      p.depth2(x, y) = static_cast<float>((kPlaneZ + rt.z()) / rr.z());
    }
  }
  p.v1 = {p.camera, Rigid3d(), &p.depth1};
  p.v2 = {p.camera, p.cam2_from_world, &p.depth2};
  return p;
}

}  // namespace mvr::test
