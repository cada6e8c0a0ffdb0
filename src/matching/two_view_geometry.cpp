#include "mvr/matching/two_view_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "mvr/core/error.h"
#include "mvr/estimators/essential_matrix.h"
#include "mvr/estimators/fundamental_matrix.h"
#include "mvr/estimators/homography_matrix.h"
#include "mvr/estimators/triangulation.h"

namespace mvr {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

template <typename T>
std::vector<T> Select(const std::vector<T>& v, const std::vector<char>& mask) {
  std::vector<T> out;
  for (size_t i = 0; i < v.size(); ++i)
    if (mask[i]) out.push_back(v[i]);
  return out;
}

enum class Model { kNone, kF, kE, kH };

// (s1 - s3) / s2 of the singular values of a calibrated homography: 0 when it is induced by a pure
// rotation, about the translation in plane-distance units (the parallax) otherwise.
double RotationSpread(const Eigen::Matrix3d& Hn) {
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(Hn).singularValues();
  return sv(1) > 0 ? (sv(0) - sv(2)) / sv(1) : std::numeric_limits<double>::infinity();
}

Eigen::Matrix3d ScaledK(const Camera& camera, double scale) {
  Eigen::Matrix3d K = camera.CalibrationMatrix();
  K(0, 0) *= scale;
  K(1, 1) *= scale;
  return K;
}

// The smallest rotation spread of K2(s2)^-1 H K1(s1) over focal-length scales s1, s2 in [1/3, 3]
// of the (guessed) cameras: with unknown intrinsics, a homography is panoramic if some plausible
// focal lengths make it a rotation. Returns the spread and the best scales.
double MinRotationSpread(const Eigen::Matrix3d& H, const Camera& c1, const Camera& c2,
                         double* best_s1, double* best_s2) {
  const double lo = std::log(1.0 / 3.0), hi = std::log(3.0);
  const int steps = 13;
  double best = std::numeric_limits<double>::infinity(), b1 = 0, b2 = 0;
  auto cost = [&](double l1, double l2) {
    return RotationSpread(ScaledK(c2, std::exp(l2)).inverse() * H * ScaledK(c1, std::exp(l1)));
  };
  for (int i = 0; i < steps; ++i) {
    for (int j = 0; j < steps; ++j) {
      const double l1 = lo + (hi - lo) * i / (steps - 1), l2 = lo + (hi - lo) * j / (steps - 1);
      const double c = cost(l1, l2);
      if (c < best) best = c, b1 = l1, b2 = l2;
    }
  }
  // Pattern search around the best grid point.
  double step = (hi - lo) / (steps - 1);
  for (int iter = 0; iter < 30 && step > 1e-4; ++iter) {
    bool moved = false;
    for (const auto& d : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
      const double l1 = std::clamp(b1 + d.first * step, lo, hi);
      const double l2 = std::clamp(b2 + d.second * step, lo, hi);
      const double c = cost(l1, l2);
      if (c < best) best = c, b1 = l1, b2 = l2, moved = true;
    }
    if (!moved) step *= 0.5;
  }
  *best_s1 = std::exp(b1);
  *best_s2 = std::exp(b2);
  return best;
}

// The noise sigma of residuals |r| (1-D Gaussian) truncated at t, from their median: solves
// erf(m / (sigma sqrt 2)) = erf(t / (sigma sqrt 2)) / 2. +inf when the residuals look uniform
// (m >= t / 2).
double SigmaFromTruncatedMedian(double m, double t) {
  if (!(m > 0)) return 0.0;
  if (m >= 0.5 * t) return std::numeric_limits<double>::infinity();
  double lo = 1e-6 * t, hi = 1e3 * t;
  for (int it = 0; it < 100; ++it) {
    const double s = std::sqrt(lo * hi);
    const double f = std::erf(m / (s * M_SQRT2)) - 0.5 * std::erf(t / (s * M_SQRT2));
    (f > 0 ? lo : hi) = s;  // f decreases with s
  }
  return std::sqrt(lo * hi);
}

// Share of correct matches within threshold t for Gaussian keypoint noise sigma: Sampson distance
// (1-D, sigma) ...
double ShareWithinSampson(double t, double sigma) {
  return sigma > 0 ? std::erf(t / (sigma * M_SQRT2)) : 1.0;
}
// ... and the squared Mahalanobis transfer error (2-D, unit variance per axis after whitening).
double ShareWithinMahalanobis2(double t, double sigma) {
  return sigma > 0 ? 1 - std::exp(-t * t / (2 * sigma * sigma)) : 1.0;
}

// Squared first-order transfer error of a homography: e = x2 - H(x1) whitened by the covariance
// I + J J^T of equal isotropic noise in both images (J = dH(x)/dx at x1), in pixels^2.
double HomographyMahalanobis2(const Eigen::Matrix3d& H, const Eigen::Vector2d& x1,
                              const Eigen::Vector2d& x2) {
  const Eigen::Vector3d p = H * x1.homogeneous();
  if (!(std::abs(p.z()) > 0)) return std::numeric_limits<double>::infinity();
  const double u = p.x() / p.z(), v = p.y() / p.z();
  Eigen::Matrix2d J;
  J << (H(0, 0) - u * H(2, 0)) / p.z(), (H(0, 1) - u * H(2, 1)) / p.z(),
      (H(1, 0) - v * H(2, 0)) / p.z(), (H(1, 1) - v * H(2, 1)) / p.z();
  const Eigen::Matrix2d C = Eigen::Matrix2d::Identity() + J * J.transpose();
  const Eigen::Vector2d e(x2.x() - u, x2.y() - v);
  return e.dot(C.inverse() * e);
}

// One robust non-linear polish of RANSAC's essential matrix (EssentialMatrixRefineEstimator on
// the points within 3 thresholds), kept if its MSAC score is better; the inlier mask follows.
void PolishEssentialMatrix(const std::vector<Eigen::Vector2d>& n1,
                           const std::vector<Eigen::Vector2d>& n2, double max_error,
                           RansacReport<Eigen::Matrix3d>* E) {
  const double t2 = max_error * max_error;
  std::vector<double> r2;
  auto score = [&](const Eigen::Matrix3d& M) {
    EssentialMatrixFivePointEstimator::Residuals(n1, n2, M, &r2);
    double c = 0;
    for (double v : r2) c += std::min(v, t2);
    return c;
  };
  const double before = score(E->model);
  std::vector<Eigen::Vector2d> w1, w2;
  for (size_t i = 0; i < n1.size(); ++i) {
    if (r2[i] <= 9 * t2) w1.push_back(n1[i]), w2.push_back(n2[i]);
  }
  Eigen::Matrix3d refined;
  if (w1.size() < 6 ||
      !EssentialMatrixRefineEstimator::Refine(w1, w2, E->model, max_error, &refined)) {
    return;
  }
  if (!(score(refined) < before)) return;
  E->model = refined;
  E->num_inliers = 0;
  for (size_t i = 0; i < n1.size(); ++i) {
    E->inlier_mask[i] = r2[i] <= t2;
    E->num_inliers += E->inlier_mask[i];
  }
}

// The rotation closest to a homography normalised by the calibration (sign fixed by det > 0).
Eigen::Quaterniond ClosestRotation(const Eigen::Matrix3d& Hn) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(Hn, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) R = -R;
  return Eigen::Quaterniond(R).normalized();
}

