// Which image to register next: the unregistered images that see the most already triangulated
// points, spread over the image (a visibility pyramid as in COLMAP: points counted on grids of
// 2x2, 4x4, ... cells, each occupied cell of a finer grid weighted more), so that an image whose
// points cover the frame wins over one with the same number in a corner.
#pragma once

#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/sfm/correspondence_graph.h"

namespace mvr {

struct NextViewOptions {
  int pyramid_levels = 6;           // finest grid: 2^levels cells per side
  int min_num_visible_points = 20;  // images seeing fewer points are not candidates
  void Check() const;
};

struct NextViewCandidate {
  image_t image_id = kInvalidImageId;
  size_t num_visible_points = 0;  // keypoints whose track holds a 3-D point
  double score = 0.0;
};

// Candidates best first. `excluded[image_id]` != 0 leaves an image out (registered images are
// always left out).
std::vector<NextViewCandidate> RankNextViews(const CorrespondenceGraph& graph,
                                             const Reconstruction& reconstruction,
                                             const std::vector<char>& excluded,
                                             const NextViewOptions& options);

}  // namespace mvr
