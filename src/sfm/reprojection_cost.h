// Ceres reprojection costs with analytic Jacobians (private to the sfm module: Ceres stays out of
// the public headers).
//
// Parameter blocks: the pose cam_from_world (quaternion x, y, z, w then translation; see
// kPoseSize), the point in world coordinates (3) and the camera parameters (Model::kNumParams).
// Residual: projected pixel minus observed pixel.
#pragma once

#include <ceres/ceres.h>

#include <deque>
#include <tuple>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mvr/core/camera_models.h"

namespace mvr::internal {

// d(R(q) X)/dq for a unit quaternion q = (x, y, z, w), with
// R(q) X = X + 2 w (v x X) + 2 v x (v x X), v = (x, y, z). Columns in (x, y, z, w) order;
// row-major.
inline void RotatedPointQuaternionJacobian(const double* q, const double* X, double* J) {
  const double vx = q[0], vy = q[1], vz = q[2], w = q[3];
  const double X0 = X[0], X1 = X[1], X2 = X[2];
  const double vX = vx * X0 + vy * X1 + vz * X2;
  // d/dv: -2 w [X]x + 2 ((v.X) I + v X^T - 2 X v^T)
  const double v[3] = {vx, vy, vz};
  const double P[3] = {X0, X1, X2};
  const double skew[3][3] = {{0, -X2, X1}, {X2, 0, -X0}, {-X1, X0, 0}};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      J[r * 4 + c] =
          -2.0 * w * skew[r][c] + 2.0 * ((r == c ? vX : 0.0) + v[r] * P[c] - 2.0 * P[r] * v[c]);
    }
  }
  // d/dw: 2 (v x X)
  J[0 * 4 + 3] = 2.0 * (vy * X2 - vz * X1);
  J[1 * 4 + 3] = 2.0 * (vz * X0 - vx * X2);
  J[2 * 4 + 3] = 2.0 * (vx * X1 - vy * X0);
}

// Parameter block layout of a pose: the quaternion (x, y, z, w) of cam_from_world followed by
// its translation; on the product of the EigenQuaternionManifold and R^3 (6 degrees of freedom).
constexpr int kPoseSize = 7;

template <typename Model>
class ReprojectionCost final : public ceres::SizedCostFunction<2, kPoseSize, 3, Model::kNumParams> {
 public:
  explicit ReprojectionCost(const Eigen::Vector2d& observed) : observed_(observed) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* q = parameters[0];
    const double* t = parameters[0] + 4;
    const double* X = parameters[1];
    const double* params = parameters[2];
    const Eigen::Map<const Eigen::Quaterniond> quat(q);
    const Eigen::Matrix3d R = quat.toRotationMatrix();
    const Eigen::Vector3d Xw(X[0], X[1], X[2]);
    const Eigen::Vector3d Xc = R * Xw + Eigen::Vector3d(t[0], t[1], t[2]);
    // A point on the camera plane has no projection: report failure so that Ceres rejects the
    // step instead of evaluating a division by zero.
    if (!(std::abs(Xc.z()) > 1e-12)) return false;
    double xy[2];
    double J_point[6];
    double J_params[2 * Model::kNumParams];
    const bool need_jacobians = jacobians != nullptr;
    Model::ImgFromCamJacobian(params, Xc.data(), xy, need_jacobians ? J_point : nullptr,
                              need_jacobians && jacobians[2] ? J_params : nullptr);
    residuals[0] = xy[0] - observed_.x();
    residuals[1] = xy[1] - observed_.y();
    if (!need_jacobians) return true;
    const Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> Jp(J_point);
    if (jacobians[0]) {
      double Jq[12];
      RotatedPointQuaternionJacobian(q, X, Jq);
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> J_pose(jacobians[0]);
      J_pose.leftCols<4>() =
          Jp * Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(Jq);
      J_pose.rightCols<3>() = Jp;
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J_world_point(jacobians[1]);
      J_world_point = Jp * R;
    }
    if (jacobians[2]) {
      for (int i = 0; i < 2 * Model::kNumParams; ++i) jacobians[2][i] = J_params[i];
    }
    return true;
  }

 private:
  const Eigen::Vector2d observed_;
};

// The same cost by automatic differentiation of the templated projection (the reference the
// analytic Jacobians are tested against).
template <typename Model>
struct ReprojectionCostAutoDiff {
  explicit ReprojectionCostAutoDiff(const Eigen::Vector2d& observed) : observed(observed) {}
  template <typename T>
  bool operator()(const T* pose, const T* X, const T* params, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> quat(pose);
    const Eigen::Matrix<T, 3, 1> Xc = quat * Eigen::Matrix<T, 3, 1>(X[0], X[1], X[2]) +
                                      Eigen::Matrix<T, 3, 1>(pose[4], pose[5], pose[6]);
    T x, y;
    Model::ImgFromCam(params, Xc[0], Xc[1], Xc[2], &x, &y);
    residuals[0] = x - T(observed.x());
    residuals[1] = y - T(observed.y());
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<ReprojectionCostAutoDiff, 2, kPoseSize, 3,
                                           Model::kNumParams>(
        new ReprojectionCostAutoDiff(observed));
  }
  Eigen::Vector2d observed;
};

// Holds the costs of one adjustment contiguously (one allocation per block of costs rather than
// one per observation); the ceres::Problem must not own them and must be destroyed first.
class ReprojectionCostStore {
 public:
  ceres::CostFunction* Create(CameraModelId model, const Eigen::Vector2d& observed) {
    return VisitCameraModel(model, [&](auto m) -> ceres::CostFunction* {
      auto& store = std::get<std::deque<ReprojectionCost<decltype(m)>>>(stores_);
      store.emplace_back(observed);
      return &store.back();
    });
  }

 private:
  std::tuple<std::deque<ReprojectionCost<SimplePinholeCameraModel>>,
             std::deque<ReprojectionCost<PinholeCameraModel>>,
             std::deque<ReprojectionCost<SimpleRadialCameraModel>>,
             std::deque<ReprojectionCost<RadialCameraModel>>,
             std::deque<ReprojectionCost<OpenCVCameraModel>>>
      stores_;
};

// Holds the model's scale: the distance of a camera centre from a reference centre stays d0.
// A residual on the pose alone (no point), so the Schur structure of the problem is unchanged.
struct ScaleGaugeCost {
  ScaleGaugeCost(const Eigen::Vector3d& reference_center, double distance, double weight)
      : reference(reference_center), inv_distance(1.0 / distance), weight(weight) {}
  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> quat(pose);
    const Eigen::Matrix<T, 3, 1> t(pose[4], pose[5], pose[6]);
    const Eigen::Matrix<T, 3, 1> center = -(quat.conjugate() * t);
    residual[0] = T(weight) * ((center - reference.cast<T>()).norm() * T(inv_distance) - T(1));
    return true;
  }
  Eigen::Vector3d reference;
  double inv_distance;
  double weight;
};

}  // namespace mvr::internal
