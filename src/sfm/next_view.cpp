#include "mvr/sfm/next_view.h"

#include <algorithm>

#include "mvr/core/error.h"

namespace mvr {

void NextViewOptions::Check() const {
  MVR_CHECK_OPTION(pyramid_levels >= 1 && pyramid_levels <= 12, "next_view.pyramid_levels",
                   "must be in 1..12");
  MVR_CHECK_OPTION(min_num_visible_points >= 1, "next_view.min_num_visible_points", "must be >= 1");
}

std::vector<NextViewCandidate> RankNextViews(const CorrespondenceGraph& graph,
                                             const Reconstruction& rec,
                                             const std::vector<char>& excluded,
                                             const NextViewOptions& options) {
  options.Check();
  const FeatureTracks& tracks = graph.tracks();
  // Which tracks hold a point (seen in a registered image): computed once for all candidates.
  std::vector<char> track_has_point(tracks.NumTracks(), 0);
  for (const auto& [id, image] : rec.Images()) {
    if (!image.registered) continue;
    for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
      if (!image.points2D[idx].HasPoint3D()) continue;
      const track_t t = tracks.TrackOf(id, idx);
      if (t != kInvalidTrackId) track_has_point[t] = 1;
    }
  }
  const int levels = options.pyramid_levels;
  const int finest = 1 << levels;
  std::vector<std::vector<char>> occupied(levels);
  for (int l = 0; l < levels; ++l) occupied[l].assign((2 << l) * (2 << l), 0);

  std::vector<NextViewCandidate> candidates;
  for (const auto& [id, image] : rec.Images()) {
    if (image.registered || (id < excluded.size() && excluded[id])) continue;
    if (graph.NumObservations(id) < static_cast<uint32_t>(options.min_num_visible_points)) {
      continue;
    }
    const Camera& camera = rec.GetCamera(image.camera_id);
    const double sx = static_cast<double>(finest) / std::max(1, camera.width);
    const double sy = static_cast<double>(finest) / std::max(1, camera.height);
    for (auto& grid : occupied) std::fill(grid.begin(), grid.end(), 0);
    NextViewCandidate c;
    c.image_id = id;
    for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
      const track_t t = tracks.TrackOf(id, idx);
      if (t == kInvalidTrackId || !track_has_point[t]) continue;
      ++c.num_visible_points;
      const Eigen::Vector2d& xy = image.points2D[idx].xy;
      const int gx = std::clamp(static_cast<int>(xy.x() * sx), 0, finest - 1);
      const int gy = std::clamp(static_cast<int>(xy.y() * sy), 0, finest - 1);
      // Level l has 2^(l+1) cells per side; a newly occupied cell adds 2^(l+1) to the score.
      for (int l = 0; l < levels; ++l) {
        const int shift = levels - 1 - l;
        const int side = 2 << l;
        char& cell = occupied[l][(gy >> shift) * side + (gx >> shift)];
        if (!cell) {
          cell = 1;
          c.score += side;
        }
      }
    }
    if (c.num_visible_points >= static_cast<size_t>(options.min_num_visible_points)) {
      candidates.push_back(c);
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const NextViewCandidate& a, const NextViewCandidate& b) {
              if (a.score != b.score) return a.score > b.score;
              if (a.num_visible_points != b.num_visible_points) {
                return a.num_visible_points > b.num_visible_points;
              }
              return a.image_id < b.image_id;
            });
  return candidates;
}

}  // namespace mvr