// The matched keypoints in pixels for F and H (undistorted when the intrinsics are known and have
// distortion), and in normalised coordinates for E and the poses.
struct MatchedPoints {
  std::vector<Eigen::Vector2d> x1, x2, n1, n2;
};

MatchedPoints PointsOfMatches(const Camera& camera1, const Camera& camera2, bool calibrated,
                              const std::vector<Keypoint>& keypoints1,
                              const std::vector<Keypoint>& keypoints2,
                              const FeatureMatches& matches) {
  const size_t n = matches.size();
  MatchedPoints p;
  p.x1.resize(n), p.x2.resize(n), p.n1.resize(n), p.n2.resize(n);
  const bool undistort1 = calibrated && camera1.HasDistortion();
  const bool undistort2 = calibrated && camera2.HasDistortion();
  const Eigen::Matrix3d K1 = camera1.CalibrationMatrix(), K2 = camera2.CalibrationMatrix();
  for (size_t i = 0; i < n; ++i) {
    MVR_CHECK(matches[i].idx1 < keypoints1.size() && matches[i].idx2 < keypoints2.size());
    const Keypoint& a = keypoints1[matches[i].idx1];
    const Keypoint& b = keypoints2[matches[i].idx2];
    p.n1[i] = camera1.CamFromImg(Eigen::Vector2d(a.x, a.y));
    p.n2[i] = camera2.CamFromImg(Eigen::Vector2d(b.x, b.y));
    p.x1[i] = undistort1 ? Eigen::Vector2d((K1 * p.n1[i].homogeneous()).hnormalized())
                         : Eigen::Vector2d(a.x, a.y);
    p.x2[i] = undistort2 ? Eigen::Vector2d((K2 * p.n2[i].homogeneous()).hnormalized())
                         : Eigen::Vector2d(b.x, b.y);
  }
  return p;
}

