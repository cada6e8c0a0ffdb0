#include "mvr/sfm/triangulator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/estimators/triangulation.h"

namespace mvr {

void TriangulationOptions::Check() const {
  MVR_CHECK_OPTION(max_reproj_error > 0, "triangulation.max_reproj_error", "must be > 0");
  MVR_CHECK_OPTION(min_tri_angle_deg >= 0 && min_tri_angle_deg < 90,
                   "triangulation.min_tri_angle_deg", "must be in [0, 90)");
  MVR_CHECK_OPTION(continue_max_error > 0 && merge_max_error > 0 && complete_max_error > 0,
                   "triangulation.*_max_error", "must be > 0");
  MVR_CHECK_OPTION(max_ransac_views >= 3, "triangulation.max_ransac_views", "must be >= 3");
  MVR_CHECK_OPTION(refine_iterations >= 0, "triangulation.refine_iterations", "must be >= 0");
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double ViewError(const TriangulationView& v, const Eigen::Vector3d& xyz) {
  const Eigen::Vector3d p = v.cam_from_world * xyz.homogeneous();
  if (!(p.z() > 0)) return kInf;
  return (v.camera->ImgFromCam(p) - v.pixel).norm();
}

bool Solve(const std::vector<TriangulationView>& views, const std::vector<int>& subset,
           int refine_iterations, Eigen::Vector3d* xyz) {
  std::vector<Matrix3x4d> poses;
  std::vector<Eigen::Vector2d> obs;
  std::vector<double> weights;
  poses.reserve(subset.size());
  obs.reserve(subset.size());
  weights.reserve(subset.size());
  for (int i : subset) {
    poses.push_back(views[i].cam_from_world);
    obs.push_back(views[i].normalized);
    weights.push_back(views[i].camera->MeanFocalLength());
  }
  if (!TriangulatePointDLT(poses, obs, xyz)) return false;
  if (refine_iterations > 0) {
    for (const Matrix3x4d& P : poses) {
      if (!(PointDepth(P, *xyz) > 0)) return xyz->allFinite();  // refine needs cheirality
    }
    Eigen::Vector3d refined = *xyz;
    if (RefinePoint(poses, obs, &refined, refine_iterations, &weights)) *xyz = refined;
  }
  return xyz->allFinite();
}

double MaxAngleDeg(const std::vector<TriangulationView>& views, const std::vector<int>& subset,
                   const Eigen::Vector3d& xyz, double stop_at_deg) {
  double best = 0;
  for (size_t a = 0; a < subset.size(); ++a) {
    for (size_t b = a + 1; b < subset.size(); ++b) {
      const double angle =
          TriangulationAngle(views[subset[a]].center, views[subset[b]].center, xyz) * 180.0 / M_PI;
      best = std::max(best, angle);
      if (best >= stop_at_deg) return best;
    }
  }
  return best;
}

// Inlier views of a point; returns their number and the sum of their errors.
int Evaluate(const std::vector<TriangulationView>& views, const Eigen::Vector3d& xyz,
             double max_error, std::vector<int>* inliers, double* error_sum) {
  inliers->clear();
  *error_sum = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    const double e = ViewError(views[i], xyz);
    if (e <= max_error) {
      inliers->push_back(static_cast<int>(i));
      *error_sum += e;
    }
  }
  return static_cast<int>(inliers->size());
}

}  // namespace

