#include "mvr/sfm/focal_estimation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "mvr/core/error.h"

namespace mvr {
namespace {

double MaxDimension(const FocalCamera& camera) {
  return std::max(1, std::max(camera.width, camera.height));
}

double CauchyLoss(double r, double scale) {
  const double z = r / scale;
  return std::log1p(z * z);
}

// The minimum of a function of one positive variable over [lo, hi]: the best point of a
// logarithmic grid, then golden-section search between its neighbours (the cost has local
// minima, which a coarse grid sees and a local search from one start does not).
template <typename Cost>
double MinimiseOverLogRange(const Cost& cost, double lo, double hi, int num_samples,
                            double* best_cost) {
  const double a = std::log(lo), b = std::log(hi);
  const int n = std::max(3, num_samples);
  int best = 0;
  double best_value = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const double value = cost(std::exp(a + (b - a) * k / (n - 1)));
    if (value < best_value) {
      best_value = value;
      best = k;
    }
  }
  double left = a + (b - a) * std::max(0, best - 1) / (n - 1);
  double right = a + (b - a) * std::min(n - 1, best + 1) / (n - 1);
  const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = right - ratio * (right - left), x2 = left + ratio * (right - left);
  double c1 = cost(std::exp(x1)), c2 = cost(std::exp(x2));
  for (int it = 0; it < 40; ++it) {
    if (c1 < c2) {
      right = x2;
      x2 = x1;
      c2 = c1;
      x1 = right - ratio * (right - left);
      c1 = cost(std::exp(x1));
    } else {
      left = x1;
      x1 = x2;
      c1 = c2;
      x2 = left + ratio * (right - left);
      c2 = cost(std::exp(x2));
    }
  }
  double x = 0.5 * (left + right);
  double value = cost(std::exp(x));
  if (best_value < value) {  // the grid point was better (flat or noisy cost)
    x = a + (b - a) * best / (n - 1);
    value = best_value;
  }
  if (best_cost) *best_cost = value;
  return std::exp(x);
}

class FocalProblem {
 public:
  FocalProblem(const std::vector<FocalCamera>& cameras, const std::vector<FocalPair>& pairs,
               const FocalEstimationOptions& options)
      : cameras_(cameras), pairs_(pairs), options_(options), pairs_of_camera_(cameras.size()) {
    for (size_t i = 0; i < pairs.size(); ++i) {
      const FocalPair& p = pairs[i];
      MVR_CHECK(p.camera1 >= 0 && p.camera1 < static_cast<int>(cameras.size()) && p.camera2 >= 0 &&
                p.camera2 < static_cast<int>(cameras.size()));
      pairs_of_camera_[p.camera1].push_back(i);
      if (p.camera2 != p.camera1) pairs_of_camera_[p.camera2].push_back(i);
    }
    focal_.resize(cameras.size());
    for (size_t c = 0; c < cameras.size(); ++c) {
      focal_[c] =
          cameras[c].initial_focal > 0 ? cameras[c].initial_focal : 1.2 * MaxDimension(cameras[c]);
    }
  }

  // Pair cost with camera `c` at focal length f (both slots when the pair is of one camera).
  double PairCost(size_t i, int c, double f) const {
    const FocalPair& p = pairs_[i];
    const double f1 = p.camera1 == c ? f : focal_[p.camera1];
    const double f2 = p.camera2 == c ? f : focal_[p.camera2];
    return FocalPairCost(p.F, f1, cameras_[p.camera1].principal_point, f2,
                         cameras_[p.camera2].principal_point);
  }

  double CameraCost(int c, double f) const {
    double sum = 0;
    for (size_t i : pairs_of_camera_[c]) {
      sum += pairs_[i].weight * CauchyLoss(PairCost(i, c, f), options_.loss_scale);
    }
    return sum;
  }

  double TotalCost() const {
    double sum = 0;
    for (size_t i = 0; i < pairs_.size(); ++i) {
      sum += pairs_[i].weight * CauchyLoss(PairCost(i, -1, 0), options_.loss_scale);
    }
    return sum;
  }

  double Lo(int c) const { return options_.min_focal_factor * MaxDimension(cameras_[c]); }
  double Hi(int c) const { return options_.max_focal_factor * MaxDimension(cameras_[c]); }

  // Every camera at g * max(width, height), g searched over the range: the start for the sweeps
  // (images of one kind of camera at several sizes share g).
  void InitialiseByCommonFactor() {
    const auto cost = [&](double g) {
      double sum = 0;
      for (const FocalPair& p : pairs_) {
        const double r = FocalPairCost(
            p.F, g * MaxDimension(cameras_[p.camera1]), cameras_[p.camera1].principal_point,
            g * MaxDimension(cameras_[p.camera2]), cameras_[p.camera2].principal_point);
        sum += p.weight * CauchyLoss(r, options_.loss_scale);
      }
      return sum;
    };
    const double g =
        MinimiseOverLogRange(cost, options_.min_focal_factor, options_.max_focal_factor,
                             options_.num_grid_samples, nullptr);
    for (size_t c = 0; c < cameras_.size(); ++c) {
      if (!pairs_of_camera_[c].empty()) focal_[c] = g * MaxDimension(cameras_[c]);
    }
  }

