// Metrics of a camera trajectory against ground truth for sequences (walks): the drift of the
// end of the sequence once the estimate is aligned on its beginning.
#pragma once

#include <string>

#include "mvr/core/reconstruction.h"
#include "mvr/core/rigid3.h"

namespace mvr {

struct TrajectoryDriftOptions {
  // The first images of the sequence (by name order, among those registered in both models) the
  // estimate is aligned on.
  int num_anchor_images = 5;
  void Check() const;
};

struct TrajectoryDrift {
  bool valid = false;                 // enough common images to align on and to measure
  size_t num_common = 0;              // images registered in both, the anchors included
  std::string last_image;             // the last common image in sequence order
  double path_length = 0;             // ground-truth length of the trajectory (sum of steps)
  double final_center_error = 0;      // of the last image, ground-truth units
  double final_center_error_rel = 0;  // / path_length
  double final_rotation_error_deg = 0;
  double max_center_error_rel = 0;  // over all common images
  Sim3d gt_from_est;                // the alignment on the anchors
};

// Aligns est to gt on the anchor images (scale from the spread of their centres, rotation from
// their orientations, translation from their centroids: well-defined even when the anchors lie
// nearly on a line, unlike a centre-only fit) and measures how far the later images are off.
TrajectoryDrift ComputeTrajectoryDrift(const Reconstruction& gt, const Reconstruction& est,
                                       const TrajectoryDriftOptions& options = {});

std::string FormatTrajectoryDrift(const TrajectoryDrift& drift);

}  // namespace mvr
