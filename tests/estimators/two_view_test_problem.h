// Random two-view problems with exact ground truth for the F / H / E estimator tests.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/core/random.h"
#include "mvr/core/rigid3.h"

namespace mvr::test {

struct PixelTwoViewProblem {
  Eigen::Matrix3d K1, K2;
  Rigid3d cam2_from_cam1;
  Eigen::Vector3d plane_normal = Eigen::Vector3d::Zero();  // plane n^T X = 1 (planar problems)
  std::vector<Eigen::Vector2d> x1, x2;                     // pixels
  std::vector<char> inlier;
};

inline Eigen::Matrix3d RandomIntrinsics(Rng* rng) {
  Eigen::Matrix3d K;
  const double f = rng->Uniform(400, 1200);
  // Principal point within 12 px of the image centre, near-square pixels: like real cameras.
  K << f, 0, rng->Uniform(308, 332), 0, f * rng->Uniform(0.98, 1.02), rng->Uniform(228, 252), 0, 0,
      1;
  return K;
}

// Kinds of scene: points in a volume, on a plane, or seen under a pure rotation.
enum class SceneKind { kGeneral, kPlanar, kRotation };

// n correspondences in a 640 x 480 pair, depth 4 to 8, baseline `baseline` (0 for pure rotation),
// Gaussian pixel noise, and a share of outliers (uniform in image 2).
inline PixelTwoViewProblem MakePixelProblem(Rng* rng, int n, SceneKind kind, double noise_px = 0.0,
                                            double outlier_ratio = 0.0, double baseline = 0.6) {
  PixelTwoViewProblem p;
  p.K1 = RandomIntrinsics(rng);
  p.K2 = RandomIntrinsics(rng);
  // Focal lengths of the two views within a factor 1.5 of each other (zoom, or another camera).
  const double ratio = std::exp(rng->Uniform(std::log(1 / 1.5), std::log(1.5)));
  p.K2(0, 0) = p.K1(0, 0) * ratio;
  p.K2(1, 1) = p.K1(1, 1) * ratio;
  const Eigen::Vector3d axis =
      Eigen::Vector3d(rng->Normal(), rng->Normal(), rng->Normal()).normalized();
  p.cam2_from_cam1.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(rng->Uniform(-0.3, 0.3), axis));
  if (kind != SceneKind::kRotation) {
    const Eigen::Vector3d dir =
        Eigen::Vector3d(rng->Uniform(-1, 1), rng->Uniform(-0.3, 0.3), rng->Uniform(-0.3, 0.3))
            .normalized();
    p.cam2_from_cam1.translation = baseline * dir;
  }
  const Eigen::Vector3d normal =
      Eigen::Vector3d(rng->Uniform(-0.4, 0.4), rng->Uniform(-0.4, 0.4), 1.0).normalized();
  p.plane_normal = normal / rng->Uniform(4.5, 7);
  int guard = 0;
  while (static_cast<int>(p.x1.size()) < n && guard++ < 100000) {
    const Eigen::Vector2d px(rng->Uniform(0, 640), rng->Uniform(0, 480));
    const Eigen::Vector3d ray = p.K1.inverse() * px.homogeneous();
    double depth = rng->Uniform(4, 8);
    if (kind == SceneKind::kPlanar) depth = 1.0 / p.plane_normal.dot(ray);
    if (!(depth > 0)) continue;
    const Eigen::Vector3d X1 = depth * ray;
    const Eigen::Vector3d X2 = p.cam2_from_cam1 * X1;
    if (X2.z() < 0.5) continue;
    Eigen::Vector2d y = (p.K2 * X2).hnormalized();
    if (y.x() < 0 || y.x() > 640 || y.y() < 0 || y.y() > 480) continue;
    Eigen::Vector2d x = px;
    x += noise_px * Eigen::Vector2d(rng->Normal(), rng->Normal());
    y += noise_px * Eigen::Vector2d(rng->Normal(), rng->Normal());
    const bool outlier = rng->Uniform() < outlier_ratio;
    if (outlier) y = Eigen::Vector2d(rng->Uniform(0, 640), rng->Uniform(0, 480));
    p.x1.push_back(x);
    p.x2.push_back(y);
    p.inlier.push_back(!outlier);
  }
  return p;
}

inline Eigen::Matrix3d TrueFundamental(const PixelTwoViewProblem& p) {
  const Eigen::Vector3d t = p.cam2_from_cam1.translation;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d F = p.K2.inverse().transpose() * tx *
                            p.cam2_from_cam1.rotation.toRotationMatrix() * p.K1.inverse();
  return F / F.norm();
}

inline Eigen::Matrix3d TrueHomography(const PixelTwoViewProblem& p) {
  const Eigen::Matrix3d Hn = p.cam2_from_cam1.rotation.toRotationMatrix() +
                             p.cam2_from_cam1.translation * p.plane_normal.transpose();
  const Eigen::Matrix3d H = p.K2 * Hn * p.K1.inverse();
  return H / H.norm();
}

// Distance between two matrices defined up to scale and sign.
inline double ProjectiveDistance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d an = a / a.norm(), bn = b / b.norm();
  return std::min((an - bn).norm(), (an + bn).norm());
}

}  // namespace mvr::test
