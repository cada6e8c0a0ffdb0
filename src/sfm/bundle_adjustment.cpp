#include "mvr/sfm/bundle_adjustment.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <unordered_map>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "reprojection_cost.h"

namespace mvr {

const char* LossTypeName(LossType type) {
  switch (type) {
    case LossType::kTrivial:
      return "trivial";
    case LossType::kHuber:
      return "huber";
    case LossType::kCauchy:
      return "cauchy";
    case LossType::kSoftL1:
      return "soft_l1";
  }
  return "unknown";
}

LossType LossTypeFromName(const std::string& name) {
  for (LossType t : {LossType::kTrivial, LossType::kHuber, LossType::kCauchy, LossType::kSoftL1}) {
    if (name == LossTypeName(t)) return t;
  }
  throw OptionError("ba.loss", "unknown loss '" + name + "' (trivial, huber, cauchy, soft_l1)");
}

void BundleAdjustmentOptions::Check() const {
  MVR_CHECK_OPTION(loss_scale > 0, "ba.loss_scale", "must be > 0");
  MVR_CHECK_OPTION(loss_scale_sigmas >= 0, "ba.loss_scale_sigmas", "must be >= 0");
  MVR_CHECK_OPTION(max_num_iterations >= 1, "ba.max_num_iterations", "must be >= 1");
  MVR_CHECK_OPTION(function_tolerance >= 0 && gradient_tolerance >= 0 && parameter_tolerance >= 0,
                   "ba.tolerances", "must be >= 0");
  MVR_CHECK_OPTION(max_images_dense_schur >= 1 && max_images_sparse_schur >= max_images_dense_schur,
                   "ba.max_images_sparse_schur", "must be >= max_images_dense_schur >= 1");
}

BALinearSolver ChooseLinearSolver(const BundleAdjustmentOptions& options, size_t num_images) {
  if (options.linear_solver != BALinearSolver::kAuto) return options.linear_solver;
  if (num_images <= static_cast<size_t>(options.max_images_dense_schur)) {
    return BALinearSolver::kDenseSchur;
  }
  if (num_images <= static_cast<size_t>(options.max_images_sparse_schur)) {
    return BALinearSolver::kSparseSchur;
  }
  return BALinearSolver::kIterativeSchur;
}

// cost = 0.5 * sum r^2 over num_residuals scalar residuals, 2 per observation: the RMS of the
// pixel error per observation is sqrt(2 * cost / (num_residuals / 2)).
double BundleAdjustmentSummary::InitialRms() const {
  return num_residuals ? std::sqrt(4.0 * initial_cost / num_residuals) : 0.0;
}
double BundleAdjustmentSummary::FinalRms() const {
  return num_residuals ? std::sqrt(4.0 * final_cost / num_residuals) : 0.0;
}

std::string BundleAdjustmentSummary::Brief() const {
  return fmt::format(
      "BA {}: {} images ({} constant), {} points, {} residuals, {} iterations in {:.3f} s "
      "({:.2f} ms/iteration; setup {:.3f}, preprocess {:.3f}, evaluation {:.3f}, linear solver "
      "{:.3f}), cost {:.6g} -> {:.6g}, {}",
      success ? "ok" : "FAILED", num_variable_images, num_constant_images, num_points,
      num_residuals, num_iterations, seconds, 1e3 * SecondsPerIteration(), seconds_setup,
      seconds_preprocess, seconds_evaluation, seconds_linear_solver, initial_cost, final_cost,
      linear_solver);
}

namespace {

ceres::LossFunction* MakeLoss(LossType type, double scale) {
  switch (type) {
    case LossType::kTrivial:
      return nullptr;
    case LossType::kHuber:
      return new ceres::HuberLoss(scale);
    case LossType::kCauchy:
      return new ceres::CauchyLoss(scale);
    case LossType::kSoftL1:
      return new ceres::SoftLOneLoss(scale);
  }
  return nullptr;
}

// Parameter indices of the intrinsics that stay constant under the options.
std::vector<int> ConstantIntrinsics(const Camera& camera, const BundleAdjustmentOptions& o) {
  std::vector<int> constant;
  VisitCameraModel(camera.model_id, [&](auto m) {
    using M = decltype(m);
    for (int i = 0; i < M::kNumParams; ++i) {
      const bool focal = i == M::kFx || i == M::kFy;
      const bool pp = i == M::kCx || i == M::kCy;
      const bool refine = focal ? o.refine_focal_length
                          : pp  ? o.refine_principal_point
                                : o.refine_extra_params;
      if (!refine) constant.push_back(i);
    }
  });
  return constant;
}

bool AllFinite(const double* p, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(p[i])) return false;
  }
  return true;
}

