#include "mvr/sfm/tracks.h"

#include <gtest/gtest.h>

#include <set>

#include "mvr/core/random.h"
#include "mvr/sfm/correspondence_graph.h"

namespace mvr {
namespace {

// Checks the invariants of any track set: every element maps back to its track, tracks are
// sorted by image and hold at most one keypoint per image.
void ExpectConsistent(const FeatureTracks& tracks) {
  for (track_t t = 0; t < tracks.NumTracks(); ++t) {
    std::set<image_t> images;
    image_t last = 0;
    ASSERT_GE(tracks.TrackLength(t), 2u);
    for (const TrackElement* el = tracks.TrackBegin(t); el != tracks.TrackEnd(t); ++el) {
      EXPECT_EQ(tracks.TrackOf(el->image_id, el->point2D_idx), t);
      EXPECT_TRUE(images.insert(el->image_id).second)
          << "two keypoints of one image in track " << t;
      EXPECT_GE(el->image_id, last);
      last = el->image_id;
    }
  }
}

TEST(Tracks, ChainsMatchesTransitively) {
  // Images 1..3 with 4 keypoints each (index 0 unused).
  const std::vector<uint32_t> counts = {0, 4, 4, 4};
  const FeatureMatches m12 = {{0, 1}, {2, 3}};
  const FeatureMatches m23 = {{1, 2}};
  const FeatureTracks tracks = FeatureTracks::Build(counts, {{1, 2, &m12}, {2, 3, &m23}});
  ExpectConsistent(tracks);
  ASSERT_EQ(tracks.NumTracks(), 2u);
  const track_t t = tracks.TrackOf(1, 0);
  ASSERT_NE(t, kInvalidTrackId);
  EXPECT_EQ(tracks.TrackLength(t), 3u);
  EXPECT_EQ(tracks.TrackOf(2, 1), t);
  EXPECT_EQ(tracks.TrackOf(3, 2), t);
  EXPECT_EQ(tracks.TrackOf(1, 1), kInvalidTrackId);  // unmatched
  EXPECT_EQ(tracks.NumTrackedPoints(1), 2u);
  EXPECT_EQ(tracks.statistics().num_refused_matches, 0u);
  EXPECT_EQ(tracks.statistics().max_length, 3u);
}

TEST(Tracks, ConflictIsSplitAlongTheWeakestPair) {
  // 1:0 - 2:0 - 3:0 and a wrong match 3:0 - 1:1 in the weakest pair (1, 3): joining it would put
  // keypoints 0 and 1 of image 1 into one track.
  const std::vector<uint32_t> counts = {0, 5, 5, 5};
  const FeatureMatches m12 = {{0, 0}, {2, 2}, {3, 3}};
  const FeatureMatches m23 = {{0, 0}, {2, 2}};
  const FeatureMatches m13 = {{1, 0}};
  const FeatureTracks split =
      FeatureTracks::Build(counts, {{1, 3, &m13}, {1, 2, &m12}, {2, 3, &m23}});
  ExpectConsistent(split);
  EXPECT_EQ(split.statistics().num_refused_matches, 1u);
  const track_t t = split.TrackOf(1, 0);
  EXPECT_EQ(split.TrackLength(t), 3u);
  EXPECT_EQ(split.TrackOf(3, 0), t);
  EXPECT_EQ(split.TrackOf(1, 1), kInvalidTrackId);  // its only match was refused

  TrackOptions drop;
  drop.conflict_policy = TrackOptions::ConflictPolicy::kDrop;
  const FeatureTracks dropped =
      FeatureTracks::Build(counts, {{1, 3, &m13}, {1, 2, &m12}, {2, 3, &m23}}, drop);
  ExpectConsistent(dropped);
  EXPECT_EQ(dropped.TrackOf(1, 0), kInvalidTrackId);  // the conflicting track is gone
  EXPECT_NE(dropped.TrackOf(1, 2), kInvalidTrackId);  // the clean ones stay
  EXPECT_GE(dropped.statistics().num_dropped_tracks, 1u);
}

TEST(Tracks, InvalidMatchesAreCountedNotFatal) {
  const std::vector<uint32_t> counts = {0, 2, 2};
  const FeatureMatches m = {{0, 0}, {5, 1}, {1, 9}};
  const FeatureTracks tracks = FeatureTracks::Build(counts, {{1, 2, &m}, {1, 7, &m}});
  ExpectConsistent(tracks);
  EXPECT_EQ(tracks.NumTracks(), 1u);
  EXPECT_EQ(tracks.statistics().num_invalid_matches, 2u + 3u);
}

TEST(Tracks, RandomMatchesNeverGiveConflictingTracks) {
  Rng rng(3);
  const int num_images = 12, num_points = 300;
  std::vector<uint32_t> counts(num_images + 1, num_points);
  counts[0] = 0;
  std::vector<FeatureMatches> matches;
  std::vector<std::pair<image_t, image_t>> ids;
  for (image_t a = 1; a <= num_images; ++a) {
    for (image_t b = a + 1; b <= num_images; ++b) {
      FeatureMatches m;
      for (int k = 0; k < 200; ++k) {
        const uint32_t i = static_cast<uint32_t>(rng.UniformInt(0, num_points - 1));
        // Mostly the "true" correspondence i -> i, sometimes a wrong one.
        const uint32_t j =
            rng.Uniform() < 0.8 ? i : static_cast<uint32_t>(rng.UniformInt(0, num_points - 1));
        m.push_back({i, j});
      }
      matches.push_back(m);
      ids.emplace_back(a, b);
    }
  }
  std::vector<TrackPairInput> inputs;
  for (size_t k = 0; k < matches.size(); ++k)
    inputs.push_back({ids[k].first, ids[k].second, &matches[k]});
  const FeatureTracks tracks = FeatureTracks::Build(counts, inputs);
  ExpectConsistent(tracks);
  EXPECT_GT(tracks.statistics().num_refused_matches, 0u);
  EXPECT_GT(tracks.statistics().mean_length, 5.0);
}

TEST(CorrespondenceGraph, KeepsVerifiedPairsAndFlagsLoopCandidates) {
  std::vector<ImagePairMatches> pairs(3);
  FeatureMatches m;
  for (uint32_t i = 0; i < 20; ++i) m.push_back({i, i});
  pairs[0].image_id1 = 1;
  pairs[0].image_id2 = 2;
  pairs[0].geometry.config = TwoViewConfig::kCalibrated;
  pairs[0].geometry.inlier_matches = m;
  pairs[1] = pairs[0];
  pairs[1].image_id2 = 12;  // far apart in sequence: a loop candidate
  pairs[2] = pairs[0];
  pairs[2].image_id2 = 3;
  pairs[2].geometry.config = TwoViewConfig::kDegenerate;  // not usable
  const std::vector<uint32_t> counts(12, 20);
  CorrespondenceGraphOptions options;
  options.loop_min_sequence_gap = 10;
  CorrespondenceGraph graph;
  graph.Build(counts, pairs, options);
  EXPECT_EQ(graph.pairs().size(), 2u);
  EXPECT_EQ(graph.statistics().num_weak_pairs, 1u);
  EXPECT_EQ(graph.statistics().num_loop_candidates, 1u);
  EXPECT_GE(graph.PairIndex(2, 1), 0);
  EXPECT_EQ(graph.PairIndex(1, 3), -1);
  EXPECT_EQ(graph.Neighbors(1).size(), 2u);
  EXPECT_EQ(graph.tracks().TrackLength(graph.tracks().TrackOf(1, 0)), 3u);

  options.ignore_loop_pairs = true;
  graph.Build(counts, pairs, options);
  EXPECT_EQ(graph.pairs().size(), 1u);
  EXPECT_EQ(graph.statistics().num_ignored_loop_pairs, 1u);
  EXPECT_EQ(graph.PairIndex(1, 12), -1);
}

}  // namespace
}  // namespace mvr
