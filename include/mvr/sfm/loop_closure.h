// Loop closing. When a newly registered image sees a place the model already holds (its
// keypoints' tracks contain points of images registered long before, typically through the loop
// pairs the matching stage's retrieval proposed), the accumulated drift shows as duplicated
// points: the image's own points and the older points of the same tracks no longer coincide.
//
// The loop is verified geometrically: a robust Sim(3) between the image's points and their older
// duplicates (estimators/similarity.h) with enough 3-D inliers, and enough older points that
// reproject into the image once it is moved by that similarity (2-D inliers). The drift is then
// corrected by a Sim(3) pose-graph optimisation over every registered image (covisibility edges
// as measured by the current model, plus the loop edge), every point moves with its reference
// image, the duplicated points are merged, and the caller runs a global bundle adjustment.
#pragma once

#include <string>

#include "mvr/core/reconstruction.h"
#include "mvr/sfm/correspondence_graph.h"
#include "mvr/sfm/pose_graph.h"
#include "mvr/sfm/triangulator.h"

namespace mvr {

struct LoopClosureOptions {
  bool enabled = true;
  int min_num_duplicates = 30;  // duplicated point pairs needed to consider a loop
  // ... and at least this fraction of the image's points (tracks that merely join two
  // different points through a wrong match give a few duplicates everywhere).
  double min_duplicate_ratio = 0.1;
  int sim3_max_num_trials = 500;
  int min_num_inliers = 25;  // 3-D inliers of the Sim(3) and 2-D inliers of the check
  // ... and this share of the duplicates: a real loop's duplicates mostly agree on one
  // similarity; tracks that join different points through wrong matches do not.
  double min_inlier_ratio = 0.3;
  double sim3_max_error = 0.03;   // RANSAC threshold, fraction of the image's median depth
  double max_reproj_error = 4.0;  // pixels: 2-D check, and "no drift" test
  // If this fraction of the duplicates already reprojects into the image, there is no drift to
  // correct: the duplicates are merged without a pose graph.
  double consistent_ratio = 0.7;
  int min_covisibility = 15;  // pose-graph edges join images sharing at least this many points
  double loop_edge_weight =
      100.0;  // relative to a covisibility edge: the loop holds, the chain bends
  // Duplicates are merged after the correction when one point fits all their observations within
  // this many pixels (looser than max_reproj_error: the global BA that follows settles them).
  double merge_max_error = 8.0;
  PoseGraphOptions pose_graph;
  void Check() const;
};

struct LoopClosureReport {
  bool detected = false;   // enough duplicates to test a loop
  bool closed = false;     // verified and corrected (or merged, when there was no drift)
  bool corrected = false;  // the pose graph ran
  std::string reason;
  image_t image_id = kInvalidImageId;
  image_t loop_image_id = kInvalidImageId;  // the older image holding most of the duplicates
  size_t num_duplicates = 0;
  size_t num_sim3_inliers = 0;
  size_t num_reproj_inliers = 0;
  double correction_rotation_deg = 0;  // of the similarity older_from_current
  double correction_scale = 1;
  double correction_translation = 0;  // of the image's centre, in units of its median depth
  size_t num_merged = 0;
  PoseGraphSummary pose_graph;
  double seconds = 0;
};

// Looks for duplicated points between image_id and the rest of the model and closes the loop if
// it verifies. `gauge_image` is held fixed by the pose graph.
LoopClosureReport DetectAndCloseLoop(const CorrespondenceGraph& graph, image_t image_id,
                                     image_t gauge_image, const LoopClosureOptions& options,
                                     uint64_t random_seed, Triangulator* triangulator,
                                     Reconstruction* reconstruction);

}  // namespace mvr