ceres::Context* SharedContext() {
  // One thread pool for every adjustment of the process (creating threads per solve is slow).
  static ceres::Context* context = [] {
    // Ceres reports recoverable events (a failed Cholesky that Levenberg-Marquardt answers with
    // more damping) through glog warnings on stderr; the summary says what matters, so glog shows
    // errors only unless mvrecon logs at debug level.
    if (!LogEnabled(LogLevel::kDebug)) FLAGS_minloglevel = google::GLOG_ERROR;
    return ceres::Context::Create();
  }();
  return context;
}

}  // namespace

namespace {

// The points of the adjustment: config.points, or else every point the images of config.images
// observe (sorted, unique).
std::vector<point3D_t> CollectPointIds(const BundleAdjustmentConfig& config,
                                       const Reconstruction& rec) {
  std::vector<point3D_t> point_ids;
  if (!config.points.empty()) {
    point_ids.assign(config.points.begin(), config.points.end());
    return point_ids;
  }
  for (image_t id : config.images) {
    const Image& image = rec.GetImage(id);
    if (!image.registered) continue;
    for (const Point2D& p : image.points2D) {
      if (p.HasPoint3D()) point_ids.push_back(p.point3D_id);
    }
  }
  std::sort(point_ids.begin(), point_ids.end());
  point_ids.erase(std::unique(point_ids.begin(), point_ids.end()), point_ids.end());
  return point_ids;
}

// The registered images observing the points (sorted, unique).
std::vector<image_t> CollectObservingImageIds(const std::vector<point3D_t>& point_ids,
                                              const Reconstruction& rec) {
  std::vector<image_t> image_ids;
  for (point3D_t pid : point_ids) {
    if (!rec.HasPoint3D(pid)) continue;
    for (const TrackElement& el : rec.GetPoint3D(pid).track) {
      if (rec.GetImage(el.image_id).registered) image_ids.push_back(el.image_id);
    }
  }
  std::sort(image_ids.begin(), image_ids.end());
  image_ids.erase(std::unique(image_ids.begin(), image_ids.end()), image_ids.end());
  return image_ids;
}

// The cameras of the images (sorted, unique).
std::vector<camera_t> CollectCameraIds(const std::vector<image_t>& image_ids,
                                       const Reconstruction& rec) {
  std::vector<camera_t> camera_ids;
  for (image_t id : image_ids) camera_ids.push_back(rec.GetImage(id).camera_id);
  std::sort(camera_ids.begin(), camera_ids.end());
  camera_ids.erase(std::unique(camera_ids.begin(), camera_ids.end()), camera_ids.end());
  return camera_ids;
}

ceres::Problem::Options MakeProblemOptions() {
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.enable_fast_removal = false;
  problem_options.disable_all_safety_checks = true;
  problem_options.context = SharedContext();
  return problem_options;
}

ceres::LinearSolverType CeresLinearSolver(BALinearSolver solver) {
  switch (solver) {
    case BALinearSolver::kAuto:
    case BALinearSolver::kDenseSchur:
      return ceres::DENSE_SCHUR;
    case BALinearSolver::kSparseSchur:
      return ceres::SPARSE_SCHUR;
    case BALinearSolver::kIterativeSchur:
      return ceres::ITERATIVE_SCHUR;
  }
  return ceres::DENSE_SCHUR;
}

// One adjustment: copies the parameters out of the model, builds the Ceres problem, solves it
// and writes the result back when it is usable.
class BundleAdjuster {
 public:
  BundleAdjuster(const BundleAdjustmentOptions& options, const BundleAdjustmentConfig& config,
                 Reconstruction* rec)
      : options_(options),
        config_(config),
        rec_(*rec),
        loss_(MakeLoss(options.loss, options.loss_scale)),
        problem_(MakeProblemOptions()) {}