RansacOptions BaseRansacOptions(const TwoViewGeometryOptions& options) {
  RansacOptions ro;
  ro.max_error = options.max_error_px;
  ro.confidence = options.confidence;
  ro.max_num_trials = options.max_num_trials;
  ro.random_seed = options.random_seed;
  return ro;
}

// The three robust fits of a pair and their inlier counts (0 for a fit that failed or was not
// tried).
struct TwoViewModels {
  RansacReport<Eigen::Matrix3d> F, H, E;
  int nF = 0, nH = 0, nE = 0;
};

// F first: when even F (7 degrees of freedom, which also fits planar and rotational
// configurations) finds too few inliers, the pair is degenerate and E, H are not tried.
void EstimateFundamental(const MatchedPoints& p, const TwoViewGeometryOptions& options,
                         TwoViewModels* m, TwoViewGeometryReport* report) {
  m->F = EstimateFundamentalMatrix(p.x1, p.x2, BaseRansacOptions(options));
  m->nF = m->F.success ? static_cast<int>(m->F.num_inliers) : 0;
  report->num_inliers_F = m->nF;
  report->num_trials_F = m->F.num_trials;
}

// H matters only if it explains max_H_inlier_ratio of F's inliers: if it did, this many trials
// would find it with the requested confidence.
void EstimateHomographyAfterF(const MatchedPoints& p, const TwoViewGeometryOptions& options,
                              TwoViewModels* m, TwoViewGeometryReport* report) {
  const int n = static_cast<int>(p.x1.size());
  RansacOptions ro = BaseRansacOptions(options);
  ro.random_seed = options.random_seed + 1;
  ro.max_num_trials =
      RansacRequiredTrials(options.max_H_inlier_ratio * static_cast<double>(m->nF) / n, 4,
                           options.confidence, options.max_num_trials);
  m->H = EstimateHomography(p.x1, p.x2, ro, options.symmetric_homography_error);
  m->nH = m->H.success ? static_cast<int>(m->H.num_inliers) : 0;
  report->num_inliers_H = m->nH;
  report->num_trials_H = m->H.num_trials;
}

