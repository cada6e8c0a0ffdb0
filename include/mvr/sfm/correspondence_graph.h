// The correspondence graph of a set of images: which image pairs are verified (with their
// two-view geometry and inlier matches), and the feature tracks through them (tracks.h). The
// mapper asks it for a keypoint's correspondences in other images (its track), for an image's
// neighbours, and for the matches of a pair.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/reconstruction.h"
#include "mvr/io/match_file.h"
#include "mvr/sfm/tracks.h"

namespace mvr {

struct CorrespondenceGraphOptions {
  int min_num_inliers = 15;  // pairs with fewer verified inlier matches are left out
  // Pairs whose image ids differ by at least this much are loop candidates (image ids follow the
  // sequence order of the input); 0 = no pair is a loop candidate.
  int loop_min_sequence_gap = 10;
  // Leave the loop candidates out of the graph altogether (a purely sequential mapper).
  bool ignore_loop_pairs = false;
  TrackOptions tracks;
  void Check() const;
};

struct CorrespondenceGraphPair {
  image_t image_id1 = kInvalidImageId;  // < image_id2
  image_t image_id2 = kInvalidImageId;
  TwoViewConfig config = TwoViewConfig::kUndefined;
  Rigid3d cam2_from_cam1;  // as verified by the matching stage (unit translation)
  double tri_angle_deg = 0.0;
  bool is_loop_candidate = false;
  FeatureMatches inlier_matches;
};

struct CorrespondenceGraphStatistics {
  size_t num_input_pairs = 0;
  size_t num_pairs = 0;               // kept in the graph
  size_t num_weak_pairs = 0;          // too few inliers or degenerate
  size_t num_loop_candidates = 0;     // kept or not
  size_t num_ignored_loop_pairs = 0;  // left out because of ignore_loop_pairs
  TrackStatistics tracks;
};

class CorrespondenceGraph;

// The graph of a mapper's input: `images` holds every image (ids 1..N, the match file's
// numbering, none registered) with its keypoints as points2D. Checks those invariants.
CorrespondenceGraph BuildMapperGraph(const Reconstruction& images,
                                     const std::vector<ImagePairMatches>& pairs,
                                     const CorrespondenceGraphOptions& options);

class CorrespondenceGraph {
 public:
  // num_points2D[i] is the number of keypoints of image id i + 1 (the match file's numbering:
  // image_id = index into MatchSet::image_names + 1).
  void Build(const std::vector<uint32_t>& num_points2D, const std::vector<ImagePairMatches>& pairs,
             const CorrespondenceGraphOptions& options);

  size_t NumImages() const { return neighbors_.size() - 1; }  // ids 1..NumImages()
  const FeatureTracks& tracks() const { return tracks_; }
  const std::vector<CorrespondenceGraphPair>& pairs() const { return pairs_; }
  // Index into pairs() of the pair of two images, or -1 if they are not a verified pair.
  int PairIndex(image_t a, image_t b) const;
  // (neighbour image id, pair index) of every verified pair of the image.
  const std::vector<std::pair<image_t, uint32_t>>& Neighbors(image_t image_id) const {
    return neighbors_.at(image_id);
  }
  // Keypoints of the image that have a correspondence (are in a track).
  uint32_t NumObservations(image_t image_id) const { return tracks_.NumTrackedPoints(image_id); }
  // Sum of the inlier matches over all pairs of the image.
  uint32_t NumCorrespondences(image_t image_id) const { return num_correspondences_.at(image_id); }
  const CorrespondenceGraphStatistics& statistics() const { return stats_; }

 private:
  static uint64_t Key(image_t a, image_t b) {
    const ImagePair p = ImagePair::Ordered(a, b);
    return (static_cast<uint64_t>(p.image_id1) << 32) | p.image_id2;
  }
  FeatureTracks tracks_;
  std::vector<CorrespondenceGraphPair> pairs_;
  std::unordered_map<uint64_t, uint32_t> pair_index_;
  std::vector<std::vector<std::pair<image_t, uint32_t>>> neighbors_{1};
  std::vector<uint32_t> num_correspondences_{0};
  CorrespondenceGraphStatistics stats_;
};

}  // namespace mvr
