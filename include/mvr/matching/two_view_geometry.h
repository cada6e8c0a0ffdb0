// Geometric verification of one image pair (COLMAP-like): the putative matches are explained by a
// fundamental matrix (7-point, pixels), a homography (4-point, pixels) and, when both cameras'
// intrinsics are known, an essential matrix (5-point, normalised coordinates), each by LO-RANSAC
// (estimators/ransac.h). Comparing the models' support classifies the pair:
//   kDegenerate      fewer than min_num_inliers matches fit any model;
//   kCalibrated      E explains the matches (with known intrinsics; see trust_intrinsics), and
//                    H clearly fewer;
//   kUncalibrated    intrinsics unknown, F explains the matches, H clearly fewer;
//   kPlanar          H explains (almost) all of the matches and its decomposition has parallax;
//   kPanoramic       H explains them and there is (next to) no parallax: pure rotation, or a
//                    baseline too small to triangulate from.
// F and H relate undistorted pixels when the intrinsics are known (the distortion is removed
// first), the keypoints as they are otherwise.
// The pair keeps the inliers of the winning model, F / E / H, cam2_from_cam1 (from E, refined on
// the inliers; from H for kPlanar / kPanoramic; for kUncalibrated from F and the guessed
// intrinsics, a rough estimate only) and the median triangulation angle of the inliers.
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/camera.h"
#include "mvr/core/features.h"

namespace mvr {

struct TwoViewGeometryOptions {
  int min_num_inliers = 20;   // fewer inliers for every model: kDegenerate (COLMAP: 15)
  double max_error_px = 4.0;  // RANSAC threshold (Sampson distance for F and E, transfer for H)
  // Inliers kept in the result: residual of the final model below the 99.7% quantile of correct
  // matches at the noise estimated from the model's inliers, but at least this (Sampson distance,
  // pixels; 1.67 times this for a homography's transfer error) and at most max_error_px. Tighter
  // than the RANSAC threshold, so that wrong matches lying near an epipolar line are dropped.
  double inlier_max_error_px = 1.0;
  // Significance of the support: RANSAC on n random matches still finds a model that fits its
  // sample plus a share of the others by chance (the README's results give the share measured
  // for F and E at 4 px after local optimisation). A pair is verified only if its inliers exceed
  //   s + c (n - s) + z sqrt(c (1 - c) (n - s))     (s = sample size, c = chance_inlier_share,
  //                                                   z = significance_sigmas),
  // which removes the pairs that do not overlap at all (the main source of wrong "verified"
  // matches in exhaustive matching).
  double chance_inlier_share = 0.12;
  double significance_sigmas = 3.0;
  double confidence = 0.9999;  // RANSAC confidence
  int max_num_trials = 2000;   // per model; LO-RANSAC rarely needs more after the ratio test
  // With known intrinsics, trust them: a pair needs a significant essential matrix (else it is
  // kDegenerate, not kUncalibrated), and its E inliers are kept even where F fits more matches
  // (F's two extra degrees of freedom also absorb more chance matches). Off: COLMAP's rule, E
  // only if it keeps min_E_F_inlier_ratio of F's inliers, else kUncalibrated.
  bool trust_intrinsics = true;
  double min_E_F_inlier_ratio = 0.95;
  // H explains the pair (planar or panoramic) when it keeps more than this share of the inliers
  // of E (calibrated) or F (uncalibrated). The counts are compared fairly: H's with the
  // first-order transfer error, both divided by the share of correct matches their residual keeps
  // at the estimated noise, and E's / F's less the matches a correct epipolar geometry absorbs by
  // chance (epipolar_chance_share of the others: a band around each epipolar line).
  double max_H_inlier_ratio = 0.8;
  double epipolar_chance_share = 0.05;
  // Planar versus panoramic: the parallax of the homography, (s1 - s3) / s2 of the singular values
  // of K2^-1 H K1 (0 for a pure rotation, about the translation in units of the plane's distance
  // otherwise); below this the pair is panoramic.
  double min_planar_parallax = 0.02;
  // The same with unknown intrinsics, where the parallax is the smallest value over focal lengths
  // 1/3 to 3 times the guess (a principal point off the centre adds a little).
  double min_planar_parallax_uncalibrated = 0.05;
  bool symmetric_homography_error = false;  // symmetric instead of one-sided transfer error
  bool compute_relative_pose = true;        // cam2_from_cam1 and tri_angle_deg
  uint64_t random_seed = 0;
  void Check() const;
};

// What the three RANSAC runs found (for statistics and debugging).
struct TwoViewGeometryReport {
  int num_matches = 0;
  int num_inliers_F = 0, num_inliers_E = 0, num_inliers_H = 0;
  int num_trials_F = 0, num_trials_E = 0, num_trials_H = 0;
  double planar_parallax = 0.0;  // of the homography (see min_planar_parallax), when computed
  // H's support as compared with E's / F's, over its RANSAC inlier count (see max_H_inlier_ratio).
  double h_support_correction = 1.0;
};

// The camera that verification assumes when the intrinsics are unknown: SIMPLE_PINHOLE with focal
// 1.2 * max(width, height) and the principal point at the image centre.
Camera GuessCamera(int width, int height);

// Verifies the matches between keypoints1 and keypoints2 (indices into them). calibrated = the two
// cameras' intrinsics are known (then E is estimated); otherwise the cameras serve only to
// convert thresholds and to give kUncalibrated pairs a rough relative pose. A pair that fails
// comes back as kDegenerate; bad indices are a broken invariant (MVR_CHECK).
TwoViewGeometry EstimateTwoViewGeometry(const Camera& camera1, const Camera& camera2,
                                        bool calibrated, const std::vector<Keypoint>& keypoints1,
                                        const std::vector<Keypoint>& keypoints2,
                                        const FeatureMatches& matches,
                                        const TwoViewGeometryOptions& options,
                                        TwoViewGeometryReport* report = nullptr);

// The fewest inliers of n matches that are significant for a model of sample size s (see
// TwoViewGeometryOptions::chance_inlier_share).
int MinSignificantInliers(int n, int sample_size, const TwoViewGeometryOptions& options);

// Median triangulation angle (degrees) of normalised correspondences under cam2_from_cam1 (any
// translation scale), over the points in front of both cameras; 0 if there are none.
double MedianTriangulationAngleDeg(const Rigid3d& cam2_from_cam1,
                                   const std::vector<Eigen::Vector2d>& x1,
                                   const std::vector<Eigen::Vector2d>& x2);

}  // namespace mvr
