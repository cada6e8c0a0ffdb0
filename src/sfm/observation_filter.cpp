#include "mvr/sfm/observation_filter.h"

#include <cmath>

#include "mvr/core/error.h"
#include "mvr/estimators/triangulation.h"

namespace mvr {

void ObservationFilterOptions::Check() const {
  MVR_CHECK_OPTION(max_reproj_error > 0, "filter.max_reproj_error", "must be > 0");
  MVR_CHECK_OPTION(min_tri_angle_deg >= 0 && min_tri_angle_deg < 90, "filter.min_tri_angle_deg",
                   "must be in [0, 90)");
}

double MaxTriangulationAngleDeg(const Reconstruction& rec, const Point3D& point,
                                double stop_at_deg) {
  std::vector<Eigen::Vector3d> centers;
  centers.reserve(point.track.size());
  for (const TrackElement& el : point.track) {
    const Image& image = rec.GetImage(el.image_id);
    if (image.registered) centers.push_back(image.ProjectionCenter());
  }
  double best = 0;
  for (size_t a = 0; a < centers.size(); ++a) {
    for (size_t b = a + 1; b < centers.size(); ++b) {
      best = std::max(best, TriangulationAngle(centers[a], centers[b], point.xyz) * 180.0 / M_PI);
      if (best >= stop_at_deg) return best;
    }
  }
  return best;
}

ObservationFilterReport FilterObservations(const ObservationFilterOptions& options,
                                           const std::vector<point3D_t>& point_ids,
                                           Reconstruction* rec) {
  options.Check();
  ObservationFilterReport report;
  std::vector<point3D_t> ids = point_ids;
  if (ids.empty()) {
    ids.reserve(rec->NumPoints3D());
    for (const auto& [id, point] : rec->Points3D()) ids.push_back(id);
  }
  const double max_sq = options.max_reproj_error * options.max_reproj_error;
  std::vector<TrackElement> bad;
  for (point3D_t id : ids) {
    if (!rec->HasPoint3D(id)) continue;
    const Point3D& point = rec->GetPoint3D(id);
    bad.clear();
    for (const TrackElement& el : point.track) {
      const Image& image = rec->GetImage(el.image_id);
      if (!image.registered) continue;
      const Eigen::Vector3d p = image.cam_from_world * point.xyz;
      bool ok = p.z() > std::numeric_limits<double>::epsilon();
      if (ok) {
        const Eigen::Vector2d r =
            rec->GetCamera(image.camera_id).ImgFromCam(p) - image.points2D[el.point2D_idx].xy;
        ok = r.squaredNorm() <= max_sq;  // NaN fails too
      }
      if (!ok) bad.push_back(el);
    }
    const size_t track_size = point.track.size();
    for (size_t k = 0; k < bad.size(); ++k) {
      const bool last = track_size - k <= 2;  // deleting this observation deletes the point
      rec->DeleteObservation(bad[k].image_id, bad[k].point2D_idx);
      ++report.num_observations_removed;
      if (last) {
        ++report.num_points_removed;
        break;
      }
    }
    if (!rec->HasPoint3D(id)) continue;
    if (MaxTriangulationAngleDeg(*rec, rec->GetPoint3D(id), options.min_tri_angle_deg) <
        options.min_tri_angle_deg) {
      rec->DeletePoint3D(id);
      ++report.num_points_removed;
    }
  }
  return report;
}

}  // namespace mvr
