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

}  // namespace mvr::internal