void EstimateEssential(const MatchedPoints& p, const TwoViewGeometryOptions& options, double focal,
                       TwoViewModels* m, TwoViewGeometryReport* report) {
  const int n = static_cast<int>(p.x1.size());
  RansacOptions ro = BaseRansacOptions(options);
  ro.random_seed = options.random_seed + 2;
  ro.max_error = options.max_error_px / focal;
  // F's support tells how many trials the 5-point sample needs: allow up to 5 times the budget
  // for pairs that passed F's significance test with a low inlier ratio.
  ro.max_num_trials =
      std::clamp(RansacRequiredTrials(static_cast<double>(m->nF) / n, 5, options.confidence,
                                      5 * options.max_num_trials),
                 options.max_num_trials, 5 * options.max_num_trials);
  // Local optimisation by the linear eight-point fit on the inliers: the non-linear polish
  // (RefineRelativePose) runs once on the final inliers below, instead of at every new best
  // model inside RANSAC, which is where most of the time went.
  m->E = Ransac<EssentialMatrixFivePointEstimator, EssentialMatrixEightPointEstimator>(ro).Estimate(
      p.n1, p.n2);
  if (m->E.success) PolishEssentialMatrix(p.n1, p.n2, ro.max_error, &m->E);
  m->nE = m->E.success ? static_cast<int>(m->E.num_inliers) : 0;
  report->num_inliers_E = m->nE;
  report->num_trials_E = m->E.num_trials;
}

// Support of H against E / F, compared fairly (COLMAP compares the raw inlier counts, which at
// low noise and few outliers is the same):
//  * H's matches are recounted with the first-order (Mahalanobis) transfer error, which
//    accounts for the noise of both images through H's local Jacobian, so that the count does
//    not depend on how H scales image 1;
//  * both counts are divided by the share of correct matches their residual keeps at the noise
//    level estimated from the epipolar inliers (1-D Sampson distances vs 2-D transfer errors);
//  * the epipolar count loses the matches it is expected to absorb by chance from the others
//    (a band around each epipolar line), which H hardly does.
struct FairSupport {
  double nH = 0, nE = 0, nF = 0;
};

FairSupport CompareSupportFairly(const MatchedPoints& p, bool calibrated, double focal,
                                 const TwoViewModels& m, const TwoViewGeometryOptions& options,
                                 TwoViewGeometryReport* report) {
  FairSupport fair{static_cast<double>(m.nH), static_cast<double>(m.nE), static_cast<double>(m.nF)};
  if (!m.H.success) return fair;
  const int n = static_cast<int>(p.x1.size());
  std::vector<double> r2;
  const bool use_e = calibrated && m.E.success;
  if (use_e) {
    EssentialMatrixFivePointEstimator::Residuals(p.n1, p.n2, m.E.model, &r2);
  } else {
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, m.F.model, &r2);
  }
  const std::vector<char>& mask = use_e ? m.E.inlier_mask : m.F.inlier_mask;
  std::vector<double> res;
  for (int i = 0; i < n; ++i)
    if (mask[i]) res.push_back(std::sqrt(r2[i]) * (use_e ? focal : 1.0));
  const double t = options.max_error_px;
  const double sigma = SigmaFromTruncatedMedian(Median(res), t);
  const double pe = std::isfinite(sigma) ? ShareWithinSampson(t, sigma) : 1.0;
  const double ph = std::isfinite(sigma) ? ShareWithinMahalanobis2(t, sigma) : 1.0;
  int count = 0;
  for (int i = 0; i < n; ++i) count += HomographyMahalanobis2(m.H.model, p.x1[i], p.x2[i]) <= t * t;
  fair.nH = count / std::max(ph, 1e-3);
  const double chance = options.epipolar_chance_share;
  fair.nE = std::max(0.0, m.nE - chance * (n - m.nE)) / std::max(pe, 1e-3);
  fair.nF = std::max(0.0, m.nF - chance * (n - m.nF)) / std::max(pe, 1e-3);
  report->h_support_correction = m.nH > 0 ? fair.nH / m.nH : 1.0;
  return fair;
}

struct Classification {
  Model model = Model::kNone;  // kNone: the pair is rejected
  TwoViewConfig config = TwoViewConfig::kDegenerate;
  bool planar_or_panoramic = false;
};

