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

// (this image's point, an older point of the same track)
struct Duplicate {
  point3D_t mine, other;
  point2D_t idx;  // the keypoint of the image observing `mine`
};

uint64_t PairKey(image_t a, image_t b) {
  const ImagePair p = ImagePair::Ordered(a, b);
  return (static_cast<uint64_t>(p.image_id1) << 32) | p.image_id2;
}

// Number of points two registered images share, by PairKey.
std::unordered_map<uint64_t, int> CovisibilityCounts(const Reconstruction& rec) {
  std::unordered_map<uint64_t, int> covisibility;
  std::vector<image_t> observers;
  for (const auto& [pid, point] : rec.Points3D()) {
    observers.clear();
    for (const TrackElement& el : point.track) {
      if (rec.GetImage(el.image_id).registered) observers.push_back(el.image_id);
    }
    for (size_t a = 0; a < observers.size(); ++a) {
      for (size_t b = a + 1; b < observers.size(); ++b) {
        ++covisibility[PairKey(observers[a], observers[b])];
      }
    }
  }
  return covisibility;
}

// Closes the loop the new image makes, if any, in the steps of DetectAndCloseLoop (see its
// header).
class LoopCloser {
 public:
  LoopCloser(const CorrespondenceGraph& graph, image_t image_id, image_t gauge_image,
             const LoopClosureOptions& options, uint64_t random_seed, Triangulator* triangulator,
             Reconstruction* rec)
      : graph_(graph),
        image_id_(image_id),
        gauge_image_(gauge_image),
        options_(options),
        random_seed_(random_seed),
        triangulator_(*triangulator),
        rec_(*rec),
        image_(rec->GetImage(image_id)),
        camera_(rec->GetCamera(image_.camera_id)) {
    report_.image_id = image_id;
  }

  LoopClosureReport Run() {
    if (!FindDuplicates()) return Finish();
    report_.detected = true;
    report_.loop_image_id = MostDuplicatedImage();
    CollectDuplicatePositions();
    if (MergeIfNoDrift()) return Finish();
    if (!VerifyLoop()) return Finish();
    CorrectCurrentEnd();
    report_.num_merged += MergeInlierDuplicates();
    OptimizePoseGraph();
    ApplyPoseGraph();
    // Duplicates the first pass could not merge may fit now.
    report_.num_merged += MergeInlierDuplicates();
    report_.closed = report_.corrected = true;
    LogInfo(
        "loop closed: image {} with image {} ({} duplicates, {} Sim(3) inliers, correction "
        "{:.3f} deg, scale {:.4f}, {:.3f} x depth; {} points merged)",
        image_.name, rec_.GetImage(report_.loop_image_id).name, dups_.size(), sim_.num_inliers,
        report_.correction_rotation_deg, report_.correction_scale, report_.correction_translation,
        report_.num_merged);
    return Finish();
  }

 private:
  LoopClosureReport Finish() {
    report_.seconds = timer_.ElapsedSeconds();
    return report_;
  }

