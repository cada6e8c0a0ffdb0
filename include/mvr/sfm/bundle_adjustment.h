// Bundle adjustment with Ceres: camera poses, 3-D points and (optionally) intrinsics refined by
// minimising the reprojection errors of the observations, in pixels.
//
// Costs: one hand-written cost per camera model with analytic Jacobians (camera_models.h
// ImgFromCamJacobian), poses as an Eigen quaternion (EigenQuaternionManifold) and a translation,
// cam_from_world. The gauge is fixed by the caller's choice of constant poses (see
// BundleAdjustmentConfig); the linear solver follows the problem size unless forced.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"

namespace mvr {

enum class LossType { kTrivial, kHuber, kCauchy, kSoftL1 };
const char* LossTypeName(LossType type);
// "trivial", "huber", "cauchy", "soft_l1"; throws OptionError for anything else.
LossType LossTypeFromName(const std::string& name);

enum class BALinearSolver { kAuto, kDenseSchur, kSparseSchur, kIterativeSchur };

struct BundleAdjustmentOptions {
  LossType loss = LossType::kTrivial;
  double loss_scale = 1.0;  // pixels: where the robust loss starts to bend
  // > 0: the loss bends at this many robust standard deviations of the adjusted observations'
  // residuals at the start (ResidualSigma), and at least at loss_scale pixels. The scale follows
  // the images' own noise: a hand-held, blurred sequence is not judged by a tripod's.
  double loss_scale_sigmas = 0;
  // Intrinsics: refine the focal length(s), the principal point and the distortion parameters
  // of every camera that observes a variable image (each group separately).
  bool refine_focal_length = false;
  bool refine_principal_point = false;
  bool refine_extra_params = false;
  int max_num_iterations = 50;
  double function_tolerance = 1e-6;  // relative cost decrease that stops the solver
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  BALinearSolver linear_solver = BALinearSolver::kAuto;
  // kAuto: DENSE_SCHUR up to this many variable images, SPARSE_SCHUR up to the next, then
  // ITERATIVE_SCHUR (with the SCHUR_JACOBI preconditioner).
  int max_images_dense_schur = 150;
  int max_images_sparse_schur = 1500;
  int num_threads = -1;  // <= 0: all hardware threads
  // A second thread only from this many residuals on (and so on): Ceres' threading costs more
  // than it gains on smaller problems (README, "Design measurements").
  int64_t min_residuals_per_thread = 400000;
  // After a successful solve: the standard deviations of the refined intrinsics, from the
  // covariance of the solution (Ceres' Covariance, the inverse of J^T J at the optimum, scaled by
  // the residuals' variance per degree of freedom). Costs a sparse QR of the whole Jacobian.
  bool compute_intrinsics_std = false;
  void Check() const;
};

// Robust standard deviation, in pixels, of one component of the reprojection residuals of the
// points' observations in registered images: the median residual length over sqrt(2 ln 2), the
// median length of a 2-D Gaussian residual. 0 without observations.
double ResidualSigma(const Reconstruction& rec, const std::vector<point3D_t>& point_ids);

// What a bundle adjustment touches. Residuals are the observations (in registered images) of the
// selected points; the poses of images that observe them but are not listed in `images` are held
// constant. Points are all points observed by `images` unless `points` is non-empty (then exactly
// those).
struct BundleAdjustmentConfig {
  std::set<image_t> images;             // variable poses (those in constant_poses excepted)
  std::set<image_t> constant_poses;     // listed images whose pose is held
  std::set<point3D_t> points;           // empty: every point observed by `images`
  std::set<point3D_t> constant_points;  // among the selected points, held fixed
  // Scale gauge: hold one coordinate of this image's translation (the one that changes most with
  // the model's scale relative to scale_reference_image); kInvalidImageId = none.
  image_t scale_fixed_image = kInvalidImageId;
  image_t scale_reference_image = kInvalidImageId;
};

struct BundleAdjustmentSummary {
  bool success = false;  // Ceres returned a usable solution and every parameter is finite
  std::string message;   // Ceres' termination message, or why it was rejected
  int num_iterations = 0;
  double seconds = 0.0;
  // Where the time went: building the problem, Ceres' preprocessing, evaluating residuals and
  // Jacobians, and solving the linear systems.
  double seconds_setup = 0.0;
  double seconds_preprocess = 0.0;
  double seconds_evaluation = 0.0;
  double seconds_linear_solver = 0.0;
  double initial_cost = 0.0;  // 0.5 * sum of (robustified) squared residuals, Ceres' convention
  double final_cost = 0.0;
  size_t num_residuals = 0;  // scalar residuals (2 per observation)
  size_t num_variable_images = 0;
  size_t num_constant_images = 0;
  size_t num_points = 0;
  std::string linear_solver;
  // compute_intrinsics_std: per refined camera, one standard deviation per parameter (COLMAP's
  // order; 0 for the parameters held), in the parameters' units. A camera is missing when its
  // covariance could not be computed (a rank-deficient problem: the parameters are not
  // determined).
  std::map<camera_t, std::vector<double>> intrinsics_std;
  double seconds_covariance = 0.0;  // of `seconds`
  double SecondsPerIteration() const { return num_iterations > 0 ? seconds / num_iterations : 0.0; }
  // RMS reprojection error before and after, pixels (from the costs; meaningful for kTrivial).
  double InitialRms() const;
  double FinalRms() const;
  std::string Brief() const;
};

// Runs the adjustment in place. If Ceres fails or produces a non-finite value, every parameter is
// restored to its value before the call and success is false: a failed adjustment never leaves a
// NaN pose behind.
BundleAdjustmentSummary RunBundleAdjustment(const BundleAdjustmentOptions& options,
                                            const BundleAdjustmentConfig& config,
                                            Reconstruction* reconstruction);

// The last adjustment of a model: the poses (and intrinsics) from the points seen by at least
// min_track_length images only, then the points of shorter tracks alone with every pose held.
// A two-view point constrains its pair no more than the verified two-view geometry did, and on
// real photographs the short tracks hold most of the wrong matches that survive verification:
// with them, the adjustment bends the model (README, "Design measurements"). Falls back to one
// plain adjustment when the long tracks are too few (fewer than 100, or fewer than 10 in some
// variable image).
BundleAdjustmentSummary RunFinalBundleAdjustment(const BundleAdjustmentOptions& options,
                                                 const BundleAdjustmentConfig& config,
                                                 int min_track_length,
                                                 Reconstruction* reconstruction);

// Picks the linear solver kAuto would pick for this many variable images.
BALinearSolver ChooseLinearSolver(const BundleAdjustmentOptions& options, size_t num_images);

}  // namespace mvr