  BundleAdjustmentSummary Run() {
    const std::vector<point3D_t> point_ids = CollectPointIds(config_, rec_);
    const std::vector<image_t> image_ids = CollectObservingImageIds(point_ids, rec_);
    CopyPosesAndIntrinsics(image_ids, CollectCameraIds(image_ids, rec_));
    CopyPoints(point_ids);
    MarkRefinedCameras();
    AddPointsToProblem();
    const size_t num_variable_points = ParameterizePoints();
    ParameterizePoses();
    AddScaleGauge();
    ParameterizeCameras();
    if (summary_.num_residuals == 0 || summary_.num_variable_images + summary_.num_points == 0) {
      summary_.success = true;
      summary_.message = "nothing to adjust";
      summary_.seconds = timer_.ElapsedSeconds();
      return summary_;
    }
    Solve(MakeSolverOptions(num_variable_points));
    summary_.seconds = timer_.ElapsedSeconds();
    LogDebug("{}", summary_.Brief());
    return summary_;
  }

 private:
  struct PoseEntry {
    Image* image = nullptr;
    bool variable = false;
    size_t offset = 0;  // into camera_storage_
  };
  struct CameraEntry {
    Camera* camera = nullptr;
    size_t offset = 0;  // into camera_storage_
    bool sees_variable = false;
    bool refined = false;
  };

  double* PoseData(const PoseEntry& e) { return camera_storage_.data() + e.offset; }
  double* CameraData(const CameraEntry& c) { return camera_storage_.data() + c.offset; }
  double* PointData(size_t k) { return point_storage_.data() + 3 * k; }

  // Parameters are copied into two contiguous buffers, in image / camera / point id order: poses
  // as 7-vectors (quaternion, translation; one block per camera keeps Ceres' Schur eliminator on
  // its fixed-size code path) followed by the intrinsics, and the points. Ceres orders parameter
  // blocks within an elimination group by address, so this also makes the solve independent of
  // where the model happens to live in memory (same input, same result, bit for bit).
  void CopyPosesAndIntrinsics(const std::vector<image_t>& image_ids,
                              const std::vector<camera_t>& camera_ids) {
    poses_.reserve(image_ids.size());
    size_t storage_size = internal::kPoseSize * image_ids.size();
    for (camera_t id : camera_ids) storage_size += rec_.GetCamera(id).params.size();
    camera_storage_.reserve(storage_size);
    for (image_t id : image_ids) {
      PoseEntry e;
      e.image = &rec_.GetImage(id);
      e.variable = config_.images.count(id) > 0 && config_.constant_poses.count(id) == 0;
      e.offset = camera_storage_.size();
      const Rigid3d& T = e.image->cam_from_world;
      for (double v : {T.rotation.x(), T.rotation.y(), T.rotation.z(), T.rotation.w(),
                       T.translation.x(), T.translation.y(), T.translation.z()}) {
        camera_storage_.push_back(v);
      }
      pose_index_.emplace(id, poses_.size());
      poses_.push_back(e);
    }
    for (camera_t id : camera_ids) {
      CameraEntry c;
      c.camera = &rec_.GetCamera(id);
      c.offset = camera_storage_.size();
      camera_storage_.insert(camera_storage_.end(), c.camera->params.begin(),
                             c.camera->params.end());
      camera_index_.emplace(id, cameras_.size());
      cameras_.push_back(c);
    }
    MVR_CHECK(camera_storage_.size() == storage_size);  // no reallocation: pointers stay valid
    for (const PoseEntry& e : poses_) CameraOf(e).sees_variable |= e.variable;
  }

  CameraEntry& CameraOf(const PoseEntry& e) {
    return cameras_[camera_index_.at(e.image->camera_id)];
  }

  // The points observed by at least one of the copied images.
  void CopyPoints(const std::vector<point3D_t>& point_ids) {
    points_.reserve(point_ids.size());
    point_storage_.reserve(3 * point_ids.size());
    for (point3D_t pid : point_ids) {
      if (!rec_.HasPoint3D(pid)) continue;
      Point3D& point = rec_.GetPoint3D(pid);
      bool any = false;
      for (const TrackElement& el : point.track) any |= pose_index_.count(el.image_id) > 0;
      if (!any) continue;
      points_.push_back(&point);
      point_ids_.push_back(pid);
      point_storage_.insert(point_storage_.end(), point.xyz.data(), point.xyz.data() + 3);
    }
  }

  // Whether the intrinsics of a camera are refined in this adjustment.
  void MarkRefinedCameras() {
    for (CameraEntry& c : cameras_) {
      c.refined = c.sees_variable &&
                  ConstantIntrinsics(*c.camera, options_).size() < c.camera->params.size();
    }
  }

