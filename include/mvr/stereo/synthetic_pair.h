// Synthetic rectified stereo pairs with exact disparity: textured planar layers (fronto-parallel
// or slanted) seen by two cameras on a horizontal baseline, the nearer layer hiding the farther
// one. For tests and benchmarks of the matchers; the rendered scenes of the synth module are the
// realistic counterpart.
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/bitmap.h"

namespace mvr {

struct SyntheticLayer {
  // Disparity plane in left-image pixel coordinates: d(x, y) = d0 + dx * x + dy * y.
  double d0 = 10, dx = 0, dy = 0;
  // Support in the left image: [x0, x1) x [y0, y1) (pixel units, may extend beyond the image).
  double x0 = -1e9, y0 = -1e9, x1 = 1e9, y1 = 1e9;
  bool textured = true;
  double grey = 128;             // constant intensity of an untextured layer
  double texture_scale = 2.0;    // lattice spacing of the value-noise texture, pixels
  double texture_contrast = 90;  // amplitude of the texture, grey levels
  uint64_t texture_seed = 1;
};

struct SyntheticStereoOptions {
  int width = 320;
  int height = 240;
  std::vector<SyntheticLayer> layers;  // the first is the background; later layers may cover it
  double noise_sigma = 0;              // Gaussian noise added to both images, grey levels
  uint64_t seed = 0;                   // seed of the noise
};

struct SyntheticStereoPair {
  BitmapU8 left, right;  // grey
  BitmapF disparity;     // true disparity of the left view (left x matches right x - d)
  BitmapU8 layer;        // index of the visible layer in the left view
};

SyntheticStereoPair MakeSyntheticStereoPair(const SyntheticStereoOptions& options);

// A cluttered scene for benchmarks: a slanted background and a few slanted or fronto-parallel
// boxes in front, disparities spread over [0.1, 0.9] * max_disparity, mild noise.
SyntheticStereoOptions ClutteredStereoScene(int width, int height, int max_disparity,
                                            uint64_t seed = 7);

}  // namespace mvr
