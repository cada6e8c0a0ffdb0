#include "mvr/eval/sfm_metrics.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>

#include "mvr/core/error.h"

namespace mvr {

void TrajectoryDriftOptions::Check() const {
  MVR_CHECK_OPTION(num_anchor_images >= 2, "num_anchor_images", "must be >= 2");
}

TrajectoryDrift ComputeTrajectoryDrift(const Reconstruction& gt, const Reconstruction& est,
                                       const TrajectoryDriftOptions& options) {
  options.Check();
  TrajectoryDrift d;
  std::vector<std::pair<const Image*, const Image*>> common;
  for (const auto& [id, g] : gt.Images()) {
    if (!g.registered) continue;
    const Image* e = est.FindImageWithName(g.name);
    if (e && e->registered) common.emplace_back(&g, e);
  }
  std::sort(common.begin(), common.end(),
            [](const auto& a, const auto& b) { return a.first->name < b.first->name; });
  d.num_common = common.size();
  const size_t k = static_cast<size_t>(options.num_anchor_images);
  if (common.size() <= k) return d;

  // Ground-truth path length over all gt images in order.
  std::vector<const Image*> gt_images;
  for (const auto& [id, g] : gt.Images()) {
    if (g.registered) gt_images.push_back(&g);
  }
  std::sort(gt_images.begin(), gt_images.end(),
            [](const Image* a, const Image* b) { return a->name < b->name; });
  for (size_t i = 1; i < gt_images.size(); ++i) {
    d.path_length +=
        (gt_images[i]->ProjectionCenter() - gt_images[i - 1]->ProjectionCenter()).norm();
  }

  // Alignment on the anchors.
  Eigen::Vector3d mg = Eigen::Vector3d::Zero(), me = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < k; ++i) {
    mg += common[i].first->ProjectionCenter();
    me += common[i].second->ProjectionCenter();
  }
  mg /= k;
  me /= k;
  double sg = 0, se = 0;
  for (size_t i = 0; i < k; ++i) {
    sg += (common[i].first->ProjectionCenter() - mg).squaredNorm();
    se += (common[i].second->ProjectionCenter() - me).squaredNorm();
  }
  if (!(se > 0) || !(sg > 0)) return d;
  const double scale = std::sqrt(sg / se);
  // gt_world_from_est_world rotation of each anchor: R_gt^T R_est; averaged as quaternions.
  Eigen::Vector4d acc = Eigen::Vector4d::Zero();
  Eigen::Quaterniond first = Eigen::Quaterniond::Identity();
  for (size_t i = 0; i < k; ++i) {
    const Eigen::Quaterniond q = (common[i].first->cam_from_world.rotation.conjugate() *
                                  common[i].second->cam_from_world.rotation)
                                     .normalized();
    if (i == 0) first = q;
    const double sign = q.coeffs().dot(first.coeffs()) < 0 ? -1.0 : 1.0;
    acc += sign * q.coeffs();
  }
  Eigen::Quaterniond R;
  R.coeffs() = acc.normalized();
  d.gt_from_est = Sim3d(scale, R, mg - scale * (R * me));

  for (const auto& [g, e] : common) {
    const double err = (d.gt_from_est * e->ProjectionCenter() - g->ProjectionCenter()).norm();
    d.max_center_error_rel =
        std::max(d.max_center_error_rel, d.path_length > 0 ? err / d.path_length : 0.0);
  }
  const Image* g = common.back().first;
  const Image* e = common.back().second;
  d.last_image = g->name;
  d.final_center_error = (d.gt_from_est * e->ProjectionCenter() - g->ProjectionCenter()).norm();
  d.final_center_error_rel = d.path_length > 0 ? d.final_center_error / d.path_length : 0.0;
  const Rigid3d cam_from_gt = d.gt_from_est.TransformCamFromWorld(e->cam_from_world);
  d.final_rotation_error_deg =
      RotationDistanceDeg(g->cam_from_world.rotation, cam_from_gt.rotation);
  d.valid = true;
  return d;
}

std::string FormatTrajectoryDrift(const TrajectoryDrift& d) {
  if (!d.valid) return fmt::format("drift: not measurable ({} common images)", d.num_common);
  return fmt::format(
      "drift of {} after aligning on the first images: centre {:.4g} ({:.3f}% of the {:.4g} path), "
      "rotation {:.3f} deg; largest centre error {:.3f}% of the path",
      d.last_image, d.final_center_error, 100 * d.final_center_error_rel, d.path_length,
      d.final_rotation_error_deg, 100 * d.max_center_error_rel);
}

}  // namespace mvr