  // One reprojection residual per observation of a point in a copied image.
  void AddPointsToProblem() {
    for (size_t k = 0; k < points_.size(); ++k) {
      const Point3D& point = *points_[k];
      double* xyz = PointData(k);
      const bool constant_point = config_.constant_points.count(point_ids_[k]) > 0;
      for (const TrackElement& el : point.track) {
        auto it = pose_index_.find(el.image_id);
        if (it == pose_index_.end()) continue;  // unregistered
        const PoseEntry& e = poses_[it->second];
        const CameraEntry& c = CameraOf(e);
        // A residual of constant blocks only would change nothing: leave it out.
        if (constant_point && !e.variable && !c.refined) continue;
        problem_.AddResidualBlock(
            costs_.Create(c.camera->model_id, e.image->points2D[el.point2D_idx].xy), loss_.get(),
            PoseData(e), xyz, CameraData(c));
        summary_.num_residuals += 2;
      }
    }
  }

  // Holds the constant points; returns the number of variable ones.
  size_t ParameterizePoints() {
    size_t num_variable_points = 0;
    for (size_t k = 0; k < points_.size(); ++k) {
      double* xyz = PointData(k);
      if (!problem_.HasParameterBlock(xyz)) continue;
      ++summary_.num_points;
      if (config_.constant_points.count(point_ids_[k])) {
        problem_.SetParameterBlockConstant(xyz);
      } else {
        ++num_variable_points;
      }
    }
    return num_variable_points;
  }

  void ParameterizePoses() {
    for (const PoseEntry& e : poses_) {
      if (!problem_.HasParameterBlock(PoseData(e))) continue;
      if (e.variable) {
        ++summary_.num_variable_images;
        problem_.SetManifold(PoseData(e), new ceres::ProductManifold<ceres::EigenQuaternionManifold,
                                                                     ceres::EuclideanManifold<3>>);
      } else {
        ++summary_.num_constant_images;
        problem_.SetParameterBlockConstant(PoseData(e));
      }
    }
  }

  // Scale gauge: a residual on the distance between two camera centres.
  void AddScaleGauge() {
    if (config_.scale_fixed_image == kInvalidImageId ||
        config_.scale_reference_image == kInvalidImageId ||
        config_.scale_fixed_image == config_.scale_reference_image ||
        !pose_index_.count(config_.scale_fixed_image) ||
        !rec_.HasImage(config_.scale_reference_image) ||
        !rec_.GetImage(config_.scale_reference_image).registered) {
      return;
    }
    const PoseEntry& e = poses_[pose_index_.at(config_.scale_fixed_image)];
    const Eigen::Vector3d ref = rec_.GetImage(config_.scale_reference_image).ProjectionCenter();
    const double d0 = (e.image->ProjectionCenter() - ref).norm();
    if (!e.variable || !(d0 > 0) || !problem_.HasParameterBlock(PoseData(e))) return;
    // Its weight only has to make the scale direction well-conditioned (the reprojection costs
    // do not depend on it); about the size of the reprojection curvature of a pose.
    const double weight = 10.0 * std::sqrt(std::max<double>(1.0, summary_.num_residuals));
    gauge_cost_.reset(
        new ceres::AutoDiffCostFunction<internal::ScaleGaugeCost, 1, internal::kPoseSize>(
            new internal::ScaleGaugeCost(ref, d0, weight)));
    problem_.AddResidualBlock(gauge_cost_.get(), nullptr, PoseData(e));
  }

  // Intrinsics: constant for cameras without a variable image, else a subset manifold over the
  // parameters the options hold.
  void ParameterizeCameras() {
    for (const CameraEntry& c : cameras_) {
      double* params = CameraData(c);
      if (!problem_.HasParameterBlock(params)) continue;
      const std::vector<int> constant = ConstantIntrinsics(*c.camera, options_);
      const int n = static_cast<int>(c.camera->params.size());
      if (!c.sees_variable || static_cast<int>(constant.size()) == n) {
        problem_.SetParameterBlockConstant(params);
      } else if (!constant.empty()) {
        problem_.SetManifold(params, new ceres::SubsetManifold(n, constant));
      }
    }
  }

