#include "mvr/sfm/bundle_adjustment.h"

#include <ceres/ceres.h>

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
  static ceres::Context* context = ceres::Context::Create();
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

  // Poses are copied into 7-vectors (quaternion, translation): one parameter block per camera
  // keeps Ceres' Schur eliminator on its fixed-size code path.
  struct PoseEntry {
    Image* image = nullptr;
    bool variable = false;
    std::array<double, internal::kPoseSize> pose;
  };
  std::unordered_map<image_t, size_t> pose_index;
  std::vector<PoseEntry> poses;
  poses.reserve(rec->NumRegImages());
  std::unordered_map<camera_t, Camera*> used_cameras;
  std::unordered_map<camera_t, bool> camera_sees_variable;
  auto pose_of = [&](image_t id) -> PoseEntry& {
    auto it = pose_index.find(id);
    if (it != pose_index.end()) return poses[it->second];
    PoseEntry e;
    e.image = &rec->GetImage(id);
    e.variable = config.images.count(id) > 0 && config.constant_poses.count(id) == 0;
    const Rigid3d& T = e.image->cam_from_world;
    e.pose = {T.rotation.x(),    T.rotation.y(),    T.rotation.z(),   T.rotation.w(),
              T.translation.x(), T.translation.y(), T.translation.z()};
    pose_index.emplace(id, poses.size());
    poses.push_back(e);
    return poses.back();
  };
  // Poses must not move in memory once Ceres holds pointers to them: size the vector first.
  {
    std::vector<image_t> ids;
    for (point3D_t pid : point_ids) {
      if (!rec->HasPoint3D(pid)) continue;
      for (const TrackElement& el : rec->GetPoint3D(pid).track) ids.push_back(el.image_id);
    }
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    poses.reserve(ids.size());
    for (image_t id : ids) {
      if (rec->GetImage(id).registered) pose_of(id);
    }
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

  std::vector<Point3D*> points;
  points.reserve(point_ids.size());
  for (point3D_t pid : point_ids) {
    if (!rec->HasPoint3D(pid)) continue;
    Point3D& point = rec->GetPoint3D(pid);
    bool any = false;
    for (const TrackElement& el : point.track) {
      auto it = pose_index.find(el.image_id);
      if (it == pose_index.end()) continue;  // unregistered
      PoseEntry& e = poses[it->second];
      Camera*& camera = used_cameras[e.image->camera_id];
      if (!camera) camera = &rec->GetCamera(e.image->camera_id);
      camera_sees_variable[e.image->camera_id] |= e.variable;
      problem.AddResidualBlock(costs.Create(camera->model_id, e.image->points2D[el.point2D_idx].xy),
                               loss.get(), e.pose.data(), point.xyz.data(), camera->params.data());
      summary.num_residuals += 2;
      any = true;
    }
    if (!any) continue;
    points.push_back(&point);
    if (config.constant_points.count(pid)) problem.SetParameterBlockConstant(point.xyz.data());
  }
  summary.num_points = points.size();

  // --- poses, gauge, intrinsics ----------------------------------------------------------------
  for (PoseEntry& e : poses) {
    if (!problem.HasParameterBlock(e.pose.data())) continue;
    if (e.variable) {
      ++summary.num_variable_images;
      problem.SetManifold(
          e.pose.data(),
          new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>);
    } else {
      ++summary.num_constant_images;
      problem.SetParameterBlockConstant(e.pose.data());
    }
  }
  // Scale gauge: a residual on the distance between two camera centres.
  if (config.scale_fixed_image != kInvalidImageId &&
      config.scale_reference_image != kInvalidImageId &&
      config.scale_fixed_image != config.scale_reference_image &&
      pose_index.count(config.scale_fixed_image) && rec->HasImage(config.scale_reference_image) &&
      rec->GetImage(config.scale_reference_image).registered) {
    PoseEntry& e = poses[pose_index.at(config.scale_fixed_image)];
    const Eigen::Vector3d ref = rec->GetImage(config.scale_reference_image).ProjectionCenter();
    const double d0 = (e.image->ProjectionCenter() - ref).norm();
    if (e.variable && d0 > 0 && problem.HasParameterBlock(e.pose.data())) {
      // Its weight only has to make the scale direction well-conditioned (the reprojection costs
      // do not depend on it); about the size of the reprojection curvature of a pose.
      const double weight = 10.0 * std::sqrt(std::max<double>(1.0, summary.num_residuals));
      gauge_cost.reset(
          new ceres::AutoDiffCostFunction<internal::ScaleGaugeCost, 1, internal::kPoseSize>(
              new internal::ScaleGaugeCost(ref, d0, weight)));
      problem.AddResidualBlock(gauge_cost.get(), nullptr, e.pose.data());
    }
  }
  for (auto& [id, camera] : used_cameras) {
    const std::vector<int> constant = ConstantIntrinsics(*camera, options);
    const int n = static_cast<int>(camera->params.size());
    if (!camera_sees_variable[id] || static_cast<int>(constant.size()) == n) {
      problem.SetParameterBlockConstant(camera->params.data());
    } else if (!constant.empty()) {
      problem.SetManifold(camera->params.data(), new ceres::SubsetManifold(n, constant));
    }
  }
  if (summary.num_residuals == 0 || summary.num_variable_images + summary.num_points == 0) {
    summary.success = true;
    summary.message = "nothing to adjust";
    summary.seconds = timer.ElapsedSeconds();
    return summary;
  }

  // --- backup, so that a failed solve leaves the model as it was -------------------------------
  // (poses live in the entries and are only copied back on success).
  std::vector<std::pair<double*, std::vector<double>>> backup;
  auto save = [&](double* p, int n) { backup.emplace_back(p, std::vector<double>(p, p + n)); };
  for (Point3D* p : points) save(p->xyz.data(), 3);
  for (auto& [id, camera] : used_cameras) save(camera->params.data(), camera->params.size());

  // --- solve ------------------------------------------------------------------------------------
  ceres::Solver::Options solver_options;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.max_num_iterations = options.max_num_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.num_threads = ResolveNumThreads(options.num_threads);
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
  // Points first in the elimination order (the Schur complement is over the cameras).
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (Point3D* p : points) ordering->AddElementToGroup(p->xyz.data(), 0);
  for (PoseEntry& e : poses) {
    if (problem.HasParameterBlock(e.pose.data())) ordering->AddElementToGroup(e.pose.data(), 1);
  }
  for (auto& [id, camera] : used_cameras) ordering->AddElementToGroup(camera->params.data(), 1);
  solver_options.linear_solver_ordering = ordering;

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
  bool finite = true;
  for (const auto& [p, values] : backup) finite &= AllFinite(p, static_cast<int>(values.size()));
  for (const PoseEntry& e : poses) finite &= !e.variable || AllFinite(e.pose.data(), 7);
  summary.success =
      ceres_summary.IsSolutionUsable() && finite && std::isfinite(ceres_summary.final_cost);
  if (!summary.success) {
    for (const auto& [p, values] : backup) std::copy(values.begin(), values.end(), p);
    if (!finite) summary.message = "non-finite parameters after the solve; restored";
    LogWarning("bundle adjustment failed ({}); parameters restored", summary.message);
  } else {
    for (const PoseEntry& e : poses) {
      if (!e.variable) continue;
      const double* p = e.pose.data();
      e.image->cam_from_world.rotation = Eigen::Quaterniond(p[3], p[0], p[1], p[2]).normalized();
      e.image->cam_from_world.translation = Eigen::Vector3d(p[4], p[5], p[6]);
    }
  }
  summary.seconds = timer.ElapsedSeconds();
  LogDebug("{}", summary.Brief());
  return summary;
}

}  // namespace mvr