// Classification by the models' support (COLMAP's rules; planar vs panoramic is resolved later
// by the rotation spread of the calibrated homography).
Classification ClassifyBySupport(bool calibrated, int n, const TwoViewModels& m,
                                 const FairSupport& fair, const TwoViewGeometryOptions& options) {
  Classification c;
  const bool e_significant = calibrated && m.nE >= MinSignificantInliers(n, 5, options);
  if (calibrated && options.trust_intrinsics && !e_significant) {
    // Known intrinsics and no essential matrix: whatever F fits is chance or lens trouble.
    return c;
  }
  if (e_significant && (options.trust_intrinsics || m.nE >= options.min_E_F_inlier_ratio * m.nF)) {
    c.model = Model::kE;
    c.config = TwoViewConfig::kCalibrated;
    if (fair.nH > options.max_H_inlier_ratio * fair.nE) {
      c.planar_or_panoramic = true;
      // The homography's inliers unless E (fairly counted) explains more: off-plane points.
      if (fair.nH >= fair.nE) c.model = Model::kH;
    }
  } else {
    c.model = Model::kF;
    c.config = TwoViewConfig::kUncalibrated;
    if (fair.nH > options.max_H_inlier_ratio * fair.nF) {
      c.planar_or_panoramic = true;
      if (fair.nH >= fair.nF) c.model = Model::kH;
    }
  }
  return c;
}

// The inliers kept of the winning model: below the RANSAC threshold and below
// max(inlier_max_error_px, 3 sigma), sigma estimated from the inliers' residuals (in pixels).
// Returns the mask; *keep is that threshold.
std::vector<char> KeepInliersAtTheNoiseLevel(const MatchedPoints& p, Model model, double focal,
                                             const TwoViewModels& m,
                                             const TwoViewGeometryOptions& options, double* keep) {
  const int n = static_cast<int>(p.x1.size());
  std::vector<double> r2;
  const std::vector<char>* mask = nullptr;
  if (model == Model::kE) {
    EssentialMatrixFivePointEstimator::Residuals(p.n1, p.n2, m.E.model, &r2);
    for (double& v : r2) v *= focal * focal;
    mask = &m.E.inlier_mask;
  } else if (model == Model::kF) {
    FundamentalMatrixSevenPointEstimator::Residuals(p.x1, p.x2, m.F.model, &r2);
    mask = &m.F.inlier_mask;
  } else {
    if (options.symmetric_homography_error) {
      HomographySymmetricEstimator::Residuals(p.x1, p.x2, m.H.model, &r2);
    } else {
      HomographyFourPointEstimator::Residuals(p.x1, p.x2, m.H.model, &r2);
    }
    mask = &m.H.inlier_mask;
  }
  std::vector<double> abs_res;
  for (int i = 0; i < n; ++i)
    if ((*mask)[i]) abs_res.push_back(std::sqrt(r2[i]));
  // The 99.7% quantile of the residuals of correct matches at the noise estimated from the
  // median: Sampson distances are 1-D Gaussian (3 sigma, sigma = 1.4826 median), transfer errors
  // 2-D with the noise of both images (Rayleigh: 3.41 s, s = median / 1.1774); the floor
  // inlier_max_error_px is for Sampson distances and scaled alike for transfer errors.
  const double median = Median(abs_res);
  const bool transfer = model == Model::kH;
  const double floor = options.inlier_max_error_px * (transfer ? 1.67 : 1.0);
  *keep = std::min(options.max_error_px, std::max(floor, (transfer ? 2.9 : 4.45) * median));
  std::vector<char> inlier(n, 0);
  for (int i = 0; i < n; ++i) inlier[i] = (*mask)[i] && r2[i] <= *keep * *keep;
  return inlier;
}

// Median of the chi-square distribution with 1 degree of freedom, and its 99% quantile with 5.
constexpr double kChiSquare1Median = 0.454936;
constexpr double kChiSquare5Quantile99 = 15.0863;

