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

BundleAdjustmentSummary RunBundleAdjustment(const BundleAdjustmentOptions& options,
                                            const BundleAdjustmentConfig& config,
                                            Reconstruction* rec) {
  options.Check();
  Timer timer;
  BundleAdjustmentSummary summary;

  // --- the points ----------------------------------------------------------------------------
  std::vector<point3D_t> point_ids;
  if (!config.points.empty()) {
    point_ids.assign(config.points.begin(), config.points.end());
  } else {
    for (image_t id : config.images) {
      const Image& image = rec->GetImage(id);
      if (!image.registered) continue;
      for (const Point2D& p : image.points2D) {
        if (p.HasPoint3D()) point_ids.push_back(p.point3D_id);
      }
    }
    std::sort(point_ids.begin(), point_ids.end());
    point_ids.erase(std::unique(point_ids.begin(), point_ids.end()), point_ids.end());
  }

  // Parameters are copied into two contiguous buffers, in image / camera / point id order: poses
  // as 7-vectors (quaternion, translation; one block per camera keeps Ceres' Schur eliminator on
  // its fixed-size code path) followed by the intrinsics, and the points. Ceres orders parameter
  // blocks within an elimination group by address, so this also makes the solve independent of
  // where the model happens to live in memory (same input, same result, bit for bit).
  struct PoseEntry {
    Image* image = nullptr;
    bool variable = false;
    size_t offset = 0;  // into camera_storage
  };
  std::vector<image_t> image_ids;
  for (point3D_t pid : point_ids) {
    if (!rec->HasPoint3D(pid)) continue;
    for (const TrackElement& el : rec->GetPoint3D(pid).track) {
      if (rec->GetImage(el.image_id).registered) image_ids.push_back(el.image_id);
    }
  }
  std::sort(image_ids.begin(), image_ids.end());
  image_ids.erase(std::unique(image_ids.begin(), image_ids.end()), image_ids.end());
  std::vector<camera_t> camera_ids;
  for (image_t id : image_ids) camera_ids.push_back(rec->GetImage(id).camera_id);
  std::sort(camera_ids.begin(), camera_ids.end());
  camera_ids.erase(std::unique(camera_ids.begin(), camera_ids.end()), camera_ids.end());

  std::vector<double> camera_storage;
  std::vector<PoseEntry> poses;
  std::unordered_map<image_t, size_t> pose_index;
  poses.reserve(image_ids.size());
  size_t storage_size = internal::kPoseSize * image_ids.size();
  for (camera_t id : camera_ids) storage_size += rec->GetCamera(id).params.size();
  camera_storage.reserve(storage_size);
  for (image_t id : image_ids) {
    PoseEntry e;
    e.image = &rec->GetImage(id);
    e.variable = config.images.count(id) > 0 && config.constant_poses.count(id) == 0;
    e.offset = camera_storage.size();
    const Rigid3d& T = e.image->cam_from_world;
    for (double v : {T.rotation.x(), T.rotation.y(), T.rotation.z(), T.rotation.w(),
                     T.translation.x(), T.translation.y(), T.translation.z()}) {
      camera_storage.push_back(v);
    }
    pose_index.emplace(id, poses.size());
    poses.push_back(e);
  }
  struct CameraEntry {
    Camera* camera = nullptr;
    size_t offset = 0;
    bool sees_variable = false;
    bool refined = false;
  };
  std::vector<CameraEntry> cameras;
  std::unordered_map<camera_t, size_t> camera_index;
  for (camera_t id : camera_ids) {
    CameraEntry c;
    c.camera = &rec->GetCamera(id);
    c.offset = camera_storage.size();
    camera_storage.insert(camera_storage.end(), c.camera->params.begin(), c.camera->params.end());
    camera_index.emplace(id, cameras.size());
    cameras.push_back(c);
  }
  MVR_CHECK(camera_storage.size() == storage_size);  // no reallocation: pointers stay valid
  auto pose_data = [&](const PoseEntry& e) { return camera_storage.data() + e.offset; };
  for (const PoseEntry& e : poses)
    cameras[camera_index.at(e.image->camera_id)].sees_variable |= e.variable;

  std::vector<Point3D*> points;
  std::vector<point3D_t> used_point_ids;
  std::vector<double> point_storage;
  points.reserve(point_ids.size());
  point_storage.reserve(3 * point_ids.size());
  for (point3D_t pid : point_ids) {
    if (!rec->HasPoint3D(pid)) continue;
    Point3D& point = rec->GetPoint3D(pid);
    bool any = false;
    for (const TrackElement& el : point.track) any |= pose_index.count(el.image_id) > 0;
    if (!any) continue;
    points.push_back(&point);
    used_point_ids.push_back(pid);
    point_storage.insert(point_storage.end(), point.xyz.data(), point.xyz.data() + 3);
  }

  internal::ReprojectionCostStore costs;  // outlive the problem (declared first)
  std::unique_ptr<ceres::CostFunction> gauge_cost;
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.enable_fast_removal = false;
  problem_options.disable_all_safety_checks = true;
  problem_options.context = SharedContext();
  std::unique_ptr<ceres::LossFunction> loss(MakeLoss(options.loss, options.loss_scale));
  ceres::Problem problem(problem_options);

  // Whether the intrinsics of a camera are refined in this adjustment.
  for (CameraEntry& c : cameras) {
    c.refined =
        c.sees_variable && ConstantIntrinsics(*c.camera, options).size() < c.camera->params.size();
  }
  for (size_t k = 0; k < points.size(); ++k) {
    Point3D& point = *points[k];
    double* xyz = point_storage.data() + 3 * k;
    const bool constant_point = config.constant_points.count(used_point_ids[k]) > 0;
    for (const TrackElement& el : point.track) {
      auto it = pose_index.find(el.image_id);
      if (it == pose_index.end()) continue;  // unregistered
      const PoseEntry& e = poses[it->second];
      CameraEntry& c = cameras[camera_index.at(e.image->camera_id)];
      // A residual of constant blocks only would change nothing: leave it out.
      if (constant_point && !e.variable && !c.refined) continue;
      problem.AddResidualBlock(
          costs.Create(c.camera->model_id, e.image->points2D[el.point2D_idx].xy), loss.get(),
          pose_data(e), xyz, camera_storage.data() + c.offset);
      summary.num_residuals += 2;
    }
  }
  size_t num_variable_points = 0;
  for (size_t k = 0; k < points.size(); ++k) {
    double* xyz = point_storage.data() + 3 * k;
    if (!problem.HasParameterBlock(xyz)) continue;
    ++summary.num_points;
    if (config.constant_points.count(used_point_ids[k])) {
      problem.SetParameterBlockConstant(xyz);
    } else {
      ++num_variable_points;
    }
  }

  // --- poses, gauge, intrinsics ----------------------------------------------------------------
  for (const PoseEntry& e : poses) {
    if (!problem.HasParameterBlock(pose_data(e))) continue;
    if (e.variable) {
      ++summary.num_variable_images;
      problem.SetManifold(
          pose_data(e),
          new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>);
    } else {
      ++summary.num_constant_images;
      problem.SetParameterBlockConstant(pose_data(e));
    }
  }
  // Scale gauge: a residual on the distance between two camera centres.
  if (config.scale_fixed_image != kInvalidImageId &&
      config.scale_reference_image != kInvalidImageId &&
      config.scale_fixed_image != config.scale_reference_image &&
      pose_index.count(config.scale_fixed_image) && rec->HasImage(config.scale_reference_image) &&
      rec->GetImage(config.scale_reference_image).registered) {
    const PoseEntry& e = poses[pose_index.at(config.scale_fixed_image)];
    const Eigen::Vector3d ref = rec->GetImage(config.scale_reference_image).ProjectionCenter();
    const double d0 = (e.image->ProjectionCenter() - ref).norm();
    if (e.variable && d0 > 0 && problem.HasParameterBlock(pose_data(e))) {
      // Its weight only has to make the scale direction well-conditioned (the reprojection costs
      // do not depend on it); about the size of the reprojection curvature of a pose.
      const double weight = 10.0 * std::sqrt(std::max<double>(1.0, summary.num_residuals));
      gauge_cost.reset(
          new ceres::AutoDiffCostFunction<internal::ScaleGaugeCost, 1, internal::kPoseSize>(
              new internal::ScaleGaugeCost(ref, d0, weight)));
      problem.AddResidualBlock(gauge_cost.get(), nullptr, pose_data(e));
    }
  }
  for (const CameraEntry& c : cameras) {
    double* params = camera_storage.data() + c.offset;
    if (!problem.HasParameterBlock(params)) continue;
    const std::vector<int> constant = ConstantIntrinsics(*c.camera, options);
    const int n = static_cast<int>(c.camera->params.size());
    if (!c.sees_variable || static_cast<int>(constant.size()) == n) {
      problem.SetParameterBlockConstant(params);
    } else if (!constant.empty()) {
      problem.SetManifold(params, new ceres::SubsetManifold(n, constant));
    }
  }

  if (summary.num_residuals == 0 || summary.num_variable_images + summary.num_points == 0) {
    summary.success = true;
    summary.message = "nothing to adjust";
    summary.seconds = timer.ElapsedSeconds();
    return summary;
  }

  // --- solve ------------------------------------------------------------------------------------
  ceres::Solver::Options solver_options;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.max_num_iterations = options.max_num_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  // Ceres' threads pay off only for large problems here: on 2 cores a BA of 150k residuals took
  // 79 ms per iteration on 2 threads against 68 ms on one (bench_sfm), and the orbit's whole
  // sparse stage 1.75 against 1.56 s of BA. Below options.min_residuals_per_thread residuals per
  // extra thread, fewer threads.
  {
    const int threads = ResolveNumThreads(options.num_threads);
    const int64_t residuals = problem.NumResiduals();
    const int64_t useful = 1 + residuals / std::max<int64_t>(1, options.min_residuals_per_thread);
    solver_options.num_threads = static_cast<int>(std::min<int64_t>(threads, useful));
  }
  const BALinearSolver solver = ChooseLinearSolver(options, summary.num_variable_images);
  switch (solver) {
    case BALinearSolver::kAuto:
    case BALinearSolver::kDenseSchur:
      solver_options.linear_solver_type = ceres::DENSE_SCHUR;
      break;
    case BALinearSolver::kSparseSchur:
      solver_options.linear_solver_type = ceres::SPARSE_SCHUR;
      break;
    case BALinearSolver::kIterativeSchur:
      solver_options.linear_solver_type = ceres::ITERATIVE_SCHUR;
      solver_options.preconditioner_type = ceres::SCHUR_JACOBI;
      break;
  }
  if (num_variable_points == 0) {
    // Poses (and intrinsics) only: a small dense problem without a Schur structure.
    solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  } else {
    // Points first in the elimination order (the Schur complement is over the cameras).
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (size_t k = 0; k < points.size(); ++k) {
      double* xyz = point_storage.data() + 3 * k;
      if (problem.HasParameterBlock(xyz)) ordering->AddElementToGroup(xyz, 0);
    }
    for (const PoseEntry& e : poses) {
      if (problem.HasParameterBlock(pose_data(e))) ordering->AddElementToGroup(pose_data(e), 1);
    }
    for (const CameraEntry& c : cameras) {
      double* params = camera_storage.data() + c.offset;
      if (problem.HasParameterBlock(params)) ordering->AddElementToGroup(params, 1);
    }
    solver_options.linear_solver_ordering = ordering;
  }

  summary.seconds_setup = timer.ElapsedSeconds();
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);
  summary.seconds_preprocess = ceres_summary.preprocessor_time_in_seconds;
  summary.seconds_evaluation = ceres_summary.residual_evaluation_time_in_seconds +
                               ceres_summary.jacobian_evaluation_time_in_seconds;
  summary.seconds_linear_solver = ceres_summary.linear_solver_time_in_seconds;

  summary.linear_solver = ceres::LinearSolverTypeToString(solver_options.linear_solver_type);
  summary.num_iterations = static_cast<int>(ceres_summary.iterations.size()) - 1;
  if (summary.num_iterations < 0) summary.num_iterations = 0;
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.message = ceres_summary.message;
  // The model is only written when the solve is usable and finite: a failed adjustment leaves it
  // exactly as it was.
  const bool finite = AllFinite(camera_storage.data(), static_cast<int>(camera_storage.size())) &&
                      AllFinite(point_storage.data(), static_cast<int>(point_storage.size()));
  summary.success =
      ceres_summary.IsSolutionUsable() && finite && std::isfinite(ceres_summary.final_cost);
  if (!summary.success) {
    if (!finite) summary.message = "non-finite parameters after the solve; model unchanged";
    LogWarning("bundle adjustment failed ({}); model unchanged", summary.message);
  } else {
    for (const PoseEntry& e : poses) {
      if (!e.variable) continue;
      const double* p = pose_data(e);
      e.image->cam_from_world.rotation = Eigen::Quaterniond(p[3], p[0], p[1], p[2]).normalized();
      e.image->cam_from_world.translation = Eigen::Vector3d(p[4], p[5], p[6]);
    }
    for (const CameraEntry& c : cameras) {
      std::copy(camera_storage.begin() + c.offset,
                camera_storage.begin() + c.offset + c.camera->params.size(),
                c.camera->params.begin());
    }
    for (size_t k = 0; k < points.size(); ++k) {
      points[k]->xyz =
          Eigen::Vector3d(point_storage[3 * k], point_storage[3 * k + 1], point_storage[3 * k + 2]);
    }
  }
  summary.seconds = timer.ElapsedSeconds();
  LogDebug("{}", summary.Brief());
  return summary;
}

