#include "truth_scoring.h"

#include "mvr/core/logging.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/eval/sfm_metrics.h"

namespace mvr::internal {

MappingGroundTruthScores ScoreSparseModel(const Reconstruction& gt, const Reconstruction& model) {
  ModelComparisonOptions co;
  co.auc_thresholds_deg = {3.0};
  const ModelComparison c = CompareModels(gt, model, co);
  MappingGroundTruthScores g;
  g.available = true;
  g.num_gt_images = c.num_gt_images;
  g.num_registered = c.num_registered;
  g.rotation_error_deg_median = c.rotation_error_deg.median;
  g.center_error_rel_median = c.center_error_rel.median;
  g.auc_3deg = c.auc.empty() ? 0.0 : c.auc[0];
  const TrajectoryDrift d = ComputeTrajectoryDrift(gt, model);
  if (d.valid) {
    g.final_drift_rel = d.final_center_error_rel;
    g.final_drift_rotation_deg = d.final_rotation_error_deg;
  }
  LogInfo(
      "against ground truth: {} of {} images, median rotation error {:.4f} deg, median "
      "centre error {:.4f}% of the extent; {}",
      g.num_registered, g.num_gt_images, g.rotation_error_deg_median,
      100 * g.center_error_rel_median, FormatTrajectoryDrift(d));
  return g;
}

bool ScoreHull(const PlyData& hull, const TruthMesh& truth, const MeshComparisonOptions& options,
               MeshComparison* comparison, std::string* warning) {
  if (hull.faces.empty() || truth.mesh.faces.empty()) {
    *warning = hull.faces.empty() ? "the hull is empty: not evaluated"
                                  : truth.source + " has no faces: not evaluated";
    LogWarning("hull: {}", *warning);
    return false;
  }
  *comparison = CompareMeshes(hull, truth.mesh, options);
  return true;
}

bool TruthMeshInModelFrame(const Reconstruction& gt, const Reconstruction& model, PlyData mesh,
                           PlyData* in_model_frame) {
  const ModelComparison c = CompareModels(gt, model);
  if (!c.aligned) return false;
  const Sim3d model_from_gt = c.gt_from_est.Inverse();
  for (Eigen::Vector3f& v : mesh.vertices) v = (model_from_gt * v.cast<double>()).cast<float>();
  mesh.normals.clear();
  *in_model_frame = std::move(mesh);
  return true;
}

}  // namespace mvr::internal