bool TriangulateViews(const std::vector<TriangulationView>& views,
                      const TriangulationOptions& options, Eigen::Vector3d* xyz,
                      std::vector<char>* inliers) {
  const int n = static_cast<int>(views.size());
  if (n < 2) return false;
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[i] = i;
  std::vector<int> in;
  double err_sum;
  Eigen::Vector3d X;

  auto accept = [&](const std::vector<int>& subset, const Eigen::Vector3d& p) {
    if (subset.size() < 2) return false;
    if (MaxAngleDeg(views, subset, p, options.min_tri_angle_deg) < options.min_tri_angle_deg) {
      return false;
    }
    *xyz = p;
    inliers->assign(n, 0);
    for (int i : subset) (*inliers)[i] = 1;
    return true;
  };

  // 1. All views at once: the common case of a clean track.
  if (Solve(views, all, options.refine_iterations, &X) &&
      Evaluate(views, X, options.max_reproj_error, &in, &err_sum) == n) {
    return accept(in, X);
  }
  if (n == 2) return false;

  // 2. The view pair whose point explains the most views.
  std::vector<std::pair<int, int>> pairs;
  if (n <= options.max_ransac_views) {
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) pairs.emplace_back(a, b);
    }
  } else {
    // Deterministic spread of pairs: each view with views at several strides.
    for (int stride : {1, 2, n / 3, n / 2}) {
      if (stride < 1) continue;
      for (int a = 0; a < n; ++a) pairs.emplace_back(a, (a + stride) % n);
    }
  }
  int best_count = 0;
  double best_err = kInf;
  std::vector<int> best_inliers;
  std::vector<int> pair_subset(2);
  for (const auto& [a, b] : pairs) {
    if (a == b) continue;
    pair_subset[0] = a;
    pair_subset[1] = b;
    Eigen::Vector3d P;
    if (!Solve(views, pair_subset, 0, &P)) continue;
    if (TriangulationAngle(views[a].center, views[b].center, P) * 180.0 / M_PI <
        options.min_tri_angle_deg) {
      continue;
    }
    const int count = Evaluate(views, P, options.max_reproj_error, &in, &err_sum);
    if (count > best_count || (count == best_count && err_sum < best_err)) {
      best_count = count;
      best_err = err_sum;
      best_inliers = in;
    }
  }
  if (best_count < 2) return false;
  // 3. Re-solve on the inliers (twice: the refit can pick up views the pair missed).
  for (int iter = 0; iter < 2; ++iter) {
    if (!Solve(views, best_inliers, options.refine_iterations, &X)) return false;
    if (Evaluate(views, X, options.max_reproj_error, &in, &err_sum) < 2) return false;
    if (in == best_inliers) break;
    best_inliers = in;
  }
  // The final set must be consistent with the final point.
  if (Evaluate(views, X, options.max_reproj_error, &in, &err_sum) < 2) return false;
  return accept(in, X);
}

double ReprojectionError(const Reconstruction& rec, const Image& image, point2D_t idx,
                         const Eigen::Vector3d& xyz) {
  const Eigen::Vector3d p = image.cam_from_world * xyz;
  if (!(p.z() > 0)) return kInf;
  return (rec.GetCamera(image.camera_id).ImgFromCam(p) - image.points2D[idx].xy).norm();
}

Triangulator::Triangulator(const CorrespondenceGraph& graph, Reconstruction* reconstruction,
                           const TriangulationOptions& options)
    : graph_(graph), rec_(reconstruction), options_(options) {
  options_.Check();
  image_t max_id = 0;
  for (const auto& [id, image] : rec_->Images()) max_id = std::max(max_id, id);
  images_.assign(max_id + 1, nullptr);
  for (const auto& [id, image] : rec_->Images()) images_[id] = &rec_->GetImage(id);
}

track_t Triangulator::TrackOfPoint(const Point3D& point) const {
  if (point.track.empty()) return kInvalidTrackId;
  return graph_.tracks().TrackOf(point.track[0].image_id, point.track[0].point2D_idx);
}

void Triangulator::CollectFree(track_t track, image_t except,
                               std::vector<TrackElement>* free) const {
  const FeatureTracks& tracks = graph_.tracks();
  for (const TrackElement* el = tracks.TrackBegin(track); el != tracks.TrackEnd(track); ++el) {
    if (el->image_id == except || el->image_id >= images_.size() || !images_[el->image_id]) {
      continue;
    }
    const Image& image = *images_[el->image_id];
    if (image.registered && !image.points2D[el->point2D_idx].HasPoint3D()) free->push_back(*el);
  }
}

