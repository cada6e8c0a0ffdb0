// One RANSAC driver for every robust fit in mvrecon (F, E, H, PnP, similarity alignment):
// LO-MSAC with an adaptive number of trials and seeded sampling.
//
// An Estimator provides
//   using X = ...; using Y = ...; using M = ...;        // input pairs (x_i, y_i) and the model
//   static constexpr int kMinNumSamples = ...;
//   static void Estimate(const std::vector<X>&, const std::vector<Y>&, std::vector<M>* models);
//   static void Residuals(const std::vector<X>&, const std::vector<Y>&, const M&,
//                         std::vector<double>* squared_residuals);
// Estimate() returns zero or more models for a sample (zero for a degenerate one). The local
// estimator, used to refit the best model on its inliers (local optimisation), has the same
// interface and accepts any number of samples >= its kMinNumSamples (least squares). A local
// estimator may also provide
//   static bool Refine(const std::vector<X>&, const std::vector<Y>&, const M& initial,
//                      double max_error, M* refined);
// (a robust non-linear polish of the current model); local optimisation then calls it with the
// points within 3 * max_error of the current model (so that inliers the current model misses can
// pull it over) instead of re-estimating on the inliers, which stalls in the wrong basin when a few
// outliers sit just inside the threshold.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {

struct RansacOptions {
  double max_error = 4.0;      // inlier threshold on the residual (not squared), model units
  double confidence = 0.9999;  // probability of having drawn one all-inlier sample
  int min_num_trials = 0;
  int max_num_trials = 10000;
  double min_inlier_ratio = 0.01;  // the adaptive trial count assumes at least this ratio
  // Local optimisation: refit the model on its inliers this often (0 = plain MSAC) whenever a new
  // best model is found, and once more at the end.
  int local_optimization_iterations = 3;
  uint64_t random_seed = 0;
  void Check() const {
    MVR_CHECK_OPTION(max_error > 0, "ransac.max_error", "must be > 0");
    MVR_CHECK_OPTION(confidence > 0 && confidence < 1, "ransac.confidence", "must be in (0, 1)");
    MVR_CHECK_OPTION(max_num_trials >= 1 && min_num_trials <= max_num_trials,
                     "ransac.max_num_trials", "must be >= 1 and >= min_num_trials");
    MVR_CHECK_OPTION(min_inlier_ratio > 0 && min_inlier_ratio <= 1, "ransac.min_inlier_ratio",
                     "must be in (0, 1]");
  }
};

template <typename M>
struct RansacReport {
  bool success = false;  // a model with at least kMinNumSamples inliers was found
  int num_trials = 0;
  size_t num_inliers = 0;
  double score = 0.0;  // MSAC cost of the model (lower is better)
  std::vector<char> inlier_mask;
  M model{};
};

// Trials needed to draw, with probability `confidence`, one sample of `sample_size` inliers when
// the inlier ratio is `inlier_ratio`.
inline int RansacRequiredTrials(double inlier_ratio, int sample_size, double confidence,
                                int max_trials) {
  if (inlier_ratio >= 1.0) return 1;
  const double p_good = std::pow(inlier_ratio, sample_size);
  if (p_good <= std::numeric_limits<double>::min()) return max_trials;
  const double denom = std::log1p(-p_good);
  if (denom >= 0.0) return max_trials;
  const double n = std::ceil(std::log1p(-confidence) / denom);
  return n >= max_trials ? max_trials : std::max(1, static_cast<int>(n));
}

namespace internal {
template <typename E, typename = void>
struct HasRefine : std::false_type {};
template <typename E>
struct HasRefine<
    E, std::void_t<decltype(E::Refine(std::declval<const std::vector<typename E::X>&>(),
                                      std::declval<const std::vector<typename E::Y>&>(),
                                      std::declval<const typename E::M&>(), std::declval<double>(),
                                      std::declval<typename E::M*>()))>> : std::true_type {};
}  // namespace internal

template <typename Estimator, typename LocalEstimator = Estimator>
class Ransac {
 public:
  using X = typename Estimator::X;
  using Y = typename Estimator::Y;
  using M = typename Estimator::M;

  explicit Ransac(const RansacOptions& options) : options_(options) { options_.Check(); }

