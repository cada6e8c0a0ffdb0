// The backends behind ExtractFeatures (extraction.cpp dispatches on FeatureOptions::detector).
#pragma once

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"
#include "mvr/features/extraction.h"

namespace mvr::features_internal {

// Our SIFT, with ExtractFeatures's retry for an image with fewer than min_features keypoints:
// the keypoints and descriptors that extracting again at half the peak threshold (at most
// max_peak_threshold_halvings times) would give, from one scale space and one extremum search.
FeatureSet ExtractSift(const BitmapU8& gray, const FeatureOptions& options);
FeatureSet ExtractHarris(const BitmapU8& gray, const FeatureOptions& options);
FeatureSet ExtractOpenCvSift(const BitmapU8& gray, const FeatureOptions& options);

// The number of octaves OpenCV builds for an image whose first octave is min_side pixels on its
// shorter side (used when num_octaves <= 0).
int DefaultNumOctaves(int width, int height, int first_octave);

}  // namespace mvr::features_internal