bool Triangulator::MakeView(const TrackElement& el, TriangulationView* view) const {
  const Image& image = *images_[el.image_id];
  view->cam_from_world = image.cam_from_world.ToMatrix();
  view->center = image.cam_from_world.Center();
  view->camera = &rec_->GetCamera(image.camera_id);
  view->pixel = image.points2D[el.point2D_idx].xy;
  view->normalized = view->camera->CamFromImg(view->pixel);
  return view->normalized.allFinite();
}

point3D_t Triangulator::CreatePoint(const std::vector<TrackElement>& elements) {
  if (elements.size() < 2) return kInvalidPoint3DId;
  std::vector<TriangulationView> views;
  std::vector<TrackElement> used;
  views.reserve(elements.size());
  for (const TrackElement& el : elements) {
    TriangulationView v;
    if (!MakeView(el, &v)) continue;
    views.push_back(v);
    used.push_back(el);
  }
  Eigen::Vector3d xyz;
  std::vector<char> inliers;
  if (!TriangulateViews(views, options_, &xyz, &inliers)) return kInvalidPoint3DId;
  Track track;
  for (size_t i = 0; i < used.size(); ++i) {
    if (inliers[i]) track.push_back(used[i]);
  }
  return rec_->AddPoint3D(xyz, std::move(track));
}

size_t Triangulator::CompletePoint(point3D_t id) {
  const Point3D& point = rec_->GetPoint3D(id);
  const track_t t = TrackOfPoint(point);
  if (t == kInvalidTrackId) return 0;
  std::vector<TrackElement> free;
  CollectFree(t, kInvalidImageId, &free);
  size_t added = 0;
  const Eigen::Vector3d xyz = point.xyz;
  for (const TrackElement& el : free) {
    const double e = ReprojectionError(*rec_, *images_[el.image_id], el.point2D_idx, xyz);
    if (e <= options_.complete_max_error) {
      rec_->AddObservation(id, el);
      ++added;
    }
  }
  return added;
}

TriangulationStats Triangulator::TriangulateImage(image_t image_id) {
  TriangulationStats stats;
  MVR_CHECK(image_id < images_.size() && images_[image_id]);
  Image& image = *images_[image_id];
  if (!image.registered) return stats;
  const FeatureTracks& tracks = graph_.tracks();
  std::vector<point3D_t> seen;
  std::vector<TrackElement> free;
  for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
    if (image.points2D[idx].HasPoint3D()) continue;
    const track_t t = tracks.TrackOf(image_id, idx);
    if (t == kInvalidTrackId) continue;
    // Continue the existing point of the track that fits this keypoint best.
    seen.clear();
    point3D_t best = kInvalidPoint3DId;
    double best_err = options_.continue_max_error;
    for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
      if (el->image_id == image_id) continue;
      const Image& other = *images_[el->image_id];
      if (!other.registered) continue;
      const point3D_t pid = other.points2D[el->point2D_idx].point3D_id;
      if (pid == kInvalidPoint3DId || std::find(seen.begin(), seen.end(), pid) != seen.end()) {
        continue;
      }
      seen.push_back(pid);
      const double e = ReprojectionError(*rec_, image, idx, rec_->GetPoint3D(pid).xyz);
      if (e <= best_err) {
        best_err = e;
        best = pid;
      }
    }
    if (best != kInvalidPoint3DId) {
      rec_->AddObservation(best, {image_id, idx});
      ++stats.num_continued;
      stats.num_completed += CompletePoint(best);
      continue;
    }
    // Otherwise a new point from the track's free keypoints in registered images.
    if (options_.ignore_two_view_tracks && tracks.TrackLength(t) < 3) continue;
    free.clear();
    free.push_back({image_id, idx});
    CollectFree(t, image_id, &free);
    if (free.size() >= 2 && CreatePoint(free) != kInvalidPoint3DId) ++stats.num_created;
  }
  return stats;
}

TriangulationStats Triangulator::CompleteTracks(const std::vector<point3D_t>& point_ids) {
  TriangulationStats stats;
  for (point3D_t id : point_ids) {
    if (rec_->HasPoint3D(id)) stats.num_completed += CompletePoint(id);
  }
  return stats;
}