// Off-plane points make the essential matrix the better reading of a planar pair's pose (the
// homography has a twofold ambiguity): replaces g's pose by E's if it explains the inliers
// significantly better. E's pose is fitted to the very cost they are compared on, H's is not: on
// points of one plane (where the epipolar geometry is near degenerate) the fit of its 5
// parameters lowers the sum of squared Sampson distances by chi-square(5) sigma^2 on average
// however wrong it goes along the degenerate direction, so it must win by more than that (at 99%,
// sigma from the median Sampson distance of its fit). Off-plane points, which only E's pose
// explains, give it a lead of whole thresholds.
void PreferEssentialPoseIfBetter(const std::vector<Eigen::Vector2d>& i1,
                                 const std::vector<Eigen::Vector2d>& i2, const Eigen::Matrix3d& E,
                                 double keep_normalized, TwoViewGeometry* g) {
  Rigid3d e_pose;
  if (PoseFromEssentialMatrix(E, i1, i2, &e_pose) < 5) return;
  RefineRelativePose(i1, i2, &e_pose, 20);
  const double t2 = keep_normalized * keep_normalized;
  auto cost = [&](const Rigid3d& pose) {
    const Eigen::Matrix3d Ep = EssentialMatrixFromPose(pose);
    double c = 0;
    for (size_t k = 0; k < i1.size(); ++k) c += std::min(t2, SquaredSampsonError(Ep, i1[k], i2[k]));
    return c;
  };
  const Eigen::Matrix3d E_refined = EssentialMatrixFromPose(e_pose);
  std::vector<double> r2(i1.size());
  for (size_t k = 0; k < i1.size(); ++k) r2[k] = SquaredSampsonError(E_refined, i1[k], i2[k]);
  const double overfit = kChiSquare5Quantile99 * Median(r2) / kChiSquare1Median;
  if (cost(e_pose) + overfit < cost(g->cam2_from_cam1)) {
    g->cam2_from_cam1 = e_pose;
    g->E = E_refined;
  }
}

// A pair that a homography explains: panoramic when (plausible) intrinsics make H a rotation,
// planar (with the pose from H, or E's when better) otherwise.
void PoseOfPlanarOrPanoramicPair(const Camera& camera1, const Camera& camera2, bool calibrated,
                                 const std::vector<Eigen::Vector2d>& i1,
                                 const std::vector<Eigen::Vector2d>& i2, const TwoViewModels& m,
                                 double keep_normalized, const TwoViewGeometryOptions& options,
                                 TwoViewGeometry* g, TwoViewGeometryReport* report) {
  const RansacReport<Eigen::Matrix3d>& H = m.H;
  double spread = std::numeric_limits<double>::infinity();
  Eigen::Matrix3d Hn_rot;
  if (H.success) {
    if (calibrated) {
      Hn_rot = camera2.CalibrationMatrix().inverse() * H.model * camera1.CalibrationMatrix();
      spread = RotationSpread(Hn_rot);
    } else {
      double s1 = 1, s2 = 1;
      spread = MinRotationSpread(H.model, camera1, camera2, &s1, &s2);
      Hn_rot = ScaledK(camera2, s2).inverse() * H.model * ScaledK(camera1, s1);
    }
  }
  report->planar_parallax = spread;
  const Eigen::Matrix3d Hn =
      camera2.CalibrationMatrix().inverse() * H.model * camera1.CalibrationMatrix();
  Rigid3d pose;
  if (!H.success) {
    g->config = TwoViewConfig::kPlanarOrPanoramic;
  } else if (spread < (calibrated ? options.min_planar_parallax
                                  : options.min_planar_parallax_uncalibrated)) {
    g->config = TwoViewConfig::kPanoramic;
    g->cam2_from_cam1 = Rigid3d(ClosestRotation(Hn_rot), Eigen::Vector3d::Zero());
    g->tri_angle_deg = 0.0;
  } else if (PoseFromHomographyMatrix(Hn, i1, i2, &pose) > 0 && pose.translation.norm() > 0) {
    g->config = TwoViewConfig::kPlanar;
    g->cam2_from_cam1 = Rigid3d(pose.rotation, pose.translation.normalized());
    if (calibrated && m.E.success)
      PreferEssentialPoseIfBetter(i1, i2, m.E.model, keep_normalized, g);
    g->tri_angle_deg = MedianTriangulationAngleDeg(g->cam2_from_cam1, i1, i2);
  } else {
    g->config = TwoViewConfig::kPlanarOrPanoramic;
  }
}

