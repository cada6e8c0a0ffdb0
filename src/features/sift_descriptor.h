// Orientation assignment and descriptor normalisation shared by the sift and harris backends.
#pragma once

#include <cstdint>
#include <vector>

#include "features/kernels.h"
#include "mvr/core/features.h"

namespace mvr::features_internal {

// Dominant orientations of the keypoint at (x, y) (pixel-index coordinates of the gradient
// maps) with blur sigma: peaks of a 36-bin histogram of gradient angles in a Gaussian window of
// sigma 1.5 * sigma (radius 3 of those), smoothed by [1 4 6 4 1] / 16, that reach 0.8 of the
// highest; each refined by a parabola. The strongest max_orientations peaks are written to
// angles (radians in [0, 2 pi)), their count returned (0 for a window without gradient).
int ComputeOrientations(const Kernels& kernels, const GradientView& g, float x, float y,
                        float sigma, int max_orientations, float* angles);

// Raw 128-bin histogram -> stored bytes: the scalar build of Kernels::finalize_descriptor.
void FinalizeDescriptor(const float* hist128, bool root_sift, uint8_t* out);

// The feature budget: indices of at most max_features of the points, the strongest spread over
// the image: the image is split into square cells (about 4 points per cell on average at the
// budget), each cell first gives its strongest `share` points, then the rest are taken by
// response. All points when there are not more than max_features (or max_features <= 0).
std::vector<int> SelectSpread(const std::vector<float>& x, const std::vector<float>& y,
                              const std::vector<float>& response, int width, int height,
                              int max_features);

// Convenience: applies SelectSpread to a feature set (keypoints, and descriptor rows when there
// is one per keypoint). Returns the indices of the kept keypoints, in their order.
std::vector<int> ApplyBudget(int max_features, FeatureSet* features);

}  // namespace mvr::features_internal