  // Rounds of one search per camera with the others held.
  void Sweep() {
    for (int c = 0; c < static_cast<int>(cameras_.size()); ++c) {
      if (pairs_of_camera_[c].empty()) continue;
      focal_[c] = MinimiseOverLogRange([&](double f) { return CameraCost(c, f); }, Lo(c), Hi(c),
                                       options_.num_grid_samples, nullptr);
    }
  }

  FocalCameraEstimate Assess(int c) const {
    FocalCameraEstimate e;
    e.focal = focal_[c];
    e.num_pairs = static_cast<int>(pairs_of_camera_[c].size());
    if (e.num_pairs == 0) {
      e.reason = "no pair";
      return e;
    }
    const double k = options_.cost_rise_factor;
    for (size_t i : pairs_of_camera_[c]) {
      // The pair's own best focal length for this camera, and whether its cost says anything.
      double own_cost = 0;
      const double own = MinimiseOverLogRange([&](double f) { return PairCost(i, c, f); }, Lo(c),
                                              Hi(c), options_.num_grid_samples, &own_cost);
      const double rise = std::min(PairCost(i, c, own * k), PairCost(i, c, own / k)) - own_cost;
      if (rise < options_.min_pair_cost_range) continue;
      ++e.num_informative_pairs;
      if (std::abs(std::log(own / e.focal)) <= std::log(options_.agreement_factor)) {
        ++e.num_agreeing_pairs;
      }
    }
    double weight = 0;
    for (size_t i : pairs_of_camera_[c]) weight += pairs_[i].weight;
    const double at = CameraCost(c, e.focal);
    e.cost_rise = (std::min(CameraCost(c, e.focal * k), CameraCost(c, e.focal / k)) - at) /
                  std::max(weight, 1e-12);
    if (e.num_agreeing_pairs < options_.min_agreeing_pairs) {
      e.reason = "too few pairs agree on the focal length";
    } else if (e.num_agreeing_pairs <
               options_.min_agreeing_share * std::max(1, e.num_informative_pairs)) {
      e.reason = "the pairs disagree on the focal length";
    } else if (e.cost_rise < options_.min_cost_rise) {
      e.reason = "the cost is flat around the estimate";
    } else if (e.focal <= Lo(c) * 1.01 || e.focal >= Hi(c) / 1.01) {
      e.reason = "the estimate is at the end of the search range";
    } else {
      e.reliable = true;
    }
    return e;
  }

 private:
  const std::vector<FocalCamera>& cameras_;
  const std::vector<FocalPair>& pairs_;
  const FocalEstimationOptions& options_;
  std::vector<std::vector<size_t>> pairs_of_camera_;
  std::vector<double> focal_;
};

}  // namespace

void FocalEstimationOptions::Check() const {
  MVR_CHECK_OPTION(min_focal_factor > 0 && max_focal_factor > min_focal_factor,
                   "focal.min_focal_factor", "must be > 0 and below max_focal_factor");
  MVR_CHECK_OPTION(num_grid_samples >= 3, "focal.num_grid_samples", "must be >= 3");
  MVR_CHECK_OPTION(loss_scale > 0, "focal.loss_scale", "must be > 0");
  MVR_CHECK_OPTION(num_sweeps >= 0, "focal.num_sweeps", "must be >= 0");
  MVR_CHECK_OPTION(agreement_factor > 1, "focal.agreement_factor", "must be > 1");
  MVR_CHECK_OPTION(cost_rise_factor > 1, "focal.cost_rise_factor", "must be > 1");
}

bool FocalEstimate::AllReliable() const {
  if (cameras.empty()) return false;
  for (const FocalCameraEstimate& c : cameras) {
    if (!c.reliable) return false;
  }
  return true;
}

double FocalPairCost(const Eigen::Matrix3d& F, double f1, const Eigen::Vector2d& pp1, double f2,
                     const Eigen::Vector2d& pp2) {
  Eigen::Matrix3d K1, K2;
  K1 << f1, 0, pp1.x(), 0, f1, pp1.y(), 0, 0, 1;
  K2 << f2, 0, pp2.x(), 0, f2, pp2.y(), 0, 0, 1;
  const Eigen::Matrix3d E = K2.transpose() * F * K1;
  const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(E).singularValues();
  if (!(s(0) > 0) || !std::isfinite(s(0))) return 1.0;
  return (s(0) - s(1)) / (s(0) + s(1));
}

FocalEstimate EstimateFocalLengths(const std::vector<FocalCamera>& cameras,
                                   const std::vector<FocalPair>& pairs,
                                   const FocalEstimationOptions& options) {
  options.Check();
  FocalProblem problem(cameras, pairs, options);
  FocalEstimate estimate;
  if (!pairs.empty()) {
    problem.InitialiseByCommonFactor();
    for (int s = 0; s < options.num_sweeps; ++s) problem.Sweep();
  }
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    estimate.cameras.push_back(problem.Assess(c));
  }
  estimate.cost = problem.TotalCost();
  return estimate;
}

}  // namespace mvr