// The pose of an epipolar pair from E (or F with the guessed intrinsics). With E, the pose is
// polished on the inliers in front of both cameras, and those behind leave the inlier mask.
void PoseOfEpipolarPair(const Camera& camera1, const Camera& camera2, Model model,
                        const MatchedPoints& p, const std::vector<Eigen::Vector2d>& i1,
                        const std::vector<Eigen::Vector2d>& i2, const TwoViewModels& m,
                        std::vector<char>* inlier, TwoViewGeometry* g) {
  const Eigen::Matrix3d Ep = model == Model::kE
                                 ? m.E.model
                                 : Eigen::Matrix3d(camera2.CalibrationMatrix().transpose() *
                                                   m.F.model * camera1.CalibrationMatrix());
  Rigid3d pose;
  std::vector<char> in_front;
  if (PoseFromEssentialMatrix(Ep, i1, i2, &pose, &in_front) < 5) return;
  if (model == Model::kE) {
    // Plain least squares: the inliers are already filtered, so it is the efficient choice.
    const std::vector<Eigen::Vector2d> f1 = Select(i1, in_front), f2 = Select(i2, in_front);
    Rigid3d refined = pose;
    if (RefineRelativePose(f1, f2, &refined, 20)) pose = refined;
    g->E = EssentialMatrixFromPose(pose);
    size_t k = 0;
    for (size_t i = 0; i < inlier->size(); ++i) {
      if ((*inlier)[i]) (*inlier)[i] = in_front[k++];
    }
  }
  g->cam2_from_cam1 = pose;
  g->tri_angle_deg =
      MedianTriangulationAngleDeg(pose, Select(p.n1, *inlier), Select(p.n2, *inlier));
}

}  // namespace

void TwoViewGeometryOptions::Check() const {
  MVR_CHECK_OPTION(min_num_inliers >= 8, "verification.min_num_inliers", "must be >= 8");
  MVR_CHECK_OPTION(max_error_px > 0, "verification.max_error_px", "must be > 0");
  MVR_CHECK_OPTION(inlier_max_error_px > 0, "verification.inlier_max_error_px", "must be > 0");
  MVR_CHECK_OPTION(chance_inlier_share >= 0 && chance_inlier_share < 1,
                   "verification.chance_inlier_share", "must be in [0, 1)");
  MVR_CHECK_OPTION(significance_sigmas >= 0, "verification.significance_sigmas", "must be >= 0");
  MVR_CHECK_OPTION(confidence > 0 && confidence < 1, "verification.confidence",
                   "must be in (0, 1)");
  MVR_CHECK_OPTION(max_num_trials >= 1, "verification.max_num_trials", "must be >= 1");
  MVR_CHECK_OPTION(min_E_F_inlier_ratio > 0 && min_E_F_inlier_ratio <= 1,
                   "verification.min_E_F_inlier_ratio", "must be in (0, 1]");
  MVR_CHECK_OPTION(max_H_inlier_ratio > 0 && max_H_inlier_ratio <= 1,
                   "verification.max_H_inlier_ratio", "must be in (0, 1]");
  MVR_CHECK_OPTION(min_planar_parallax >= 0, "verification.min_planar_parallax", "must be >= 0");
  MVR_CHECK_OPTION(epipolar_chance_share >= 0 && epipolar_chance_share < 1,
                   "verification.epipolar_chance_share", "must be in [0, 1)");
  MVR_CHECK_OPTION(min_planar_parallax_uncalibrated >= 0,
                   "verification.min_planar_parallax_uncalibrated", "must be >= 0");
}

int MinSignificantInliers(int n, int s, const TwoViewGeometryOptions& o) {
  const double c = o.chance_inlier_share;
  const double m = std::max(0, n - s);
  const double k = s + c * m + o.significance_sigmas * std::sqrt(c * (1 - c) * m);
  return std::max(o.min_num_inliers, static_cast<int>(std::ceil(k)));
}

Camera GuessCamera(int width, int height) {
  return Camera::Create(1, CameraModelId::kSimplePinhole, 1.2 * std::max(width, height), width,
                        height);
}

