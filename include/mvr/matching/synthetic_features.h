// Feature sets with known correspondences, made from a sparse model with exact ground truth
// (synth/random_model.h): every observation becomes a keypoint whose descriptor is its 3-D point's
// SIFT-like descriptor plus noise that grows with the viewing angle, a point is seen only from the
// side its surface faces (so that cameras across a ring share few points, as on an orbit), and
// random distractor features are added. Drives the tests and benchmarks of matching and
// verification end to end before (and besides) rendered scenes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/reconstruction.h"

namespace mvr {

struct SyntheticFeatureOptions {
  // A point is seen only by cameras within this angle of its surface normal (the direction from
  // the model's centre to the point).
  double max_view_angle_deg = 75.0;
  double descriptor_noise = 0.02;          // per-element std. dev. (unit-length descriptor units)
  double descriptor_noise_per_rad = 0.04;  // added per radian of viewing angle to the normal
  int num_distractors = 300;               // random features per image
  double keypoint_noise_px = 0.0;          // Gaussian noise on the keypoint positions
  // Share of points whose descriptor is a noisy copy of another point's (repeated texture).
  double repeated_share = 0.0;
  uint64_t random_seed = 0;
  void Check() const;
};

struct SyntheticFeatures {
  std::vector<std::string> names;                   // image names, in image-id order
  std::vector<FeatureSet> features;                 // one per image, keypoints in random order
  std::vector<std::vector<point3D_t>> point3D_ids;  // per keypoint; kInvalidPoint3DId = distractor
};

SyntheticFeatures SynthesizeFeatures(const Reconstruction& model,
                                     const SyntheticFeatureOptions& options);

// The true correspondences between images i and j (indices into names), sorted by idx1.
FeatureMatches TrueMatches(const SyntheticFeatures& features, int i, int j);

}  // namespace mvr
