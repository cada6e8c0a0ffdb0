// The mapper's input with unknown intrinsics, calibrated from the view graph: focal lengths from
// the fundamental matrices of the verified pairs (focal_estimation.h) for the cameras that have
// neither given intrinsics nor an EXIF prior, and the relative poses of the pairs re-derived with
// the estimated intrinsics (the matching stage computed them with the size-based guess, which is
// what sent the global mapper's rotations astray).
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/io/match_file.h"
#include "mvr/sfm/focal_estimation.h"

namespace mvr {

struct ViewGraphCalibrationOptions {
  FocalEstimationOptions focal;
  int min_num_inliers = 15;  // pairs with fewer verified matches are not used
  uint64_t random_seed = 0;  // five-point RANSAC of pairs without a fundamental matrix
  void Check() const { focal.Check(); }
};

struct ViewGraphCalibrationReport {
  int num_cameras_estimated = 0;             // cameras without intrinsics or prior, with pairs
  int num_cameras_calibrated = 0;            // of those, reliable and set
  int num_pairs_used = 0;                    // fundamental matrices in the estimate
  int num_pairs_reposed = 0;                 // relative poses re-derived
  std::vector<camera_t> camera_ids;          // the cameras estimated ...
  std::vector<FocalCameraEstimate> cameras;  // ... and their estimates
  // True when every camera of the input has known intrinsics, a prior or a reliable estimate:
  // the view graph's relative poses can then be trusted (e.g. by the global mapper).
  bool all_calibrated = false;
  std::string Brief() const;
};

// Updates the focal lengths of input's cameras (has_prior_focal_length stays false: they are still
// refined) and the relative poses in *pairs of the pairs between calibrated cameras. Pairs index
// input's images by image id (the matches' ids).
ViewGraphCalibrationReport CalibrateFromViewGraph(const ViewGraphCalibrationOptions& options,
                                                  Reconstruction* input,
                                                  std::vector<ImagePairMatches>* pairs);

}  // namespace mvr
