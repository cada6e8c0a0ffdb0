// Runs feature backends side by side on image pairs of a rendered dataset and scores them with
// eval/feature_metrics.h: repeatability, matching score, correct matches, time per image.
//
// Dataset layout (synth): DIR/images/NAME, DIR/gt/{cameras,images,points3D}.txt (true cameras
// and poses), DIR/gt/depth/STEM.pfm (z-depth, STEM = NAME without extension).
//
// Besides our backends, the detector "colmap" runs `colmap feature_extractor` (CPU SIFT) on the
// same images and reads its keypoints and descriptors from the database, timed as the wall time
// of the command divided by the number of images.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/eval/feature_metrics.h"
#include "mvr/features/extraction.h"

namespace mvr {

struct FeatureEvaluationOptions {
  std::vector<std::string> detectors = {"sift", "opencv-sift", "harris"};
  FeatureOptions features;  // shared settings (detector is set per entry)
  // Image pairs by name; empty: consecutive images in name order (i, i + pair_step).
  std::vector<std::pair<std::string, std::string>> pairs;
  int pair_step = 1;
  int max_pairs = 0;  // <= 0: all
  FeatureMetricsOptions metrics;
  int colmap_threads = 1;  // SiftExtraction.num_threads of the "colmap" entry
  void Check() const;
};

struct DetectorEvaluation {
  std::string detector;
  int num_images = 0;
  double ms_per_image = 0.0;  // mean extraction time (single-threaded for ours)
  double keypoints_per_image = 0.0;
  double repeatability = 0.0;  // means over the pairs
  double matching_score = 0.0;
  double correct_matches = 0.0;
  std::vector<FeaturePairMetrics> pairs;
  std::string error;  // set if the backend could not run (e.g. colmap missing)
};

struct FeatureEvaluation {
  std::vector<std::pair<std::string, std::string>> pairs;
  std::vector<DetectorEvaluation> detectors;
  std::string ToTable() const;
  std::string ToJson() const;
};

FeatureEvaluation EvaluateFeatureDetectors(const std::string& dataset_dir,
                                           const FeatureEvaluationOptions& options);

}  // namespace mvr
