// Guided matching (internal to the matching module): once a pair's epipolar geometry is known
// from a few strong features (the prescreen), every feature of the first image is compared only
// with the features of the second image near its epipolar line, found through a grid. The ratio
// test and the mutual check run among those candidates. With known intrinsics the band is
// measured in undistorted coordinates (E), otherwise in pixels (F).
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/camera.h"
#include "mvr/core/features.h"
#include "mvr/matching/descriptor_matcher.h"

namespace mvr::internal {

// One image's descriptors prepared for guided matching: as int8 (d - 128), squared norms and
// byte sums.
struct GuidedDescriptors {
  std::vector<int8_t> s8;
  std::vector<int32_t> norm2, sum;
  int dim = 0;
  explicit GuidedDescriptors(const FeatureDescriptors& d);
};

struct GuidedMatchStats {
  int64_t num_candidates = 0;  // descriptor distances computed
};

// Matches of a and b whose keypoints lie within band_px of each other's epipolar line under
// `geometry` (its E when calibrated, else its F). Same ratio, distance and mutual-check rules as
// MatchDescriptors; sorted by idx1.
FeatureMatches GuidedMatch(const FeatureSet& a, const GuidedDescriptors& da, const Camera& ca,
                           const FeatureSet& b, const GuidedDescriptors& db, const Camera& cb,
                           bool calibrated, const TwoViewGeometry& geometry,
                           const MatcherOptions& options, double band_px,
                           GuidedMatchStats* stats = nullptr);

}  // namespace mvr::internal

namespace mvr::internal {

// The matches (i, j) that the exhaustive brute force would give as well: j is i's nearest
// neighbour among all of b's descriptors and passes options' ratio and distance tests there, and
// (with options.cross_check) i is j's among all of a's. Guided candidates are compared with their
// own band only, where the second-best is farther than the image's; this restores the image-wide
// ratio test at the cost of the matched rows and columns alone.
FeatureMatches KeepGlobalNearest(const FeatureDescriptors& a, const FeatureDescriptors& b,
                                 const FeatureMatches& matches, const MatcherOptions& options);

}  // namespace mvr::internal
