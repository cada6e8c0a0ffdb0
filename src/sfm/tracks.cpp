#include "mvr/sfm/tracks.h"

#include <algorithm>
#include <numeric>

#include "mvr/core/error.h"

namespace mvr {

void TrackOptions::Check() const {
  MVR_CHECK_OPTION(min_track_length >= 2, "tracks.min_track_length", "must be >= 2");
}

namespace {

// Union-find over global feature indices whose components never hold two keypoints of one image.
// Each component also keeps a circular list of its members (next_), so that the images of two
// components can be compared before they are joined.
class ConflictFreeUnionFind {
 public:
  ConflictFreeUnionFind(size_t n, const std::vector<image_t>& image_of, size_t num_images)
      : parent_(n),
        size_(n, 1),
        next_(n),
        conflicted_(n, 0),
        image_of_(image_of),
        stamp_(num_images, 0) {
    std::iota(parent_.begin(), parent_.end(), 0);
    std::iota(next_.begin(), next_.end(), 0);
  }

  size_t Find(size_t a) {
    while (parent_[a] != a) {
      parent_[a] = parent_[parent_[a]];
      a = parent_[a];
    }
    return a;
  }

  // Joins the components of a and b unless that would put two keypoints of one image together.
  // Returns false (and flags both components) for such a conflict; true otherwise.
  bool Union(size_t a, size_t b) {
    size_t ra = Find(a), rb = Find(b);
    if (ra == rb) return true;
    if (size_[ra] < size_[rb]) std::swap(ra, rb);
    // Mark the images of the larger component, then scan the smaller one.
    ++current_stamp_;
    size_t m = ra;
    do {
      stamp_[image_of_[m]] = current_stamp_;
      m = next_[m];
    } while (m != ra);
    m = rb;
    do {
      if (stamp_[image_of_[m]] == current_stamp_) {
        conflicted_[ra] = conflicted_[rb] = 1;
        return false;
      }
      m = next_[m];
    } while (m != rb);
    parent_[rb] = ra;
    size_[ra] += size_[rb];
    conflicted_[ra] |= conflicted_[rb];
    std::swap(next_[ra], next_[rb]);  // splices the two circular member lists
    return true;
  }

  size_t Size(size_t root) const { return size_[root]; }
  bool Conflicted(size_t root) const { return conflicted_[root] != 0; }

 private:
  std::vector<size_t> parent_, size_, next_;
  std::vector<char> conflicted_;
  const std::vector<image_t>& image_of_;
  std::vector<uint64_t> stamp_;
  uint64_t current_stamp_ = 0;
};

}  // namespace

FeatureTracks FeatureTracks::Build(const std::vector<uint32_t>& num_points2D,
                                   std::vector<TrackPairInput> pairs, const TrackOptions& options) {
  options.Check();
  FeatureTracks tracks;
  const size_t num_images = num_points2D.size();
  tracks.image_offsets_.assign(num_images + 1, 0);
  for (size_t i = 0; i < num_images; ++i) {
    tracks.image_offsets_[i + 1] = tracks.image_offsets_[i] + num_points2D[i];
  }
  const size_t n = tracks.image_offsets_.back();
  std::vector<image_t> image_of(n);
  for (size_t i = 0; i < num_images; ++i) {
    std::fill(image_of.begin() + tracks.image_offsets_[i],
              image_of.begin() + tracks.image_offsets_[i + 1], static_cast<image_t>(i));
  }

  // Strongest pairs first: their matches are the most reliable, so conflicts are resolved against
  // the weaker pairs' matches.
  std::stable_sort(
      pairs.begin(), pairs.end(), [](const TrackPairInput& a, const TrackPairInput& b) {
        const size_t na = a.matches ? a.matches->size() : 0, nb = b.matches ? b.matches->size() : 0;
        return na > nb;
      });

  ConflictFreeUnionFind uf(n, image_of, num_images);
  std::vector<char> matched(n, 0);
  for (const TrackPairInput& pair : pairs) {
    if (!pair.matches || pair.image_id1 >= num_images || pair.image_id2 >= num_images ||
        pair.image_id1 == pair.image_id2) {
      if (pair.matches) tracks.stats_.num_invalid_matches += pair.matches->size();
      continue;
    }
    const size_t off1 = tracks.image_offsets_[pair.image_id1];
    const size_t off2 = tracks.image_offsets_[pair.image_id2];
    for (const FeatureMatch& m : *pair.matches) {
      if (m.idx1 >= num_points2D[pair.image_id1] || m.idx2 >= num_points2D[pair.image_id2]) {
        ++tracks.stats_.num_invalid_matches;
        continue;
      }
      const size_t a = off1 + m.idx1, b = off2 + m.idx2;
      if (uf.Union(a, b)) {
        matched[a] = matched[b] = 1;
      } else {
        ++tracks.stats_.num_refused_matches;
      }
    }
  }

  // Number the surviving components and group their members.
  const bool drop_conflicts = options.conflict_policy == TrackOptions::ConflictPolicy::kDrop;
  std::vector<track_t> track_of_root(n, kInvalidTrackId);
  std::vector<uint32_t> counts;
  tracks.track_of_feature_.assign(n, kInvalidTrackId);
  std::vector<char> root_counted(n, 0);
  for (size_t f = 0; f < n; ++f) {
    if (!matched[f]) continue;
    const size_t r = uf.Find(f);
    if (track_of_root[r] == kInvalidTrackId) {
      const bool keep = uf.Size(r) >= static_cast<size_t>(options.min_track_length) &&
                        !(drop_conflicts && uf.Conflicted(r));
      if (!keep) {
        if (!root_counted[r]) {
          root_counted[r] = 1;
          ++tracks.stats_.num_dropped_tracks;
        }
        continue;
      }
      track_of_root[r] = static_cast<track_t>(counts.size());
      counts.push_back(0);
    }
    tracks.track_of_feature_[f] = track_of_root[r];
    ++counts[track_of_root[r]];
  }
  tracks.track_offsets_.assign(counts.size() + 1, 0);
  for (size_t t = 0; t < counts.size(); ++t) {
    tracks.track_offsets_[t + 1] = tracks.track_offsets_[t] + counts[t];
  }
  tracks.elements_.resize(tracks.track_offsets_.back());
  std::vector<uint32_t> fill(tracks.track_offsets_.begin(), tracks.track_offsets_.end() - 1);
  tracks.num_tracked_.assign(num_images, 0);
  // Features are visited in global order, i.e. by image id: each track's elements come out sorted.
  for (size_t f = 0; f < n; ++f) {
    const track_t t = tracks.track_of_feature_[f];
    if (t == kInvalidTrackId) continue;
    const image_t image_id = image_of[f];
    tracks.elements_[fill[t]++] = {image_id,
                                   static_cast<point2D_t>(f - tracks.image_offsets_[image_id])};
    ++tracks.num_tracked_[image_id];
  }

  tracks.stats_.num_tracks = counts.size();
  tracks.stats_.num_observations = tracks.elements_.size();
  tracks.stats_.mean_length =
      counts.empty() ? 0.0 : static_cast<double>(tracks.elements_.size()) / counts.size();
  for (uint32_t c : counts)
    tracks.stats_.max_length = std::max<size_t>(tracks.stats_.max_length, c);
  return tracks;
}

}  // namespace mvr
