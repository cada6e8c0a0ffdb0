// Feature tracks: the connected components of the verified matches (union-find over keypoints),
// each holding at most one keypoint per image.
//
// A wrong match can join two tracks that both see the same image; such a "conflicting" track
// would have two keypoints of one image. Pairs are processed strongest first (most inlier
// matches), and a match whose union would create a conflict is refused: the track is split along
// its weakest links (kSplit). With kDrop, every track touched by a refused match is dropped.
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/point3d.h"
#include "mvr/core/types.h"

namespace mvr {

using track_t = uint32_t;
constexpr track_t kInvalidTrackId = UINT32_MAX;

struct TrackOptions {
  enum class ConflictPolicy { kSplit, kDrop };
  ConflictPolicy conflict_policy = ConflictPolicy::kSplit;  // see the file comment
  int min_track_length = 2;  // shorter tracks are discarded (2 = keep every match)
  void Check() const;
};

// The matches of one image pair as input to the track builder.
struct TrackPairInput {
  image_t image_id1 = kInvalidImageId;
  image_t image_id2 = kInvalidImageId;
  const FeatureMatches* matches = nullptr;  // idx1 in image_id1, idx2 in image_id2
};

struct TrackStatistics {
  size_t num_tracks = 0;
  size_t num_observations = 0;     // keypoints in tracks
  size_t num_refused_matches = 0;  // matches that would have created a conflict
  size_t num_dropped_tracks = 0;   // kDrop: tracks removed for a conflict; both: too short
  size_t num_invalid_matches = 0;  // keypoint index out of range, or a keypoint matched to itself
  double mean_length = 0.0;
  size_t max_length = 0;
};

class FeatureTracks {
 public:
  // num_points2D[image_id] = number of keypoints of that image (index 0 unused when ids start at
  // 1; any image id below num_points2D.size() is valid).
  static FeatureTracks Build(const std::vector<uint32_t>& num_points2D,
                             std::vector<TrackPairInput> pairs, const TrackOptions& options = {});

  size_t NumTracks() const { return track_offsets_.empty() ? 0 : track_offsets_.size() - 1; }
  // The track of a keypoint, or kInvalidTrackId if it is in none.
  track_t TrackOf(image_t image_id, point2D_t point2D_idx) const {
    if (image_id + 1 >= image_offsets_.size()) return kInvalidTrackId;
    const size_t begin = image_offsets_[image_id];
    if (point2D_idx >= image_offsets_[image_id + 1] - begin) return kInvalidTrackId;
    return track_of_feature_[begin + point2D_idx];
  }
  // The elements of a track, sorted by image id.
  const TrackElement* TrackBegin(track_t t) const { return elements_.data() + track_offsets_[t]; }
  const TrackElement* TrackEnd(track_t t) const { return elements_.data() + track_offsets_[t + 1]; }
  size_t TrackLength(track_t t) const { return track_offsets_[t + 1] - track_offsets_[t]; }
  // Number of keypoints of the image that are in a track.
  uint32_t NumTrackedPoints(image_t image_id) const {
    return image_id < num_tracked_.size() ? num_tracked_[image_id] : 0;
  }
  const TrackStatistics& statistics() const { return stats_; }

 private:
  std::vector<size_t> image_offsets_;      // first global feature index of each image id
  std::vector<track_t> track_of_feature_;  // per global feature index
  std::vector<uint32_t> track_offsets_;    // NumTracks() + 1
  std::vector<TrackElement> elements_;     // grouped by track
  std::vector<uint32_t> num_tracked_;      // per image id
  TrackStatistics stats_;
};

}  // namespace mvr