  ceres::Solver::Options MakeSolverOptions(size_t num_variable_points) {
    ceres::Solver::Options solver_options;
    solver_options.logging_type = ceres::SILENT;
    solver_options.minimizer_progress_to_stdout = false;
    solver_options.max_num_iterations = options_.max_num_iterations;
    solver_options.function_tolerance = options_.function_tolerance;
    solver_options.gradient_tolerance = options_.gradient_tolerance;
    solver_options.parameter_tolerance = options_.parameter_tolerance;
    // Ceres' threads pay off only for large problems here (bench_sfm, README "Design
    // measurements"): below options.min_residuals_per_thread residuals per extra thread, fewer
    // threads.
    const int threads = ResolveNumThreads(options_.num_threads);
    const int64_t residuals = problem_.NumResiduals();
    const int64_t useful = 1 + residuals / std::max<int64_t>(1, options_.min_residuals_per_thread);
    solver_options.num_threads = static_cast<int>(std::min<int64_t>(threads, useful));
    const BALinearSolver solver = ChooseLinearSolver(options_, summary_.num_variable_images);
    solver_options.linear_solver_type = CeresLinearSolver(solver);
    if (solver == BALinearSolver::kIterativeSchur) {
      solver_options.preconditioner_type = ceres::SCHUR_JACOBI;
    }
    if (num_variable_points == 0) {
      // Poses (and intrinsics) only: a small dense problem without a Schur structure.
      solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    } else {
      solver_options.linear_solver_ordering = MakeSchurOrdering();
    }
    return solver_options;
  }

  // Points first in the elimination order (the Schur complement is over the cameras).
  std::shared_ptr<ceres::ParameterBlockOrdering> MakeSchurOrdering() {
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (size_t k = 0; k < points_.size(); ++k) {
      double* xyz = PointData(k);
      if (problem_.HasParameterBlock(xyz)) ordering->AddElementToGroup(xyz, 0);
    }
    for (const PoseEntry& e : poses_) {
      if (problem_.HasParameterBlock(PoseData(e))) ordering->AddElementToGroup(PoseData(e), 1);
    }
    for (const CameraEntry& c : cameras_) {
      double* params = CameraData(c);
      if (problem_.HasParameterBlock(params)) ordering->AddElementToGroup(params, 1);
    }
    return ordering;
  }

  void Solve(const ceres::Solver::Options& solver_options) {
    summary_.seconds_setup = timer_.ElapsedSeconds();
    ceres::Solver::Summary ceres_summary;
    ceres::Solve(solver_options, &problem_, &ceres_summary);
    summary_.seconds_preprocess = ceres_summary.preprocessor_time_in_seconds;
    summary_.seconds_evaluation = ceres_summary.residual_evaluation_time_in_seconds +
                                  ceres_summary.jacobian_evaluation_time_in_seconds;
    summary_.seconds_linear_solver = ceres_summary.linear_solver_time_in_seconds;
    summary_.linear_solver = ceres::LinearSolverTypeToString(solver_options.linear_solver_type);
    summary_.num_iterations = static_cast<int>(ceres_summary.iterations.size()) - 1;
    if (summary_.num_iterations < 0) summary_.num_iterations = 0;
    summary_.initial_cost = ceres_summary.initial_cost;
    summary_.final_cost = ceres_summary.final_cost;
    summary_.message = ceres_summary.message;
    // The model is only written when the solve is usable and finite: a failed adjustment leaves
    // it exactly as it was.
    const bool finite =
        AllFinite(camera_storage_.data(), static_cast<int>(camera_storage_.size())) &&
        AllFinite(point_storage_.data(), static_cast<int>(point_storage_.size()));
    summary_.success =
        ceres_summary.IsSolutionUsable() && finite && std::isfinite(ceres_summary.final_cost);
    if (!summary_.success) {
      if (!finite) summary_.message = "non-finite parameters after the solve; model unchanged";
      LogWarning("bundle adjustment failed ({}); model unchanged", summary_.message);
      return;
    }
    CopyResultToModel();
    if (options_.compute_intrinsics_std) {
      Timer timer;
      ComputeIntrinsicsStd();
      summary_.seconds_covariance = timer.ElapsedSeconds();
    }
  }

