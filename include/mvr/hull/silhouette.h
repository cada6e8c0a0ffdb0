// Silhouettes for the visual hull: given masks (masks/NAME or masks/NAME.png, non-zero = object),
// or extracted from the images by a grey-level threshold or by subtracting a background image,
// followed by a morphological clean-up (dilation, then erosion).
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/hull/visual_hull.h"

namespace mvr {

enum class SilhouetteSource {
  kMasks,       // masks/NAME or masks/NAME.png
  kThreshold,   // grey level of the image against `threshold`
  kBackground,  // colour difference to a background image against `threshold`
};

struct SilhouetteOptions {
  SilhouetteSource source = SilhouetteSource::kMasks;
  // kThreshold: grey level in [0, 1] (0.19 for the Middlebury dino); kBackground: largest channel
  // difference in [0, 1].
  double threshold = 0.19;
  bool object_is_dark = false;  // kThreshold: the object is darker than the background
  // kBackground: one background image for every view, or a folder holding one per image NAME.
  std::string background_path;
  // Clean-up of extracted silhouettes (and of masks too if set): dilation by dilate_px, then
  // erosion by erode_px, with discs (the Middlebury recipe: 10 then 7).
  int dilate_px = 0;
  int erode_px = 0;
  void Check() const;
};

// 255 where the grey level (luminance, 0..1) is above the threshold (below if object_is_dark).
BitmapU8 ThresholdSilhouette(const BitmapU8& image, double threshold, bool object_is_dark);
// 255 where some channel differs from the background by more than threshold (0..1).
BitmapU8 BackgroundSilhouette(const BitmapU8& image, const BitmapU8& background, double threshold);
// Dilation by a disc of radius dilate_px, then erosion by a disc of radius erode_px (non-zero =
// object, output 0 / 255).
void CleanSilhouette(int dilate_px, int erode_px, BitmapU8* mask);

}  // namespace mvr
