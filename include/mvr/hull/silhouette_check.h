// How well a hull mesh agrees with the silhouettes it was carved from: the mesh is rasterised into
// every view (pixel centres, vertices projected through the camera model) and compared with the
// mask. A visual hull projects inside every silhouette, so `mask_uncovered` measures how much of
// the masks the other views carved away: inconsistent silhouettes or calibration errors on real
// data, a check that needs no ground truth.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/hull/visual_hull.h"
#include "mvr/io/ply.h"

namespace mvr {

struct SilhouetteAgreement {
  std::string name;
  double iou = 0;                 // |projection & mask| / |projection | mask|
  double projection_outside = 0;  // share of the projection's pixels outside the mask
  double mask_uncovered = 0;      // share of the mask's pixels outside the projection
};

// One entry per view. If projections is given, it receives the rasterised meshes (255 = covered).
std::vector<SilhouetteAgreement> CompareWithSilhouettes(
    const PlyData& mesh, const std::vector<HullView>& views, int num_threads = -1,
    std::vector<BitmapU8>* projections = nullptr);

}  // namespace mvr