  // Standard deviations of the refined intrinsics: the covariance of the solution at the
  // optimum, scaled by the estimated variance of a residual (the final cost over the degrees of
  // freedom), as Ceres' Covariance assumes unit-variance residuals.
  void ComputeIntrinsicsStd() {
    std::vector<std::pair<const double*, const double*>> blocks;
    std::vector<const CameraEntry*> refined;
    for (const CameraEntry& c : cameras_) {
      const double* params = CameraData(c);
      if (!c.refined || !problem_.HasParameterBlock(params) ||
          problem_.IsParameterBlockConstant(params)) {
        continue;
      }
      blocks.emplace_back(params, params);
      refined.push_back(&c);
    }
    if (blocks.empty()) return;
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = ResolveNumThreads(options_.num_threads);
    ceres::Covariance covariance(co);
    if (!covariance.Compute(blocks, &problem_)) {
      LogDebug("bundle adjustment: the intrinsics' covariance is rank deficient");
      return;
    }
    std::vector<double*> parameter_blocks;
    problem_.GetParameterBlocks(&parameter_blocks);
    double num_parameters = 0;
    for (double* b : parameter_blocks) {
      if (!problem_.IsParameterBlockConstant(b))
        num_parameters += problem_.ParameterBlockTangentSize(b);
    }
    const double dof = static_cast<double>(problem_.NumResiduals()) - num_parameters;
    const double variance = dof > 0 ? 2.0 * summary_.final_cost / dof : 0.0;
    for (const CameraEntry* c : refined) {
      const size_t n = c->camera->params.size();
      std::vector<double> cov(n * n, 0.0);
      if (!covariance.GetCovarianceBlock(CameraData(*c), CameraData(*c), cov.data())) continue;
      std::vector<double> sd(n);
      for (size_t i = 0; i < n; ++i) sd[i] = std::sqrt(std::max(0.0, cov[i * n + i] * variance));
      summary_.intrinsics_std[c->camera->camera_id] = sd;
    }
  }

  void CopyResultToModel() {
    for (const PoseEntry& e : poses_) {
      if (!e.variable) continue;
      const double* p = PoseData(e);
      e.image->cam_from_world.rotation = Eigen::Quaterniond(p[3], p[0], p[1], p[2]).normalized();
      e.image->cam_from_world.translation = Eigen::Vector3d(p[4], p[5], p[6]);
    }
    for (const CameraEntry& c : cameras_) {
      std::copy(camera_storage_.begin() + c.offset,
                camera_storage_.begin() + c.offset + c.camera->params.size(),
                c.camera->params.begin());
    }
    for (size_t k = 0; k < points_.size(); ++k) {
      points_[k]->xyz = Eigen::Vector3d(point_storage_[3 * k], point_storage_[3 * k + 1],
                                        point_storage_[3 * k + 2]);
    }
  }

  const BundleAdjustmentOptions& options_;
  const BundleAdjustmentConfig& config_;
  Reconstruction& rec_;
  Timer timer_;
  BundleAdjustmentSummary summary_;

  std::vector<double> camera_storage_;  // poses, then intrinsics
  std::vector<PoseEntry> poses_;
  std::unordered_map<image_t, size_t> pose_index_;
  std::vector<CameraEntry> cameras_;
  std::unordered_map<camera_t, size_t> camera_index_;
  std::vector<Point3D*> points_;
  std::vector<point3D_t> point_ids_;  // of points_
  std::vector<double> point_storage_;

  // The cost functions and the loss outlive the problem (declared before it).
  internal::ReprojectionCostStore costs_;
  std::unique_ptr<ceres::CostFunction> gauge_cost_;
  std::unique_ptr<ceres::LossFunction> loss_;
  ceres::Problem problem_;
};

// The points the plain adjustment would take.
std::set<point3D_t> CandidatePoints(const BundleAdjustmentConfig& config,
                                    const Reconstruction& rec) {
  std::set<point3D_t> candidates = config.points;
  if (candidates.empty()) {
    for (image_t id : config.images) {
      for (const Point2D& p : rec.GetImage(id).points2D) {
        if (p.HasPoint3D()) candidates.insert(p.point3D_id);
      }
    }
  }
  return candidates;
}

// Whether the long tracks alone hold the model: enough of them, and every variable image sees
// enough of them.
bool LongTracksHoldEveryPose(const BundleAdjustmentConfig& config,
                             const std::set<point3D_t>& long_points, const Reconstruction& rec) {
  if (long_points.size() < 100) return false;
  for (image_t id : config.images) {
    if (config.constant_poses.count(id)) continue;
    size_t n = 0;
    for (const Point2D& p : rec.GetImage(id).points2D)
      n += p.HasPoint3D() && long_points.count(p.point3D_id);
    if (n < 10) return false;
  }
  return true;
}

}  // namespace