BundleAdjustmentSummary RunFinalBundleAdjustment(const BundleAdjustmentOptions& options,
                                                 const BundleAdjustmentConfig& config,
                                                 int min_track_length, Reconstruction* rec) {
  if (min_track_length <= 2) return RunBundleAdjustment(options, config, rec);
  // The points the plain adjustment would take, split by track length.
  std::set<point3D_t> candidates = config.points;
  if (candidates.empty()) {
    for (image_t id : config.images) {
      for (const Point2D& p : rec->GetImage(id).points2D) {
        if (p.HasPoint3D()) candidates.insert(p.point3D_id);
      }
    }
  }
  std::set<point3D_t> long_points, short_points;
  for (point3D_t id : candidates) {
    const bool is_long = rec->GetPoint3D(id).track.size() >= static_cast<size_t>(min_track_length);
    (is_long ? long_points : short_points).insert(id);
  }
  bool enough = long_points.size() >= 100;
  for (image_t id : config.images) {
    if (!enough) break;
    if (config.constant_poses.count(id)) continue;
    size_t n = 0;
    for (const Point2D& p : rec->GetImage(id).points2D)
      n += p.HasPoint3D() && long_points.count(p.point3D_id);
    enough = n >= 10;
  }
  if (!enough || short_points.empty()) return RunBundleAdjustment(options, config, rec);
  BundleAdjustmentConfig poses = config;
  poses.points = long_points;
  for (point3D_t id : config.constant_points) {
    if (!long_points.count(id)) poses.constant_points.erase(id);
  }
  BundleAdjustmentSummary summary = RunBundleAdjustment(options, poses, rec);
  BundleAdjustmentConfig points = config;
  points.points = short_points;
  points.constant_poses = config.images;
  points.scale_fixed_image = kInvalidImageId;
  points.scale_reference_image = kInvalidImageId;
  BundleAdjustmentOptions points_only = options;
  points_only.refine_focal_length = points_only.refine_principal_point = false;
  points_only.refine_extra_params = false;
  const BundleAdjustmentSummary s2 = RunBundleAdjustment(points_only, points, rec);
  summary.success = summary.success && s2.success;
  summary.seconds += s2.seconds;
  return summary;
}

}  // namespace mvr
