#include "mvr/stereo/stereo_pipeline.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/stereo/stereo_output.h"

namespace mvr {

void StereoPairOptions::Check() const {
  match.Check();
  MVR_CHECK_OPTION(point_stride >= 1, "point_stride", "must be >= 1");
}

void StereoWorkspaceOptions::Check() const {
  match.Check();
  range.Check();
  rectification.Check();
  fusion.Check();
  MVR_CHECK_OPTION(max_pairs >= 0, "max_pairs", "must be >= 0");
  MVR_CHECK_OPTION(min_shared_points >= 1, "min_shared_points", "must be >= 1");
  MVR_CHECK_OPTION(
      min_triangulation_angle_deg >= 0 && max_triangulation_angle_deg > min_triangulation_angle_deg,
      "max_triangulation_angle_deg", "must exceed min_triangulation_angle_deg");
  MVR_CHECK_OPTION(max_view_angle_deg > 0 && max_view_angle_deg < 90, "max_view_angle_deg",
                   "must be in (0, 90)");
  MVR_CHECK_OPTION(point_stride >= 1, "point_stride", "must be >= 1");
}

namespace {

// Depth and points of a disparity map, when the calibration is known.
void AddDepthProducts(const StereoPairOptions& options, StereoPairSummary* summary,
                      StereoPairProducts* p) {
  summary->calibration = options.calibration;
  summary->has_depth = options.calibration.Valid();
  p->calibration = options.calibration;
  if (!summary->has_depth) return;
  p->depth = DepthFromDisparity(p->disparity, options.calibration);
  if (options.write_point_cloud) {
    p->points = PointCloudFromDepth(p->depth, p->colour, options.calibration, p->left_from_world,
                                    options.point_stride);
    summary->num_points = p->points.vertices.size();
    p->has_points = true;
  }
}

// Points of the model observed by both images.
std::vector<Eigen::Vector3d> SharedPoints(const Reconstruction& rec, image_t a, image_t b) {
  std::vector<Eigen::Vector3d> points;
  for (const Point2D& p : rec.GetImage(a).points2D) {
    if (!p.HasPoint3D() || !rec.HasPoint3D(p.point3D_id)) continue;
    const Point3D& pt = rec.GetPoint3D(p.point3D_id);
    for (const TrackElement& e : pt.track) {
      if (e.image_id == b) {
        points.push_back(pt.xyz);
        break;
      }
    }
  }
  return points;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace

std::vector<StereoPairChoice> SelectStereoPairs(const Reconstruction& rec,
                                                const StereoWorkspaceOptions& o) {
  std::map<std::pair<image_t, image_t>, double> chosen;
  for (image_t i : rec.RegImageIds()) {
    const Image& im = rec.GetImage(i);
    std::map<image_t, std::vector<point3D_t>> shared;
    for (const Point2D& p : im.points2D) {
      if (!p.HasPoint3D() || !rec.HasPoint3D(p.point3D_id)) continue;
      for (const TrackElement& e : rec.GetPoint3D(p.point3D_id).track) {
        if (e.image_id != i && rec.HasImage(e.image_id) && rec.GetImage(e.image_id).registered) {
          shared[e.image_id].push_back(p.point3D_id);
        }
      }
    }
    double best_score = 0;
    image_t best = kInvalidImageId;
    const Eigen::Vector3d ci = im.ProjectionCenter();
    for (auto& [j, ids] : shared) {
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      if (static_cast<int>(ids.size()) < o.min_shared_points) continue;
      const Image& jm = rec.GetImage(j);
      if (AngleDeg(im.ViewingDirection(), jm.ViewingDirection()) > o.max_view_angle_deg) continue;
      const Eigen::Vector3d cj = jm.ProjectionCenter();
      std::vector<double> angles;
      for (point3D_t id : ids) {
        const Eigen::Vector3d& x = rec.GetPoint3D(id).xyz;
        angles.push_back(AngleDeg(x - ci, x - cj));
      }
      std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
      const double angle = angles[angles.size() / 2];
      if (angle < o.min_triangulation_angle_deg || angle > o.max_triangulation_angle_deg) continue;
      const double score = static_cast<double>(ids.size());
      if (score > best_score) {
        best_score = score;
        best = j;
      }
    }
    if (best == kInvalidImageId) continue;
    const auto key = std::make_pair(std::min(i, best), std::max(i, best));
    chosen[key] = std::max(chosen[key], best_score);
  }
  std::vector<StereoPairChoice> pairs;
  for (const auto& [key, score] : chosen) pairs.push_back({key.first, key.second, score});
  std::stable_sort(
      pairs.begin(), pairs.end(),
      [](const StereoPairChoice& x, const StereoPairChoice& y) { return x.score > y.score; });
  if (o.max_pairs > 0 && static_cast<int>(pairs.size()) > o.max_pairs) pairs.resize(o.max_pairs);
  return pairs;
}

StereoPairProducts ComputeStereoPair(const BitmapU8& left, const BitmapU8& right,
                                     const StereoPairOptions& options_in,
                                     StereoPairSummary* summary) {
  options_in.Check();
  if (left.width != right.width || left.height != right.height) {
    throw InputError(summary->right_path, 0, "size",
                     std::to_string(right.width) + "x" + std::to_string(right.height) +
                         " differs from the left image " + summary->left_path + " (" +
                         std::to_string(left.width) + "x" + std::to_string(left.height) +
                         "): the pair must be rectified to one size");
  }
  summary->width = left.width;
  summary->height = left.height;
  StereoPairOptions options = options_in;
  if (options.calibration.Valid()) {
    if (!std::isfinite(options.calibration.cx)) options.calibration.cx = 0.5 * left.width;
    if (!std::isfinite(options.calibration.cy)) options.calibration.cy = 0.5 * left.height;
  }
  StereoMatcher matcher(options.match);
  StereoPairProducts p;
  p.disparity = matcher.Compute(left, right, &summary->stats);
  p.colour = left;
  AddDepthProducts(options, summary, &p);
  return p;
}

StereoPairProducts ComputeModelStereoPair(const Reconstruction& rec, const std::string& left_name,
                                          const std::string& right_name, BitmapU8 left,
                                          BitmapU8 right, bool given_rectified, double baseline,
                                          const StereoWorkspaceOptions& options,
                                          StereoMatcher* matcher, StereoPairSummary* s) {
  StereoPairOptions po;
  po.match = options.match;
  po.point_stride = options.point_stride;
  StereoPairProducts p;
  const Image* li = rec.FindImageWithName(left_name);
  const Image* ri = rec.FindImageWithName(right_name);
  const bool posed = li && ri && li->registered && ri->registered;
  Camera lc, rc;
  Rigid3d lp, rp;
  if (given_rectified) {
    if (left.width != right.width || left.height != right.height) {
      throw InputError(s->right_path, 0, "size",
                       "differs from the left image " + s->left_path + " in size");
    }
    if (posed) {
      lc = rec.GetCamera(li->camera_id);
      rc = rec.GetCamera(ri->camera_id);
      lp = li->cam_from_world;
      rp = ri->cam_from_world;
      po.calibration = CalibrationOfRectifiedPair(lc, lp, rc, rp, baseline);
      p.left_from_world = lp;
    }
  } else {
    const RectifiedStereoPair rect = RectifyStereoPair(
        rec.GetCamera(li->camera_id), li->cam_from_world, left, rec.GetCamera(ri->camera_id),
        ri->cam_from_world, right, options.rectification);
    if (!rect.success) throw Error("cannot rectify " + s->name + ": " + rect.message);
    s->rectified = true;
    left = rect.left;
    right = rect.right;
    lc = rect.left_camera;
    rc = rect.right_camera;
    lp = rect.left_from_world;
    rp = rect.right_from_world;
    po.calibration = rect.calibration;
    p.left_from_world = rect.left_from_world;
    p.left_rectified = rect.left;
    p.right_rectified = rect.right;
    if (rect.swapped) LogDebug("stereo: {}: the second image is the left view", s->name);
  }
  int min_d = options.match.min_disparity, num_d = options.match.num_disparities;
  if (posed && options.range_from_scene) {
    const std::vector<Eigen::Vector3d> points = SharedPoints(rec, li->image_id, ri->image_id);
    const DisparityRange range = DisparityRangeFromPoints(points, lc, lp, rc, rp, options.range);
    s->range_points = range.num_points;
    if (range.valid) {
      min_d = range.min_disparity;
      num_d = std::min(range.num_disparities, 4096);
      s->range_from_scene = true;
    }
  }
  s->width = left.width;
  s->height = left.height;
  matcher->SetDisparityRange(min_d, num_d);
  p.disparity = matcher->Compute(left, right, &s->stats);
  p.colour = std::move(left);
  AddDepthProducts(po, s, &p);
  return p;
}

}  // namespace mvr