namespace {

// The options with the loss scale taken from the residuals where loss_scale_sigmas asks for it.
BundleAdjustmentOptions WithResolvedLossScale(const BundleAdjustmentOptions& options,
                                              const BundleAdjustmentConfig& config,
                                              const Reconstruction& rec) {
  BundleAdjustmentOptions o = options;
  if (o.loss_scale_sigmas > 0 && o.loss != LossType::kTrivial) {
    const std::set<point3D_t> ids = CandidatePoints(config, rec);
    const double sigma = ResidualSigma(rec, std::vector<point3D_t>(ids.begin(), ids.end()));
    o.loss_scale = std::max(o.loss_scale, o.loss_scale_sigmas * sigma);
    LogDebug("bundle adjustment: residual sigma {:.3f} px, {} loss at {:.3f} px", sigma,
             LossTypeName(o.loss), o.loss_scale);
  }
  o.loss_scale_sigmas = 0;
  return o;
}

}  // namespace

double ResidualSigma(const Reconstruction& rec, const std::vector<point3D_t>& point_ids) {
  std::vector<double> lengths;
  for (point3D_t id : point_ids) {
    if (!rec.HasPoint3D(id)) continue;
    const Point3D& point = rec.GetPoint3D(id);
    for (const TrackElement& el : point.track) {
      const Image& image = rec.GetImage(el.image_id);
      if (!image.registered) continue;
      const Eigen::Vector3d p = image.cam_from_world * point.xyz;
      if (!(p.z() > 0)) continue;
      lengths.push_back(
          (rec.GetCamera(image.camera_id).ImgFromCam(p) - image.points2D[el.point2D_idx].xy)
              .norm());
    }
  }
  if (lengths.empty()) return 0;
  auto mid = lengths.begin() + lengths.size() / 2;
  std::nth_element(lengths.begin(), mid, lengths.end());
  return *mid / std::sqrt(2 * std::log(2.0));
}

BundleAdjustmentSummary RunBundleAdjustment(const BundleAdjustmentOptions& options,
                                            const BundleAdjustmentConfig& config,
                                            Reconstruction* rec) {
  options.Check();
  return BundleAdjuster(WithResolvedLossScale(options, config, *rec), config, rec).Run();
}

BundleAdjustmentSummary RunFinalBundleAdjustment(const BundleAdjustmentOptions& options,
                                                 const BundleAdjustmentConfig& config,
                                                 int min_track_length, Reconstruction* rec) {
  options.Check();
  // One loss scale for both steps, from the whole model's residuals.
  const BundleAdjustmentOptions resolved = WithResolvedLossScale(options, config, *rec);
  if (min_track_length <= 2) return RunBundleAdjustment(resolved, config, rec);
  std::set<point3D_t> long_points, short_points;
  for (point3D_t id : CandidatePoints(config, *rec)) {
    const bool is_long = rec->GetPoint3D(id).track.size() >= static_cast<size_t>(min_track_length);
    (is_long ? long_points : short_points).insert(id);
  }
  if (!LongTracksHoldEveryPose(config, long_points, *rec) || short_points.empty()) {
    return RunBundleAdjustment(resolved, config, rec);
  }
  // The poses (and intrinsics) with the long tracks, then the short tracks' points alone.
  BundleAdjustmentConfig poses = config;
  poses.points = long_points;
  for (point3D_t id : config.constant_points) {
    if (!long_points.count(id)) poses.constant_points.erase(id);
  }
  BundleAdjustmentSummary summary = RunBundleAdjustment(resolved, poses, rec);
  BundleAdjustmentConfig points = config;
  points.points = short_points;
  points.constant_poses = config.images;
  points.scale_fixed_image = kInvalidImageId;
  points.scale_reference_image = kInvalidImageId;
  BundleAdjustmentOptions points_only = resolved;
  points_only.refine_focal_length = points_only.refine_principal_point = false;
  points_only.refine_extra_params = false;
  const BundleAdjustmentSummary s2 = RunBundleAdjustment(points_only, points, rec);
  summary.success = summary.success && s2.success;
  summary.seconds += s2.seconds;
  return summary;
}

}  // namespace mvr
