// The two images a model starts from: a verified pair with many inlier matches and a wide
// triangulation angle, whose geometry is not planar or panoramic. Its relative pose comes from the
// pair's essential matrix as verified by the matching stage, re-estimated from the inlier matches
// with the mapper's cameras when those do not fit it, and refined; then the inlier matches are
// triangulated.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/sfm/correspondence_graph.h"
#include "mvr/sfm/triangulator.h"

namespace mvr {

struct InitialPairOptions {
  int min_num_inliers = 100;       // verified inlier matches of the pair, at least
  double min_tri_angle_deg = 8.0;  // median triangulation angle of its points, at least
  int min_num_points = 50;         // triangulated points, at least
  double max_error = 4.0;          // pixels: epipolar check of the stored pose; triangulation
  int max_num_trials = 40;         // pairs tried (best first) before giving up
  // If no pair reaches min_tri_angle_deg, try again with the angle halved, this many times.
  int num_angle_relaxations = 2;
  // Triplet check of the stored relative rotation: for every third image c verified with both,
  // R_ac must agree with R_bc * R_ab within this angle. A pair whose rotation more triplets
  // contradict than confirm is tried last (a wrong two-view pose, e.g. from a dominant plane,
  // would bend the whole model).
  double triplet_max_rotation_error_deg = 2.0;
  void Check() const;
};

// Candidate pairs (indices into graph.pairs()), best first: usable geometry (not panoramic),
// both images allowed (allowed[image_id] != 0), at least min_num_inliers; ordered by the triplet
// check (confirmed, then unchecked, then contradicted), calibrated before planar geometry (tried
// only when no calibrated pair works), the stored triangulation angle reaching
// min_tri_angle_deg, then by inlier count.
std::vector<uint32_t> RankInitialPairs(const CorrespondenceGraph& graph,
                                       const std::vector<char>& allowed,
                                       const InitialPairOptions& options, double min_tri_angle_deg);

// Triplets of the pair whose relative rotations agree (*consistent) or not (*inconsistent).
void CheckPairTriplets(const CorrespondenceGraph& graph, uint32_t pair_index,
                       double max_rotation_error_deg, int* consistent, int* inconsistent);

struct InitialPairReport {
  bool success = false;
  std::string reason;
  image_t image_id1 = kInvalidImageId;
  image_t image_id2 = kInvalidImageId;
  size_t num_inliers = 0;  // inlier matches used (within one track, finite)
  size_t num_points = 0;   // triangulated
  double median_tri_angle_deg = 0;
  bool pose_reestimated = false;  // the stored pose did not fit the mapper's cameras
  int triplets_consistent = 0;
  int triplets_inconsistent = 0;
};

// Estimates the pair's relative pose, registers image_id1 at the origin and image_id2 at unit
// distance, and triangulates the pair's inlier matches. On failure the reconstruction is left as
// it was.
InitialPairReport InitializeFromPair(const CorrespondenceGraph& graph, uint32_t pair_index,
                                     const InitialPairOptions& options,
                                     const TriangulationOptions& triangulation,
                                     double min_tri_angle_deg, uint64_t random_seed,
                                     Reconstruction* reconstruction);

}  // namespace mvr
