#include "mvr/sfm/loop_closure.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
#include "mvr/estimators/similarity.h"

namespace mvr {

void LoopClosureOptions::Check() const {
  MVR_CHECK_OPTION(min_num_duplicates >= 3, "loop.min_num_duplicates", "must be >= 3");
  MVR_CHECK_OPTION(min_num_inliers >= 3, "loop.min_num_inliers", "must be >= 3");
  MVR_CHECK_OPTION(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "loop.min_inlier_ratio",
                   "must be in [0, 1]");
  MVR_CHECK_OPTION(min_duplicate_ratio >= 0 && min_duplicate_ratio <= 1, "loop.min_duplicate_ratio",
                   "must be in [0, 1]");
  MVR_CHECK_OPTION(sim3_max_num_trials >= 1, "loop.sim3_max_num_trials", "must be >= 1");
  MVR_CHECK_OPTION(sim3_max_error > 0, "loop.sim3_max_error", "must be > 0");
  MVR_CHECK_OPTION(max_reproj_error > 0, "loop.max_reproj_error", "must be > 0");
  MVR_CHECK_OPTION(consistent_ratio > 0 && consistent_ratio <= 1, "loop.consistent_ratio",
                   "must be in (0, 1]");
  MVR_CHECK_OPTION(min_covisibility >= 1, "loop.min_covisibility", "must be >= 1");
  MVR_CHECK_OPTION(loop_edge_weight > 0, "loop.loop_edge_weight", "must be > 0");
  MVR_CHECK_OPTION(merge_max_error > 0, "loop.merge_max_error", "must be > 0");
  pose_graph.Check();
}

namespace {

Sim3d ToSim3(const Rigid3d& r) {
  return Sim3d(1.0, r.rotation, r.translation);
}

// A similarity cam_from_world as the rigid pose with the same projections.
Rigid3d ToRigid(const Sim3d& s) {
  return Rigid3d(s.rotation.normalized(), s.translation / s.scale);
}

double ReprojErrorWithPose(const Camera& camera, const Rigid3d& cam_from_world,
                           const Eigen::Vector2d& xy, const Eigen::Vector3d& X) {
  const Eigen::Vector3d p = cam_from_world * X;
  if (!(p.z() > 0)) return std::numeric_limits<double>::infinity();
  return (camera.ImgFromCam(p) - xy).norm();
}

}  // namespace

LoopClosureReport DetectAndCloseLoop(const CorrespondenceGraph& graph, image_t image_id,
                                     image_t gauge_image, const LoopClosureOptions& options,
                                     uint64_t random_seed, Triangulator* triangulator,
                                     Reconstruction* rec) {
  options.Check();
  Timer timer;
  LoopClosureReport report;
  report.image_id = image_id;
  const Image& image = rec->GetImage(image_id);
  if (!image.registered) {
    report.reason = "image not registered";
    return report;
  }
  const Camera& camera = rec->GetCamera(image.camera_id);
  const FeatureTracks& tracks = graph.tracks();

  // --- duplicates: (this image's point, an older point of the same track) --------------------
  struct Dup {
    point3D_t mine, other;
    point2D_t idx;  // the keypoint of image_id observing `mine`
  };
  std::vector<Dup> dups;
  std::unordered_map<image_t, size_t> per_image;
  for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
    const point3D_t a = image.points2D[idx].point3D_id;
    if (a == kInvalidPoint3DId) continue;
    const track_t t = tracks.TrackOf(image_id, idx);
    if (t == kInvalidTrackId) continue;
    const size_t first = dups.size();
    for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
      if (el->image_id == image_id) continue;
      const Image& other = rec->GetImage(el->image_id);
      if (!other.registered) continue;
      const point3D_t b = other.points2D[el->point2D_idx].point3D_id;
      if (b == kInvalidPoint3DId || b == a) continue;
      ++per_image[el->image_id];
      bool known = false;
      for (size_t k = first; k < dups.size(); ++k) known |= dups[k].other == b;
      if (!known) dups.push_back({a, b, idx});
    }
  }
  report.num_duplicates = dups.size();
  if (dups.size() < static_cast<size_t>(options.min_num_duplicates) ||
      dups.size() < options.min_duplicate_ratio * image.NumPoints3D()) {
    report.reason = fmt::format("{} duplicated points", dups.size());
    report.seconds = timer.ElapsedSeconds();
    return report;
  }
  report.detected = true;
  size_t best_count = 0;
  for (const auto& [id, count] : per_image) {
    if (count > best_count || (count == best_count && id < report.loop_image_id)) {
      best_count = count;
      report.loop_image_id = id;
    }
  }

  std::vector<Eigen::Vector3d> mine, other;
  std::vector<double> depths;
  for (const Dup& d : dups) {
    mine.push_back(rec->GetPoint3D(d.mine).xyz);
    other.push_back(rec->GetPoint3D(d.other).xyz);
    depths.push_back((image.cam_from_world * mine.back()).z());
  }
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  const double median_depth = std::max(1e-12, std::abs(depths[depths.size() / 2]));

  // --- no drift: the older points already fit this image ----------------------------------------
  size_t consistent = 0;
  for (size_t k = 0; k < dups.size(); ++k) {
    consistent += ReprojErrorWithPose(camera, image.cam_from_world, image.points2D[dups[k].idx].xy,
                                      other[k]) <= options.max_reproj_error;
  }
  if (consistent >= options.consistent_ratio * dups.size()) {
    for (const Dup& d : dups) {
      report.num_merged +=
          triangulator->TryMerge(d.mine, d.other, options.max_reproj_error) != kInvalidPoint3DId;
    }
    report.closed = true;
    report.reason = "no drift: duplicates merged";
    report.seconds = timer.ElapsedSeconds();
    return report;
  }

  // --- geometric verification: Sim(3) older_from_current, then a 2-D check ----------------------
  RansacOptions ro;
  ro.max_error = options.sim3_max_error * median_depth;
  ro.random_seed = random_seed;
  ro.max_num_trials = options.sim3_max_num_trials;
  const RansacReport<Sim3d> sim = EstimateSim3Robust(mine, other, ro);
  report.num_sim3_inliers = sim.num_inliers;
  if (!sim.success || sim.num_inliers < static_cast<size_t>(options.min_num_inliers) ||
      sim.num_inliers < options.min_inlier_ratio * dups.size()) {
    report.reason = fmt::format("Sim(3) with {} inliers of {}", sim.num_inliers, dups.size());
    report.seconds = timer.ElapsedSeconds();
    return report;
  }
  const Sim3d older_from_current = sim.model;
  report.correction_rotation_deg = RotationAngleDeg(older_from_current.rotation);
  report.correction_scale = older_from_current.scale;
  const Eigen::Vector3d center = image.ProjectionCenter();
  report.correction_translation = (older_from_current * center - center).norm() / median_depth;

  const Sim3d corrected_sim = ToSim3(image.cam_from_world) * older_from_current.Inverse();
  const Rigid3d corrected = ToRigid(corrected_sim);
  for (size_t k = 0; k < dups.size(); ++k) {
    report.num_reproj_inliers +=
        ReprojErrorWithPose(camera, corrected, image.points2D[dups[k].idx].xy, other[k]) <=
        options.max_reproj_error;
  }
  if (report.num_reproj_inliers < static_cast<size_t>(options.min_num_inliers)) {
    report.reason =
        fmt::format("{} older points reproject after the correction", report.num_reproj_inliers);
    report.seconds = timer.ElapsedSeconds();
    return report;
  }

  // --- 1. correct the current end: the image and its covisible images take the similarity ----
  auto covisibility_of = [&]() {
    std::unordered_map<uint64_t, int> covisibility;
    std::vector<image_t> observers;
    for (const auto& [pid, point] : rec->Points3D()) {
      observers.clear();
      for (const TrackElement& el : point.track) {
        if (rec->GetImage(el.image_id).registered) observers.push_back(el.image_id);
      }
      for (size_t a = 0; a < observers.size(); ++a) {
        for (size_t b = a + 1; b < observers.size(); ++b) {
          const ImagePair p = ImagePair::Ordered(observers[a], observers[b]);
          ++covisibility[(static_cast<uint64_t>(p.image_id1) << 32) | p.image_id2];
        }
      }
    }
    return covisibility;
  };
  auto key_of = [](image_t a, image_t b) {
    const ImagePair p = ImagePair::Ordered(a, b);
    return (static_cast<uint64_t>(p.image_id1) << 32) | p.image_id2;
  };
  // The older end: the images observing the older duplicates.
  std::set<image_t> older_end;
  for (size_t k = 0; k < dups.size(); ++k) {
    if (!sim.inlier_mask[k]) continue;
    for (const TrackElement& el : rec->GetPoint3D(dups[k].other).track)
      older_end.insert(el.image_id);
  }
  older_end.erase(image_id);
  const std::unordered_map<uint64_t, int> covisibility = covisibility_of();
  std::set<image_t> current_end = {image_id};
  for (const image_t id : rec->RegImageIds()) {
    if (id == image_id || older_end.count(id)) continue;
    const auto it = covisibility.find(key_of(id, image_id));
    if (it != covisibility.end() && it->second >= options.min_covisibility) current_end.insert(id);
  }
  std::map<image_t, Sim3d> original;
  for (const image_t id : rec->RegImageIds())
    original[id] = ToSim3(rec->GetImage(id).cam_from_world);
  std::map<image_t, Sim3d> corrected_poses = original;
  const Sim3d current_from_older = older_from_current.Inverse();
  for (image_t id : current_end) corrected_poses[id] = original[id] * current_from_older;
  // Points move with their reference image (their first registered observer).
  auto reference_of = [&](const Point3D& point) {
    for (const TrackElement& el : point.track) {
      if (original.count(el.image_id)) return el.image_id;
    }
    return kInvalidImageId;
  };
  std::vector<point3D_t> point_ids;
  point_ids.reserve(rec->NumPoints3D());
  for (const auto& [pid, point] : rec->Points3D()) point_ids.push_back(pid);
  for (point3D_t pid : point_ids) {
    Point3D& point = rec->GetPoint3D(pid);
    if (current_end.count(reference_of(point))) point.xyz = older_from_current * point.xyz;
  }
  for (image_t id : current_end) rec->GetImage(id).cam_from_world = ToRigid(corrected_poses[id]);

  // --- 2. merge the duplicates, which now nearly coincide ---------------------------------------
  for (size_t k = 0; k < dups.size(); ++k) {
    if (!sim.inlier_mask[k]) continue;
    report.num_merged += triangulator->TryMerge(dups[k].mine, dups[k].other,
                                                options.merge_max_error) != kInvalidPoint3DId;
  }

  // --- 3. Sim(3) pose graph: spread the correction over the images between the two ends --------
  // Edges between covisible images, measured by the model before the correction (the chain as it
  // was), except the loop edges between the corrected end and the older end (measured after it).
  const std::unordered_map<uint64_t, int> loop_covisibility = covisibility_of();
  std::vector<PoseGraphEdge> edges;
  for (const auto& [key, count] : loop_covisibility) {
    if (count < options.min_covisibility) continue;
    const image_t a = static_cast<image_t>(key >> 32), b = static_cast<image_t>(key & 0xffffffffu);
    const bool loop_edge = (current_end.count(a) && older_end.count(b)) ||
                           (current_end.count(b) && older_end.count(a));
    const bool cross = current_end.count(a) != current_end.count(b);
    PoseGraphEdge e;
    e.image_id_a = a;
    e.image_id_b = b;
    if (loop_edge) {
      e.a_from_b = corrected_poses.at(a) * corrected_poses.at(b).Inverse();
      e.weight = options.loop_edge_weight;
    } else if (cross || !covisibility.count(key)) {
      e.a_from_b = original.at(a) * original.at(b).Inverse();
    } else {
      e.a_from_b = corrected_poses.at(a) * corrected_poses.at(b).Inverse();
    }
    edges.push_back(e);
  }
  std::sort(edges.begin(), edges.end(), [](const PoseGraphEdge& x, const PoseGraphEdge& y) {
    return x.image_id_a != y.image_id_a ? x.image_id_a < y.image_id_a : x.image_id_b < y.image_id_b;
  });
  std::set<image_t> fixed;
  fixed.insert(original.count(gauge_image) && !current_end.count(gauge_image)
                   ? gauge_image
                   : report.loop_image_id);
  std::map<image_t, Sim3d> optimized = corrected_poses;
  report.pose_graph = OptimizeSim3PoseGraph(edges, fixed, options.pose_graph, &optimized);
  if (!report.pose_graph.success) {
    // The correction of the current end and the merges stand; the global BA that follows
    // spreads the rest.
    LogWarning("loop closing: pose graph failed ({}); keeping the local correction",
               report.pose_graph.message);
    optimized = corrected_poses;
  }

  // --- 4. apply: points with their reference image, then the poses -------------------------------
  point_ids.clear();
  for (const auto& [pid, point] : rec->Points3D()) point_ids.push_back(pid);
  for (point3D_t pid : point_ids) {
    Point3D& point = rec->GetPoint3D(pid);
    const image_t ref = reference_of(point);
    if (ref == kInvalidImageId) continue;
    point.xyz = optimized.at(ref).Inverse() * (corrected_poses.at(ref) * point.xyz);
  }
  for (const auto& [id, pose] : optimized) rec->GetImage(id).cam_from_world = ToRigid(pose);
  // Duplicates the first pass could not merge may fit now.
  for (size_t k = 0; k < dups.size(); ++k) {
    if (!sim.inlier_mask[k]) continue;
    report.num_merged += triangulator->TryMerge(dups[k].mine, dups[k].other,
                                                options.merge_max_error) != kInvalidPoint3DId;
  }
  report.closed = report.corrected = true;
  report.seconds = timer.ElapsedSeconds();
  LogInfo(
      "loop closed: image {} with image {} ({} duplicates, {} Sim(3) inliers, correction "
      "{:.3f} deg, scale {:.4f}, {:.3f} x depth; {} points merged)",
      image.name, rec->GetImage(report.loop_image_id).name, dups.size(), sim.num_inliers,
      report.correction_rotation_deg, report.correction_scale, report.correction_translation,
      report.num_merged);
  return report;
}

}  // namespace mvr