  // The pairs (this image's point, an older point of the same track), and how many of them each
  // older image observes. False when there are too few for a loop.
  bool FindDuplicates() {
    const FeatureTracks& tracks = graph_.tracks();
    for (point2D_t idx = 0; idx < image_.points2D.size(); ++idx) {
      const point3D_t a = image_.points2D[idx].point3D_id;
      if (a == kInvalidPoint3DId) continue;
      const track_t t = tracks.TrackOf(image_id_, idx);
      if (t == kInvalidTrackId) continue;
      const size_t first = dups_.size();
      for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
        if (el->image_id == image_id_) continue;
        const Image& other = rec_.GetImage(el->image_id);
        if (!other.registered) continue;
        const point3D_t b = other.points2D[el->point2D_idx].point3D_id;
        if (b == kInvalidPoint3DId || b == a) continue;
        ++per_image_[el->image_id];
        bool known = false;
        for (size_t k = first; k < dups_.size(); ++k) known |= dups_[k].other == b;
        if (!known) dups_.push_back({a, b, idx});
      }
    }
    report_.num_duplicates = dups_.size();
    if (dups_.size() < static_cast<size_t>(options_.min_num_duplicates) ||
        dups_.size() < options_.min_duplicate_ratio * image_.NumPoints3D()) {
      report_.reason = fmt::format("{} duplicated points", dups_.size());
      return false;
    }
    return true;
  }

  // The older image with the most duplicates (the lowest id on a tie).
  image_t MostDuplicatedImage() const {
    image_t best = report_.loop_image_id;
    size_t best_count = 0;
    for (const auto& [id, count] : per_image_) {
      if (count > best_count || (count == best_count && id < best)) {
        best_count = count;
        best = id;
      }
    }
    return best;
  }

  void CollectDuplicatePositions() {
    std::vector<double> depths;
    for (const Duplicate& d : dups_) {
      mine_.push_back(rec_.GetPoint3D(d.mine).xyz);
      other_.push_back(rec_.GetPoint3D(d.other).xyz);
      depths.push_back((image_.cam_from_world * mine_.back()).z());
    }
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    median_depth_ = std::max(1e-12, std::abs(depths[depths.size() / 2]));
  }

  // Number of older duplicates that reproject into this image under cam_from_world.
  size_t CountReprojectingOlderPoints(const Rigid3d& cam_from_world) const {
    size_t n = 0;
    for (size_t k = 0; k < dups_.size(); ++k) {
      n += ReprojErrorWithPose(camera_, cam_from_world, image_.points2D[dups_[k].idx].xy,
                               other_[k]) <= options_.max_reproj_error;
    }
    return n;
  }

  // No drift: the older points already fit this image, so the duplicates only need merging.
  bool MergeIfNoDrift() {
    const size_t consistent = CountReprojectingOlderPoints(image_.cam_from_world);
    if (consistent < options_.consistent_ratio * dups_.size()) return false;
    for (const Duplicate& d : dups_) {
      report_.num_merged +=
          triangulator_.TryMerge(d.mine, d.other, options_.max_reproj_error) != kInvalidPoint3DId;
    }
    report_.closed = true;
    report_.reason = "no drift: duplicates merged";
    return true;
  }

  // Geometric verification: Sim(3) older_from_current, then a 2-D check.
  bool VerifyLoop() {
    RansacOptions ro;
    ro.max_error = options_.sim3_max_error * median_depth_;
    ro.random_seed = random_seed_;
    ro.max_num_trials = options_.sim3_max_num_trials;
    sim_ = EstimateSim3Robust(mine_, other_, ro);
    report_.num_sim3_inliers = sim_.num_inliers;
    if (!sim_.success || sim_.num_inliers < static_cast<size_t>(options_.min_num_inliers) ||
        sim_.num_inliers < options_.min_inlier_ratio * dups_.size()) {
      report_.reason = fmt::format("Sim(3) with {} inliers of {}", sim_.num_inliers, dups_.size());
      return false;
    }
    older_from_current_ = sim_.model;
    report_.correction_rotation_deg = RotationAngleDeg(older_from_current_.rotation);
    report_.correction_scale = older_from_current_.scale;
    const Eigen::Vector3d center = image_.ProjectionCenter();
    report_.correction_translation = (older_from_current_ * center - center).norm() / median_depth_;

    const Sim3d corrected_sim = ToSim3(image_.cam_from_world) * older_from_current_.Inverse();
    report_.num_reproj_inliers = CountReprojectingOlderPoints(ToRigid(corrected_sim));
    if (report_.num_reproj_inliers < static_cast<size_t>(options_.min_num_inliers)) {
      report_.reason =
          fmt::format("{} older points reproject after the correction", report_.num_reproj_inliers);
      return false;
    }
    return true;
  }

  // The first registered observer of a point, which it moves with.
  image_t ReferenceImage(const Point3D& point) const {
    for (const TrackElement& el : point.track) {
      if (original_.count(el.image_id)) return el.image_id;
    }
    return kInvalidImageId;
  }

  std::vector<point3D_t> PointIds() const {
    std::vector<point3D_t> point_ids;
    point_ids.reserve(rec_.NumPoints3D());
    for (const auto& [pid, point] : rec_.Points3D()) point_ids.push_back(pid);
    return point_ids;
  }

  // The older end: the images observing the older duplicates (inliers of the Sim(3)). The
  // current end: this image and the images covisible with it outside the older end.
  void FindLoopEnds() {
    for (size_t k = 0; k < dups_.size(); ++k) {
      if (!sim_.inlier_mask[k]) continue;
      for (const TrackElement& el : rec_.GetPoint3D(dups_[k].other).track)
        older_end_.insert(el.image_id);
    }
    older_end_.erase(image_id_);
    current_end_ = {image_id_};
    for (const image_t id : rec_.RegImageIds()) {
      if (id == image_id_ || older_end_.count(id)) continue;
      const auto it = covisibility_.find(PairKey(id, image_id_));
      if (it != covisibility_.end() && it->second >= options_.min_covisibility) {
        current_end_.insert(id);
      }
    }
  }

  // Step 1: the current end (this image and its covisible images) takes the similarity, and the
  // points move with their reference image.
  void CorrectCurrentEnd() {
    covisibility_ = CovisibilityCounts(rec_);
    FindLoopEnds();
    for (const image_t id : rec_.RegImageIds())
      original_[id] = ToSim3(rec_.GetImage(id).cam_from_world);
    corrected_poses_ = original_;
    const Sim3d current_from_older = older_from_current_.Inverse();
    for (image_t id : current_end_) corrected_poses_[id] = original_[id] * current_from_older;
    for (point3D_t pid : PointIds()) {
      Point3D& point = rec_.GetPoint3D(pid);
      if (current_end_.count(ReferenceImage(point))) point.xyz = older_from_current_ * point.xyz;
    }
    for (image_t id : current_end_)
      rec_.GetImage(id).cam_from_world = ToRigid(corrected_poses_[id]);
  }

  // Steps 2 and 4: merges the Sim(3) inlier duplicates, which now nearly coincide.
  size_t MergeInlierDuplicates() {
    size_t merged = 0;
    for (size_t k = 0; k < dups_.size(); ++k) {
      if (!sim_.inlier_mask[k]) continue;
      merged += triangulator_.TryMerge(dups_[k].mine, dups_[k].other, options_.merge_max_error) !=
                kInvalidPoint3DId;
    }
    return merged;
  }

  // Edges between covisible images, measured by the model before the correction (the chain as it
  // was), except the loop edges between the corrected end and the older end (measured after it).
  std::vector<PoseGraphEdge> PoseGraphEdges() const {
    const std::unordered_map<uint64_t, int> loop_covisibility = CovisibilityCounts(rec_);
    std::vector<PoseGraphEdge> edges;
    for (const auto& [key, count] : loop_covisibility) {
      if (count < options_.min_covisibility) continue;
      const image_t a = static_cast<image_t>(key >> 32);
      const image_t b = static_cast<image_t>(key & 0xffffffffu);
      const bool loop_edge = (current_end_.count(a) && older_end_.count(b)) ||
                             (current_end_.count(b) && older_end_.count(a));
      const bool cross = current_end_.count(a) != current_end_.count(b);
      PoseGraphEdge e;
      e.image_id_a = a;
      e.image_id_b = b;
      if (loop_edge) {
        e.a_from_b = corrected_poses_.at(a) * corrected_poses_.at(b).Inverse();
        e.weight = options_.loop_edge_weight;
      } else if (cross || !covisibility_.count(key)) {
        e.a_from_b = original_.at(a) * original_.at(b).Inverse();
      } else {
        e.a_from_b = corrected_poses_.at(a) * corrected_poses_.at(b).Inverse();
      }
      edges.push_back(e);
    }
    std::sort(edges.begin(), edges.end(), [](const PoseGraphEdge& x, const PoseGraphEdge& y) {
      return x.image_id_a != y.image_id_a ? x.image_id_a < y.image_id_a
                                          : x.image_id_b < y.image_id_b;
    });
    return edges;
  }

  // Step 3: a Sim(3) pose graph spreads the correction over the images between the two ends.
  void OptimizePoseGraph() {
    const std::vector<PoseGraphEdge> edges = PoseGraphEdges();
    std::set<image_t> fixed;
    fixed.insert(original_.count(gauge_image_) && !current_end_.count(gauge_image_)
                     ? gauge_image_
                     : report_.loop_image_id);
    optimized_ = corrected_poses_;
    report_.pose_graph = OptimizeSim3PoseGraph(edges, fixed, options_.pose_graph, &optimized_);
    if (!report_.pose_graph.success) {
      // The correction of the current end and the merges stand; the global BA that follows
      // spreads the rest.
      LogWarning("loop closing: pose graph failed ({}); keeping the local correction",
                 report_.pose_graph.message);
      optimized_ = corrected_poses_;
    }
  }

  // Step 4: points with their reference image, then the poses.
  void ApplyPoseGraph() {
    for (point3D_t pid : PointIds()) {
      Point3D& point = rec_.GetPoint3D(pid);
      const image_t ref = ReferenceImage(point);
      if (ref == kInvalidImageId) continue;
      point.xyz = optimized_.at(ref).Inverse() * (corrected_poses_.at(ref) * point.xyz);
    }
    for (const auto& [id, pose] : optimized_) rec_.GetImage(id).cam_from_world = ToRigid(pose);
  }

  const CorrespondenceGraph& graph_;
  const image_t image_id_, gauge_image_;
  const LoopClosureOptions& options_;
  const uint64_t random_seed_;
  Triangulator& triangulator_;
  Reconstruction& rec_;
  const Image& image_;
  const Camera& camera_;
  Timer timer_;
  LoopClosureReport report_;

  std::vector<Duplicate> dups_;
  std::unordered_map<image_t, size_t> per_image_;  // duplicates per older image
  std::vector<Eigen::Vector3d> mine_, other_;      // positions of dups_
  double median_depth_ = 1;                        // of mine_ in this image
  RansacReport<Sim3d> sim_;
  Sim3d older_from_current_;
  std::unordered_map<uint64_t, int> covisibility_;  // before the correction
  std::set<image_t> older_end_, current_end_;
  std::map<image_t, Sim3d> original_, corrected_poses_, optimized_;
};

}  // namespace

LoopClosureReport DetectAndCloseLoop(const CorrespondenceGraph& graph, image_t image_id,
                                     image_t gauge_image, const LoopClosureOptions& options,
                                     uint64_t random_seed, Triangulator* triangulator,
                                     Reconstruction* rec) {
  options.Check();
  if (!rec->GetImage(image_id).registered) {
    LoopClosureReport report;
    report.image_id = image_id;
    report.reason = "image not registered";
    return report;
  }
  return LoopCloser(graph, image_id, gauge_image, options, random_seed, triangulator, rec).Run();
}

}  // namespace mvr
