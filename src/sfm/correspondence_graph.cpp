#include "mvr/sfm/correspondence_graph.h"

#include <cstdlib>

#include "mvr/core/error.h"

namespace mvr {

void CorrespondenceGraphOptions::Check() const {
  MVR_CHECK_OPTION(min_num_inliers >= 1, "graph.min_num_inliers", "must be >= 1");
  MVR_CHECK_OPTION(loop_min_sequence_gap >= 0, "graph.loop_min_sequence_gap", "must be >= 0");
  tracks.Check();
}

int CorrespondenceGraph::PairIndex(image_t a, image_t b) const {
  const auto it = pair_index_.find(Key(a, b));
  return it == pair_index_.end() ? -1 : static_cast<int>(it->second);
}

void CorrespondenceGraph::Build(const std::vector<uint32_t>& num_points2D,
                                const std::vector<ImagePairMatches>& pairs,
                                const CorrespondenceGraphOptions& options) {
  options.Check();
  const size_t num_images = num_points2D.size();
  pairs_.clear();
  pair_index_.clear();
  neighbors_.assign(num_images + 1, {});
  num_correspondences_.assign(num_images + 1, 0);
  stats_ = {};
  stats_.num_input_pairs = pairs.size();

  for (const ImagePairMatches& in : pairs) {
    const TwoViewGeometry& g = in.geometry;
    const image_t id1 = std::min(in.image_id1, in.image_id2);
    const image_t id2 = std::max(in.image_id1, in.image_id2);
    if (id1 < 1 || id2 > num_images || id1 == id2) {
      ++stats_.num_weak_pairs;
      continue;
    }
    const bool usable = g.config != TwoViewConfig::kUndefined &&
                        g.config != TwoViewConfig::kDegenerate &&
                        static_cast<int>(g.inlier_matches.size()) >= options.min_num_inliers;
    if (!usable) {
      ++stats_.num_weak_pairs;
      continue;
    }
    const bool loop = options.loop_min_sequence_gap > 0 &&
                      static_cast<int64_t>(id2) - id1 >= options.loop_min_sequence_gap;
    stats_.num_loop_candidates += loop;
    if (loop && options.ignore_loop_pairs) {
      ++stats_.num_ignored_loop_pairs;
      continue;
    }
    if (pair_index_.count(Key(id1, id2))) continue;  // a duplicate entry: keep the first
    CorrespondenceGraphPair p;
    p.image_id1 = id1;
    p.image_id2 = id2;
    p.config = g.config;
    p.cam2_from_cam1 = g.cam2_from_cam1;
    p.tri_angle_deg = g.tri_angle_deg;
    p.is_loop_candidate = loop;
    p.inlier_matches = g.inlier_matches;
    if (in.image_id1 > in.image_id2) {  // stored the other way round: swap to id1 < id2
      for (FeatureMatch& m : p.inlier_matches) std::swap(m.idx1, m.idx2);
      p.cam2_from_cam1 = p.cam2_from_cam1.Inverse();
      p.cam2_from_cam1.translation.normalize();
    }
    const uint32_t index = static_cast<uint32_t>(pairs_.size());
    pair_index_.emplace(Key(id1, id2), index);
    neighbors_[id1].emplace_back(id2, index);
    neighbors_[id2].emplace_back(id1, index);
    num_correspondences_[id1] += p.inlier_matches.size();
    num_correspondences_[id2] += p.inlier_matches.size();
    pairs_.push_back(std::move(p));
  }
  stats_.num_pairs = pairs_.size();

  // Tracks over image ids (index 0 of the keypoint counts is the unused image id 0).
  std::vector<uint32_t> counts(num_images + 1, 0);
  for (size_t i = 0; i < num_images; ++i) counts[i + 1] = num_points2D[i];
  std::vector<TrackPairInput> inputs;
  inputs.reserve(pairs_.size());
  for (const CorrespondenceGraphPair& p : pairs_) {
    inputs.push_back({p.image_id1, p.image_id2, &p.inlier_matches});
  }
  tracks_ = FeatureTracks::Build(counts, std::move(inputs), options.tracks);
  stats_.tracks = tracks_.statistics();
}

CorrespondenceGraph BuildMapperGraph(const Reconstruction& images,
                                     const std::vector<ImagePairMatches>& pairs,
                                     const CorrespondenceGraphOptions& options) {
  image_t max_id = 0;
  for (const auto& [id, image] : images.Images()) {
    MVR_CHECK_MSG(id >= 1, "image ids start at 1");
    MVR_CHECK_MSG(!image.registered, "input images must not be registered");
    max_id = std::max(max_id, id);
  }
  std::vector<uint32_t> num_points2D(max_id, 0);
  for (const auto& [id, image] : images.Images()) {
    num_points2D[id - 1] = static_cast<uint32_t>(image.points2D.size());
  }
  CorrespondenceGraph graph;
  graph.Build(num_points2D, pairs, options);
  return graph;
}

}  // namespace mvr
