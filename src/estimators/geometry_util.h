// Small helpers shared by the two-view estimators of this module (not a public header).
#pragma once

#include <cmath>
#include <vector>

#include <ceres/tiny_solver.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mvr::internal {

// Hartley normalisation: centroid to the origin, mean distance to it sqrt(2).
inline Eigen::Matrix3d HartleyNormalization(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  double dist = 0;
  for (const auto& p : pts) dist += (p - mean).norm();
  dist /= static_cast<double>(pts.size());
  const double s = dist > 0 ? std::sqrt(2.0) / dist : 1.0;
  Eigen::Matrix3d T;
  T << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
  return T;
}

// Inverse of a Hartley normalisation (scale s, shift -s * mean).
inline Eigen::Matrix3d InverseNormalization(const Eigen::Matrix3d& T) {
  const double s = T(0, 0);
  Eigen::Matrix3d Ti;
  Ti << 1 / s, 0, -T(0, 2) / s, 0, 1 / s, -T(1, 2) / s, 0, 0, 1;
  return Ti;
}

inline Eigen::Matrix3d SkewMatrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

inline Eigen::Matrix3d RotationFromAxisAngle(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (!(angle > 0)) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// Iteratively reweighted Cauchy loss rho(x) = s2 log(1 + x / s2) for TinySolver, which has no loss
// functions: each residual block r is returned as sqrt(w) r with w = rho'(|r|^2) = 1 / (1 + |r|^2 /
// s2) taken at the last point where the Jacobian was evaluated (the accepted iterate); evaluations
// without a Jacobian (TinySolver's trial steps) keep those weights. A step that lowers the weighted
// sum of squares lowers the robust cost too (rho is concave, so the weighted quadratic majorises
// it), and the step model is the Gauss-Newton one of IRLS, which stays good for residuals far
// beyond the scale. s2 = 0: plain least squares.
struct CauchyWeights {
  double s2 = 0.0;
  mutable std::vector<double> sqrt_w;

  void BeginUpdate(int num_blocks) const {
    if (s2 > 0) sqrt_w.resize(num_blocks);
  }
  void Set(int block, double squared_norm) const {
    if (s2 > 0) sqrt_w[block] = 1.0 / std::sqrt(1.0 + squared_norm / s2);
  }
  double SqrtWeight(int block) const {
    return s2 > 0 && block < static_cast<int>(sqrt_w.size()) ? sqrt_w[block] : 1.0;
  }
  // The weighted squared norm at unweighted residuals r (blocks of block_size entries).
  double WeightedSquaredNorm(const Eigen::VectorXd& r, int block_size) const {
    double sum = 0;
    for (int i = 0; i + block_size <= r.size(); i += block_size) {
      const double x = r.segment(i, block_size).squaredNorm();
      sum += s2 > 0 ? x / (1.0 + x / s2) : x;
    }
    return sum;
  }
};

// Fills TinySolver's options for the refinements of this module: at most max_steps
// Levenberg-Marquardt steps (TinySolver counts rejected ones too). It stops
// when a step changes |f|^2 by less than 1e-10 of its initial value squared_norm0. The gradient and
// absolute cost tests are off (the residuals' scale differs between pixels and normalised
// coordinates); a step too small to change the parameters still stops.
template <typename Solver>
void SetRefinementOptions(int max_steps, double squared_norm0, Solver* solver) {
  solver->options.max_num_iterations = max_steps + 1;  // TinySolver counts from 1
  solver->options.gradient_tolerance = 0.0;
  solver->options.cost_threshold = 0.0;
  solver->options.function_tolerance = 1e-10 * squared_norm0;
  solver->options.parameter_tolerance = 1e-12;
}

// Real roots of c3 x^3 + c2 x^2 + c1 x + c0 (degrades to the quadratic or linear case when the
// leading coefficients vanish), each polished by Newton steps. Returns the number of roots.
int SolveCubicReal(double c3, double c2, double c1, double c0, double roots[3]);

}  // namespace mvr::internal