double MedianTriangulationAngleDeg(const Rigid3d& cam2_from_cam1,
                                   const std::vector<Eigen::Vector2d>& x1,
                                   const std::vector<Eigen::Vector2d>& x2) {
  if (!(cam2_from_cam1.translation.norm() > 0)) return 0.0;
  std::vector<Matrix3x4d> poses(2);
  poses[0] = Matrix3x4d::Zero();
  poses[0].leftCols<3>().setIdentity();
  poses[1] = cam2_from_cam1.ToMatrix();
  const Eigen::Vector3d c1 = Eigen::Vector3d::Zero(), c2 = cam2_from_cam1.Center();
  std::vector<double> angles;
  std::vector<Eigen::Vector2d> obs(2);
  for (size_t i = 0; i < x1.size(); ++i) {
    obs[0] = x1[i];
    obs[1] = x2[i];
    Eigen::Vector3d X;
    if (!TriangulatePointDLT(poses, obs, &X)) continue;
    if (!(PointDepth(poses[0], X) > 0) || !(PointDepth(poses[1], X) > 0)) continue;
    angles.push_back(TriangulationAngle(c1, c2, X) * 180.0 / M_PI);
  }
  return Median(angles);
}

TwoViewGeometry EstimateTwoViewGeometry(const Camera& camera1, const Camera& camera2,
                                        bool calibrated, const std::vector<Keypoint>& keypoints1,
                                        const std::vector<Keypoint>& keypoints2,
                                        const FeatureMatches& matches,
                                        const TwoViewGeometryOptions& options,
                                        TwoViewGeometryReport* report_out) {
  options.Check();
  TwoViewGeometryReport report;
  TwoViewGeometry g;
  g.config = TwoViewConfig::kDegenerate;
  const int n = static_cast<int>(matches.size());
  g.num_raw_matches = n;
  report.num_matches = n;
  auto finish = [&]() {
    if (report_out) *report_out = report;
    return g;
  };
  if (n < options.min_num_inliers) return finish();

  const MatchedPoints p =
      PointsOfMatches(camera1, camera2, calibrated, keypoints1, keypoints2, matches);
  TwoViewModels m;
  EstimateFundamental(p, options, &m, &report);
  if (m.nF < MinSignificantInliers(n, 7, options)) return finish();
  g.F = m.F.model;
  EstimateHomographyAfterF(p, options, &m, &report);
  if (m.H.success) g.H = m.H.model;
  const double focal = 0.5 * (camera1.MeanFocalLength() + camera2.MeanFocalLength());
  if (calibrated) {
    EstimateEssential(p, options, focal, &m, &report);
    if (m.E.success) g.E = m.E.model;
  }

  const FairSupport fair = CompareSupportFairly(p, calibrated, focal, m, options, &report);
  const Classification c = ClassifyBySupport(calibrated, n, m, fair, options);
  if (c.model == Model::kNone) return finish();
  g.config = c.config;
  double keep = 0;
  std::vector<char> inlier = KeepInliersAtTheNoiseLevel(p, c.model, focal, m, options, &keep);

  if (options.compute_relative_pose || c.planar_or_panoramic) {
    const std::vector<Eigen::Vector2d> i1 = Select(p.n1, inlier), i2 = Select(p.n2, inlier);
    if (c.planar_or_panoramic) {
      PoseOfPlanarOrPanoramicPair(camera1, camera2, calibrated, i1, i2, m, keep / focal, options,
                                  &g, &report);
    } else {
      PoseOfEpipolarPair(camera1, camera2, c.model, p, i1, i2, m, &inlier, &g);
    }
  }

  for (int i = 0; i < n; ++i)
    if (inlier[i]) g.inlier_matches.push_back(matches[i]);
  if (static_cast<int>(g.inlier_matches.size()) < options.min_num_inliers) {
    g.config = TwoViewConfig::kDegenerate;
    g.inlier_matches.clear();
  }
  return finish();
}

}  // namespace mvr
