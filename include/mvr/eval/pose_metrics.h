// Accuracy of an estimated sparse model against ground truth: images matched by name, camera
// centres aligned by a similarity (Umeyama, optionally inside RANSAC against outlier cameras),
// per-image rotation and centre errors, registration rate and relative-pose AUC.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/core/rigid3.h"

namespace mvr {

struct ModelComparisonOptions {
  // Align with RANSAC over camera centres instead of least squares over all of them; cameras
  // farther than robust_threshold * extent from their true centre after alignment are outliers
  // of the alignment (they are still scored).
  bool robust_alignment = false;
  double robust_threshold = 0.02;  // fraction of the ground-truth extent
  std::vector<double> auc_thresholds_deg = {1.0, 3.0, 5.0, 10.0};
  uint64_t random_seed = 0;
  void Check() const;
};

struct ImagePoseError {
  std::string name;
  bool registered = false;        // registered in the estimate
  double rotation_error_deg = 0;  // after alignment; meaningless when !registered
  double center_error = 0;        // ground-truth units, after alignment
  double center_error_rel = 0;    // center_error / extent
};

struct Statistics {
  double mean = 0, median = 0, p90 = 0, max = 0;
  size_t count = 0;
  static Statistics Of(std::vector<double> values);
};

struct ModelComparison {
  size_t num_gt_images = 0;      // registered images of the ground truth
  size_t num_registered = 0;     // of those, registered in the estimate
  double registration_rate = 0;  // num_registered / num_gt_images
  // The diameter of the ground-truth camera centres (largest distance between two centres): the
  // "scene extent" relative errors refer to.
  double extent = 0;
  bool aligned = false;  // false if fewer than 3 common, non-collinear cameras
  Sim3d gt_from_est;
  size_t num_alignment_inliers = 0;
  std::vector<ImagePoseError> images;  // one per ground-truth image, in name order
  Statistics rotation_error_deg;       // over registered images (requires aligned)
  Statistics center_error;
  Statistics center_error_rel;
  // Relative-pose AUC over all pairs of ground-truth images; a pair's error is the larger of the
  // rotation and translation-direction angles; a pair with an unregistered image counts as failed.
  std::vector<double> auc_thresholds_deg;
  std::vector<double> auc;  // in [0, 1], one per threshold
};

ModelComparison CompareModels(const Reconstruction& gt, const Reconstruction& est,
                              const ModelComparisonOptions& options = {});

// Area under the recall-vs-error curve up to each threshold, normalised to [0, 1] (errors may be
// +inf for failures).
std::vector<double> ComputeAuc(std::vector<double> errors, const std::vector<double>& thresholds);

// Human-readable summary and per-image table; JSON with every field.
std::string FormatModelComparison(const ModelComparison& c, bool per_image = true);
std::string ModelComparisonToJson(const ModelComparison& c);

}  // namespace mvr