  RansacReport<M> Estimate(const std::vector<X>& x, const std::vector<Y>& y) const {
    MVR_CHECK(x.size() == y.size());
    RansacReport<M> report;
    const int n = static_cast<int>(x.size());
    constexpr int kSample = Estimator::kMinNumSamples;
    if (n < kSample) return report;

    const double t2 = options_.max_error * options_.max_error;
    Rng rng(options_.random_seed);
    std::vector<int> sample;
    std::vector<X> xs(kSample);
    std::vector<Y> ys(kSample);
    std::vector<M> models;
    std::vector<double> residuals;

    double best_score = std::numeric_limits<double>::max();
    size_t best_inliers = 0;
    M best_model{};
    bool have_model = false;
    int max_trials = options_.max_num_trials;
    const int min_ratio_trials = RansacRequiredTrials(options_.min_inlier_ratio, kSample,
                                                      options_.confidence, options_.max_num_trials);
    max_trials = std::min(max_trials, std::max(min_ratio_trials, options_.min_num_trials));

    int trial = 0;
    for (; trial < max_trials; ++trial) {
      if (n == kSample) {
        sample.resize(n);
        for (int i = 0; i < n; ++i) sample[i] = i;
      } else {
        rng.SampleIndices(n, kSample, &sample);
      }
      for (int i = 0; i < kSample; ++i) {
        xs[i] = x[sample[i]];
        ys[i] = y[sample[i]];
      }
      models.clear();
      Estimator::Estimate(xs, ys, &models);
      for (const M& model : models) {
        size_t inliers;
        const double score = Score(x, y, model, t2, &residuals, &inliers);
        if (score < best_score) {
          best_score = score;
          best_inliers = inliers;
          best_model = model;
          have_model = true;
          LocalOptimize(x, y, t2, &best_model, &best_score, &best_inliers, &residuals);
          const int needed = RansacRequiredTrials(static_cast<double>(best_inliers) / n, kSample,
                                                  options_.confidence, options_.max_num_trials);
          max_trials = std::min(max_trials, std::max(needed, options_.min_num_trials));
        }
      }
      if (n == kSample) {
        ++trial;
        break;
      }
    }
    report.num_trials = trial;
    if (!have_model) return report;
    // Final polish on the inliers of the best model.
    LocalOptimize(x, y, t2, &best_model, &best_score, &best_inliers, &residuals);
    Estimator::Residuals(x, y, best_model, &residuals);
    report.inlier_mask.assign(n, 0);
    size_t count = 0;
    for (int i = 0; i < n; ++i) {
      if (residuals[i] <= t2) {
        report.inlier_mask[i] = 1;
        ++count;
      }
    }
    report.num_inliers = count;
    report.model = best_model;
    report.score = best_score;
    report.success = count >= static_cast<size_t>(kSample);
    return report;
  }

 private:
  static double Score(const std::vector<X>& x, const std::vector<Y>& y, const M& model, double t2,
                      std::vector<double>* residuals, size_t* num_inliers) {
    Estimator::Residuals(x, y, model, residuals);
    double score = 0.0;
    size_t inliers = 0;
    for (double r : *residuals) {
      if (r <= t2) {  // NaN residuals fail this test and count as outliers
        score += r;
        ++inliers;
      } else {
        score += t2;
      }
    }
    *num_inliers = inliers;
    return score;
  }

  void LocalOptimize(const std::vector<X>& x, const std::vector<Y>& y, double t2, M* model,
                     double* score, size_t* inliers, std::vector<double>* residuals) const {
    std::vector<X> xi;
    std::vector<Y> yi;
    std::vector<M> refined;
    for (int iter = 0; iter < options_.local_optimization_iterations; ++iter) {
      Estimator::Residuals(x, y, *model, residuals);
      xi.clear();
      yi.clear();
      const double window = internal::HasRefine<LocalEstimator>::value ? 9.0 * t2 : t2;
      for (size_t i = 0; i < x.size(); ++i) {
        if ((*residuals)[i] <= window) {
          xi.push_back(x[i]);
          yi.push_back(y[i]);
        }
      }
      if (xi.size() < static_cast<size_t>(LocalEstimator::kMinNumSamples)) return;
      refined.clear();
      if constexpr (internal::HasRefine<LocalEstimator>::value) {
        M m;
        if (LocalEstimator::Refine(xi, yi, *model, options_.max_error, &m)) refined.push_back(m);
      } else {
        LocalEstimator::Estimate(xi, yi, &refined);
      }
      bool improved = false;
      for (const M& m : refined) {
        size_t n_in;
        const double s = Score(x, y, m, t2, residuals, &n_in);
        if (s < *score) {
          *score = s;
          *inliers = n_in;
          *model = m;
          improved = true;
        }
      }
      if (!improved) return;
    }
  }

  RansacOptions options_;
};

}  // namespace mvr