point3D_t Triangulator::TryMerge(point3D_t a, point3D_t b, double max_error) {
  if (a == b || !rec_->HasPoint3D(a) || !rec_->HasPoint3D(b)) return kInvalidPoint3DId;
  const Point3D& pa = rec_->GetPoint3D(a);
  const Point3D& pb = rec_->GetPoint3D(b);
  // Two observations in one image cannot be one point.
  for (const TrackElement& ea : pa.track) {
    for (const TrackElement& eb : pb.track) {
      if (ea.image_id == eb.image_id) return kInvalidPoint3DId;
    }
  }
  const double wa = static_cast<double>(pa.track.size());
  const double wb = static_cast<double>(pb.track.size());
  Eigen::Vector3d xyz = (wa * pa.xyz + wb * pb.xyz) / (wa + wb);
  // Polish the merged position on all observations, then require every one to fit.
  std::vector<Matrix3x4d> poses;
  std::vector<Eigen::Vector2d> obs;
  std::vector<double> weights;
  for (const Track* track : {&pa.track, &pb.track}) {
    for (const TrackElement& el : *track) {
      const Image& image = *images_[el.image_id];
      const Camera& camera = rec_->GetCamera(image.camera_id);
      poses.push_back(image.cam_from_world.ToMatrix());
      obs.push_back(camera.CamFromImg(image.points2D[el.point2D_idx].xy));
      weights.push_back(camera.MeanFocalLength());
    }
  }
  Eigen::Vector3d refined = xyz;
  if (RefinePoint(poses, obs, &refined, options_.refine_iterations, &weights)) xyz = refined;
  for (const Track* track : {&pa.track, &pb.track}) {
    for (const TrackElement& el : *track) {
      if (ReprojectionError(*rec_, *images_[el.image_id], el.point2D_idx, xyz) > max_error) {
        return kInvalidPoint3DId;
      }
    }
  }
  const point3D_t kept = rec_->MergePoints3D(a, b);
  rec_->GetPoint3D(kept).xyz = xyz;
  return kept;
}

TriangulationStats Triangulator::MergeTracks(const std::vector<point3D_t>& point_ids) {
  TriangulationStats stats;
  const FeatureTracks& tracks = graph_.tracks();
  std::vector<point3D_t> others;
  for (point3D_t id : point_ids) {
    if (!rec_->HasPoint3D(id)) continue;
    const track_t t = TrackOfPoint(rec_->GetPoint3D(id));
    if (t == kInvalidTrackId) continue;
    others.clear();
    for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
      const Image& image = *images_[el->image_id];
      if (!image.registered) continue;
      const point3D_t pid = image.points2D[el->point2D_idx].point3D_id;
      if (pid != kInvalidPoint3DId && pid != id &&
          std::find(others.begin(), others.end(), pid) == others.end()) {
        others.push_back(pid);
      }
    }
    point3D_t current = id;
    bool merged = false;
    for (point3D_t other : others) {
      const point3D_t kept = TryMerge(current, other, options_.merge_max_error);
      if (kept != kInvalidPoint3DId) {
        current = kept;
        merged = true;
        ++stats.num_merged;
      }
    }
    if (merged) stats.num_completed += CompletePoint(current);
  }
  return stats;
}

TriangulationStats Triangulator::Retriangulate() {
  TriangulationStats stats;
  std::vector<point3D_t> ids;
  ids.reserve(rec_->NumPoints3D());
  for (const auto& [id, point] : rec_->Points3D()) ids.push_back(id);
  stats += MergeTracks(ids);
  stats += CompleteTracks(ids);
  const FeatureTracks& tracks = graph_.tracks();
  std::vector<TrackElement> free;
  for (track_t t = 0; t < tracks.NumTracks(); ++t) {
    if (options_.ignore_two_view_tracks && tracks.TrackLength(t) < 3) continue;
    free.clear();
    CollectFree(t, kInvalidImageId, &free);
    if (free.size() < 2) continue;
    const point3D_t id = CreatePoint(free);
    if (id != kInvalidPoint3DId) ++stats.num_created;
  }
  return stats;
}

}  // namespace mvr
