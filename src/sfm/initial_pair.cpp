#include "mvr/sfm/initial_pair.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/estimators/essential_matrix.h"
#include "mvr/estimators/triangulation.h"

namespace mvr {

void InitialPairOptions::Check() const {
  MVR_CHECK_OPTION(min_num_inliers >= 5, "init.min_num_inliers", "must be >= 5");
  MVR_CHECK_OPTION(min_tri_angle_deg >= 0 && min_tri_angle_deg < 90, "init.min_tri_angle_deg",
                   "must be in [0, 90)");
  MVR_CHECK_OPTION(min_num_points >= 5, "init.min_num_points", "must be >= 5");
  MVR_CHECK_OPTION(max_error > 0, "init.max_error", "must be > 0");
  MVR_CHECK_OPTION(max_num_trials >= 1, "init.max_num_trials", "must be >= 1");
  MVR_CHECK_OPTION(num_angle_relaxations >= 0, "init.num_angle_relaxations", "must be >= 0");
  MVR_CHECK_OPTION(triplet_max_rotation_error_deg > 0, "init.triplet_max_rotation_error_deg",
                   "must be > 0");
}

void CheckPairTriplets(const CorrespondenceGraph& graph, uint32_t pair_index,
                       double max_rotation_error_deg, int* consistent, int* inconsistent) {
  *consistent = *inconsistent = 0;
  const CorrespondenceGraphPair& p = graph.pairs()[pair_index];
  // Relative rotation cam_to_from_cam_from of a pair, whichever way it is stored.
  auto rotation = [&](const CorrespondenceGraphPair& q, image_t from) {
    return q.image_id1 == from ? q.cam2_from_cam1.rotation : q.cam2_from_cam1.rotation.conjugate();
  };
  const image_t a = p.image_id1, b = p.image_id2;
  const Eigen::Quaterniond R_ab = p.cam2_from_cam1.rotation;
  for (const auto& [c, index_ac] : graph.Neighbors(a)) {
    if (c == b) continue;
    const int index_bc = graph.PairIndex(b, c);
    if (index_bc < 0) continue;
    const CorrespondenceGraphPair& ac = graph.pairs()[index_ac];
    const CorrespondenceGraphPair& bc = graph.pairs()[index_bc];
    if (ac.config != TwoViewConfig::kCalibrated || bc.config != TwoViewConfig::kCalibrated)
      continue;
    const Eigen::Quaterniond R_ac = rotation(ac, a);
    const Eigen::Quaterniond R_bc = rotation(bc, b);
    if (RotationDistanceDeg(R_bc * R_ab, R_ac) <= max_rotation_error_deg) {
      ++*consistent;
    } else {
      ++*inconsistent;
    }
  }
}

std::vector<uint32_t> RankInitialPairs(const CorrespondenceGraph& graph,
                                       const std::vector<char>& allowed,
                                       const InitialPairOptions& options,
                                       double min_tri_angle_deg) {
  auto is_allowed = [&](image_t id) { return id < allowed.size() && allowed[id]; };
  struct Entry {
    uint32_t index;
    int rank;  // 0 best
    size_t inliers;
  };
  std::vector<Entry> entries;
  for (uint32_t i = 0; i < graph.pairs().size(); ++i) {
    const CorrespondenceGraphPair& p = graph.pairs()[i];
    if (!is_allowed(p.image_id1) || !is_allowed(p.image_id2)) continue;
    if (static_cast<int>(p.inlier_matches.size()) < options.min_num_inliers) continue;
    if (p.config == TwoViewConfig::kPanoramic || p.config == TwoViewConfig::kPlanarOrPanoramic ||
        p.config == TwoViewConfig::kUncalibrated || p.config == TwoViewConfig::kDegenerate ||
        p.config == TwoViewConfig::kUndefined) {
      // Panoramic: no baseline. Uncalibrated: no pose was verified; it is re-estimated below, but
      // only as a last resort.
      if (p.config != TwoViewConfig::kUncalibrated) continue;
    }
    const bool wide = p.tri_angle_deg >= min_tri_angle_deg;
    const bool calibrated = p.config == TwoViewConfig::kCalibrated;
    int consistent = 0, inconsistent = 0;
    CheckPairTriplets(graph, i, options.triplet_max_rotation_error_deg, &consistent, &inconsistent);
    const int triplet_rank = consistent > 0 && consistent >= inconsistent ? 0
                             : consistent + inconsistent == 0             ? 1
                                                                          : 2;
    const int rank = 4 * triplet_rank + (calibrated ? 0 : 2) + (wide ? 0 : 1);
    entries.push_back({i, rank, p.inlier_matches.size()});
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    if (a.rank != b.rank) return a.rank < b.rank;
    if (a.inliers != b.inliers) return a.inliers > b.inliers;
    return a.index < b.index;
  });
  std::vector<uint32_t> out;
  for (const Entry& e : entries) out.push_back(e.index);
  return out;
}

