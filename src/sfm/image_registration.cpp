#include "mvr/sfm/image_registration.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "mvr/core/error.h"

namespace mvr {

void RegistrationOptions::Check() const {
  MVR_CHECK_OPTION(max_error > 0, "registration.max_error", "must be > 0");
  MVR_CHECK_OPTION(min_num_inliers >= 6, "registration.min_num_inliers", "must be >= 6");
  MVR_CHECK_OPTION(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "registration.min_inlier_ratio",
                   "must be in [0, 1]");
  MVR_CHECK_OPTION(max_num_trials >= 1, "registration.max_num_trials", "must be >= 1");
  MVR_CHECK_OPTION(confidence > 0 && confidence < 1, "registration.confidence",
                   "must be in (0, 1)");
}

RegistrationReport RegisterImage(const CorrespondenceGraph& graph, image_t image_id,
                                 const RegistrationOptions& options, uint64_t random_seed,
                                 Reconstruction* rec) {
  options.Check();
  RegistrationReport report;
  Image& image = rec->GetImage(image_id);
  MVR_CHECK_MSG(!image.registered, "image " + image.name + " is already registered");
  const Camera& camera = rec->GetCamera(image.camera_id);
  const FeatureTracks& tracks = graph.tracks();

  // 2-D / 3-D correspondences: every distinct point of a keypoint's track (a track can hold more
  // than one point, e.g. both ends of a loop that is not closed yet: RANSAC picks the consistent
  // ones).
  std::vector<Eigen::Vector2d> points2D;
  std::vector<Eigen::Vector3d> points3D;
  std::vector<point2D_t> corr_idx;
  std::vector<point3D_t> corr_point;
  std::vector<point3D_t> seen;
  for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
    const track_t t = tracks.TrackOf(image_id, idx);
    if (t == kInvalidTrackId) continue;
    seen.clear();
    Eigen::Vector2d normalized;
    bool have_normalized = false;
    for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
      if (el->image_id == image_id) continue;
      const Image& other = rec->GetImage(el->image_id);
      if (!other.registered) continue;
      const point3D_t pid = other.points2D[el->point2D_idx].point3D_id;
      if (pid == kInvalidPoint3DId || std::find(seen.begin(), seen.end(), pid) != seen.end()) {
        continue;
      }
      seen.push_back(pid);
      if (!have_normalized) {
        normalized = camera.CamFromImg(image.points2D[idx].xy);
        have_normalized = true;
        if (!normalized.allFinite()) break;
      }
      points2D.push_back(normalized);
      points3D.push_back(rec->GetPoint3D(pid).xyz);
      corr_idx.push_back(idx);
      corr_point.push_back(pid);
    }
  }
  report.num_correspondences = points2D.size();
  if (points2D.size() < static_cast<size_t>(options.min_num_inliers)) {
    report.reason =
        fmt::format("{} 2D-3D correspondences, need {}", points2D.size(), options.min_num_inliers);
    return report;
  }

  RansacOptions ransac;
  ransac.max_error = camera.CamFromImgThreshold(options.max_error);
  ransac.confidence = options.confidence;
  ransac.max_num_trials = options.max_num_trials;
  ransac.min_inlier_ratio = std::max(0.01, std::min(1.0, options.min_inlier_ratio * 0.5));
  ransac.random_seed = random_seed;
  const RansacReport<Rigid3d> r = EstimateAbsolutePose(points2D, points3D, ransac, options.solver);
  report.num_trials = r.num_trials;
  report.num_inliers = r.num_inliers;
  if (!r.success || r.num_inliers < static_cast<size_t>(options.min_num_inliers) ||
      r.num_inliers < options.min_inlier_ratio * points2D.size()) {
    report.reason = fmt::format("{} inliers of {} correspondences", r.num_inliers, points2D.size());
    return report;
  }

  // Final robust polish on the inliers and their neighbourhood.
  Rigid3d pose = r.model;
  {
    std::vector<Eigen::Vector2d> x;
    std::vector<Eigen::Vector3d> X;
    std::vector<double> residuals;
    AbsolutePoseResiduals(points2D, points3D, pose, &residuals);
    const double window = 9.0 * ransac.max_error * ransac.max_error;
    for (size_t i = 0; i < points2D.size(); ++i) {
      if (residuals[i] <= window) {
        x.push_back(points2D[i]);
        X.push_back(points3D[i]);
      }
    }
    Rigid3d refined = pose;
    if (RefineAbsolutePose(x, X, &refined, 30, 0.5 * ransac.max_error) &&
        refined.rotation.coeffs().allFinite() && refined.translation.allFinite()) {
      pose = refined;
    }
  }
  if (!pose.rotation.coeffs().allFinite() || !pose.translation.allFinite()) {
    report.reason = "non-finite pose";
    return report;
  }

  // Inliers under the final pose; one point per keypoint (the best fitting).
  std::vector<double> residuals;
  AbsolutePoseResiduals(points2D, points3D, pose, &residuals);
  const double t2 = ransac.max_error * ransac.max_error;
  size_t num_inliers = 0;
  for (double e : residuals) num_inliers += e <= t2;
  if (num_inliers < static_cast<size_t>(options.min_num_inliers)) {
    report.reason = fmt::format("{} inliers after refinement", num_inliers);
    return report;
  }
  report.num_inliers = num_inliers;
  rec->RegisterImage(image_id, pose);
  report.cam_from_world = pose;
  for (size_t i = 0; i < points2D.size();) {
    // Correspondences of one keypoint are consecutive.
    size_t j = i;
    size_t best = SIZE_MAX;
    double best_err = t2;
    while (j < points2D.size() && corr_idx[j] == corr_idx[i]) {
      if (residuals[j] <= best_err) {
        best_err = residuals[j];
        best = j;
      }
      ++j;
    }
    if (best != SIZE_MAX && !image.points2D[corr_idx[best]].HasPoint3D()) {
      // The point has no observation in this image yet: its observations lie in one track, which
      // holds one keypoint of this image, the one at hand.
      rec->AddObservation(corr_point[best], {image_id, corr_idx[best]});
      ++report.num_observations_added;
    }
    i = j;
  }
  report.success = true;
  return report;
}

}  // namespace mvr