InitialPairReport InitializeFromPair(const CorrespondenceGraph& graph, uint32_t pair_index,
                                     const InitialPairOptions& options,
                                     const TriangulationOptions& triangulation,
                                     double min_tri_angle_deg, uint64_t random_seed,
                                     Reconstruction* rec) {
  options.Check();
  const CorrespondenceGraphPair& pair = graph.pairs().at(pair_index);
  InitialPairReport report;
  report.image_id1 = pair.image_id1;
  report.image_id2 = pair.image_id2;
  CheckPairTriplets(graph, pair_index, options.triplet_max_rotation_error_deg,
                    &report.triplets_consistent, &report.triplets_inconsistent);
  Image& image1 = rec->GetImage(pair.image_id1);
  Image& image2 = rec->GetImage(pair.image_id2);
  MVR_CHECK(!image1.registered && !image2.registered);
  const Camera& camera1 = rec->GetCamera(image1.camera_id);
  const Camera& camera2 = rec->GetCamera(image2.camera_id);

  std::vector<Eigen::Vector2d> x1, x2;
  std::vector<FeatureMatch> matches;
  const FeatureTracks& tracks = graph.tracks();
  for (const FeatureMatch& m : pair.inlier_matches) {
    if (m.idx1 >= image1.points2D.size() || m.idx2 >= image2.points2D.size()) continue;
    // Only matches that made it into one track (a match refused as a track conflict is not used:
    // a point's observations must stay within one track).
    const track_t t = tracks.TrackOf(pair.image_id1, m.idx1);
    if (t == kInvalidTrackId || t != tracks.TrackOf(pair.image_id2, m.idx2)) continue;
    const Eigen::Vector2d a = camera1.CamFromImg(image1.points2D[m.idx1].xy);
    const Eigen::Vector2d b = camera2.CamFromImg(image2.points2D[m.idx2].xy);
    if (!a.allFinite() || !b.allFinite()) continue;
    x1.push_back(a);
    x2.push_back(b);
    matches.push_back(m);
  }
  if (x1.size() < static_cast<size_t>(options.min_num_inliers)) {
    report.reason = fmt::format("{} usable matches", x1.size());
    return report;
  }
  const double focal = 0.5 * (camera1.MeanFocalLength() + camera2.MeanFocalLength());
  const double threshold = options.max_error / focal;  // normalised units

  // The stored pose, if it fits our cameras; otherwise a fresh five-point RANSAC.
  Rigid3d pose = pair.cam2_from_cam1;
  size_t fitting = 0;
  if (pose.translation.norm() > 0 && pose.rotation.coeffs().allFinite()) {
    const Eigen::Matrix3d E = EssentialMatrixFromPose(pose);
    for (size_t i = 0; i < x1.size(); ++i) {
      fitting += SquaredSampsonError(E, x1[i], x2[i]) <= threshold * threshold;
    }
  }
  if (fitting < 0.8 * x1.size()) {
    RansacOptions ro;
    ro.max_error = threshold;
    ro.random_seed = random_seed;
    ro.max_num_trials = 2000;
    const RansacReport<Eigen::Matrix3d> r = EstimateEssentialMatrix(x1, x2, ro);
    if (!r.success || PoseFromEssentialMatrix(r.model, x1, x2, &pose) < options.min_num_points) {
      report.reason = "no essential matrix fits the matches with the mapper's cameras";
      return report;
    }
    report.pose_reestimated = true;
  }
  // Robust polish on the matches near the model.
  {
    const Eigen::Matrix3d E = EssentialMatrixFromPose(pose);
    std::vector<Eigen::Vector2d> a, b;
    for (size_t i = 0; i < x1.size(); ++i) {
      if (SquaredSampsonError(E, x1[i], x2[i]) <= 9 * threshold * threshold) {
        a.push_back(x1[i]);
        b.push_back(x2[i]);
      }
    }
    Rigid3d refined = pose;
    if (a.size() >= 5 && RefineRelativePose(a, b, &refined, 30, 0.5 * threshold)) pose = refined;
  }
  if (!pose.rotation.coeffs().allFinite() || !pose.translation.allFinite() ||
      !(pose.translation.norm() > 0)) {
    report.reason = "degenerate relative pose";
    return report;
  }
  pose.translation.normalize();

  // Triangulate the matches with the two views.
  std::vector<TriangulationView> views(2);
  views[0].cam_from_world = Rigid3d().ToMatrix();
  views[0].center = Eigen::Vector3d::Zero();
  views[0].camera = &camera1;
  views[1].cam_from_world = pose.ToMatrix();
  views[1].center = pose.Center();
  views[1].camera = &camera2;
  TriangulationOptions tri = triangulation;
  tri.max_reproj_error = std::min(tri.max_reproj_error, options.max_error);
  std::vector<std::pair<Eigen::Vector3d, FeatureMatch>> points;
  std::vector<double> angles;
  std::vector<char> inl;
  for (size_t i = 0; i < x1.size(); ++i) {
    views[0].normalized = x1[i];
    views[0].pixel = image1.points2D[matches[i].idx1].xy;
    views[1].normalized = x2[i];
    views[1].pixel = image2.points2D[matches[i].idx2].xy;
    Eigen::Vector3d X;
    if (!TriangulateViews(views, tri, &X, &inl)) continue;
    points.emplace_back(X, matches[i]);
    angles.push_back(TriangulationAngle(views[0].center, views[1].center, X) * 180.0 / M_PI);
  }
  report.num_inliers = x1.size();
  report.num_points = points.size();
  if (!angles.empty()) {
    std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
    report.median_tri_angle_deg = angles[angles.size() / 2];
  }
  if (points.size() < static_cast<size_t>(options.min_num_points)) {
    report.reason =
        fmt::format("{} points triangulated, need {}", points.size(), options.min_num_points);
    return report;
  }
  if (report.median_tri_angle_deg < min_tri_angle_deg) {
    report.reason = fmt::format("median triangulation angle {:.2f} deg < {:.2f}",
                                report.median_tri_angle_deg, min_tri_angle_deg);
    return report;
  }

  rec->RegisterImage(pair.image_id1, Rigid3d());
  rec->RegisterImage(pair.image_id2, pose);
  for (const auto& [X, m] : points) {
    if (image1.points2D[m.idx1].HasPoint3D() || image2.points2D[m.idx2].HasPoint3D()) continue;
    rec->AddPoint3D(X, {{pair.image_id1, m.idx1}, {pair.image_id2, m.idx2}});
  }
  report.success = true;
  return report;
}

}  // namespace mvr
