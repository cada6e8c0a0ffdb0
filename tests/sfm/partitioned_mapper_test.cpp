#include "mvr/sfm/partitioned_mapper.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "mvr/core/random.h"
#include "mvr/io/colmap_model.h"
#include "mvr/sfm/mapping.h"
#include "mvr/sfm/view_graph_partition.h"
#include "sfm_test_scenes.h"
#include "test_support.h"

namespace mvr {
namespace {

// A sequence of n images, each paired with its next `reach` images (fewer inliers farther on).
std::vector<ImagePairMatches> ChainPairs(int n, int reach) {
  std::vector<ImagePairMatches> pairs;
  for (int i = 1; i <= n; ++i) {
    for (int d = 1; d <= reach && i + d <= n; ++d) {
      ImagePairMatches p;
      p.image_id1 = static_cast<image_t>(i);
      p.image_id2 = static_cast<image_t>(i + d);
      p.geometry.config = TwoViewConfig::kCalibrated;
      p.geometry.inlier_matches.resize(200 / d);
      pairs.push_back(p);
    }
  }
  return pairs;
}

std::vector<image_t> Ids(int n) {
  std::vector<image_t> ids;
  for (int i = 1; i <= n; ++i) ids.push_back(static_cast<image_t>(i));
  return ids;
}

Eigen::Vector3d RandomVector(Rng* rng) {
  return Eigen::Vector3d(rng->Uniform(-1, 1), rng->Uniform(-1, 1), rng->Uniform(-1, 1));
}

size_t NumShared(const std::vector<image_t>& a, const std::vector<image_t>& b) {
  std::vector<image_t> both;
  std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(both));
  return both.size();
}

TEST(ViewGraphPartition, EveryImageInOneClusterAndNeighboursOverlap) {
  const int n = 100;
  const std::vector<ImagePairMatches> pairs = ChainPairs(n, 3);
  ViewGraphPartitionOptions o;
  o.max_cluster_views = 30;
  o.overlap_views = 5;
  const ViewGraphPartition p = PartitionViewGraph(Ids(n), pairs, o);
  EXPECT_EQ(p.method, BuiltWithMetis() ? "metis" : "bfs");
  ASSERT_EQ(p.clusters.size(), 4u);  // ceil(100 / 30)
  EXPECT_TRUE(p.isolated.empty());
  std::map<image_t, int> owner;
  for (size_t c = 0; c < p.clusters.size(); ++c) {
    // Balanced: METIS allows a few percent over n / K.
    EXPECT_LE(p.clusters[c].own.size(), 30u) << c;
    EXPECT_GE(p.clusters[c].own.size(), 20u) << c;
    for (image_t id : p.clusters[c].own) EXPECT_TRUE(owner.emplace(id, c).second) << id;
    for (image_t id : p.clusters[c].overlap) {
      EXPECT_FALSE(std::binary_search(p.clusters[c].own.begin(), p.clusters[c].own.end(), id));
    }
  }
  EXPECT_EQ(owner.size(), static_cast<size_t>(n));
  // Clusters joined by a pair share at least overlap_views images.
  std::set<std::pair<int, int>> adjacent;
  for (const ImagePairMatches& q : pairs) {
    const int a = owner.at(q.image_id1), b = owner.at(q.image_id2);
    if (a != b) adjacent.insert(std::minmax(a, b));
  }
  EXPECT_GE(adjacent.size(), 3u);  // a chain of four clusters
  for (const auto& [a, b] : adjacent) {
    EXPECT_GE(NumShared(p.clusters[a].Images(), p.clusters[b].Images()), 5u) << a << "-" << b;
  }
  // A chain's minimal cut: each of the K - 1 cuts crosses the 6 pairs over the boundary.
  EXPECT_LE(p.edge_cut, 3 * (200 + 2 * 100 + 3 * 66));
  // Deterministic.
  const ViewGraphPartition again = PartitionViewGraph(Ids(n), pairs, o);
  ASSERT_EQ(again.clusters.size(), p.clusters.size());
  for (size_t c = 0; c < p.clusters.size(); ++c) {
    EXPECT_EQ(again.clusters[c].own, p.clusters[c].own);
    EXPECT_EQ(again.clusters[c].overlap, p.clusters[c].overlap);
  }
}

TEST(ViewGraphPartition, SmallGraphIsOneClusterAndIsolatedImagesAreListed) {
  const std::vector<ImagePairMatches> pairs = ChainPairs(20, 2);
  ViewGraphPartitionOptions o;
  o.max_cluster_views = 30;
  const ViewGraphPartition p = PartitionViewGraph(Ids(22), pairs, o);
  ASSERT_EQ(p.clusters.size(), 1u);
  EXPECT_EQ(p.clusters[0].own.size(), 20u);
  EXPECT_TRUE(p.clusters[0].overlap.empty());
  EXPECT_EQ(p.isolated, (std::vector<image_t>{21, 22}));
}

// Whether `images` form one piece of the graph of `pairs` restricted to them.
bool OnePiece(const std::vector<image_t>& images, const std::vector<ImagePairMatches>& pairs) {
  const std::set<image_t> in(images.begin(), images.end());
  std::set<image_t> reached{images.front()};
  for (bool grew = true; grew;) {
    grew = false;
    for (const ImagePairMatches& q : pairs) {
      if (!in.count(q.image_id1) || !in.count(q.image_id2)) continue;
      if (reached.count(q.image_id1) != reached.count(q.image_id2)) {
        reached.insert(q.image_id1);
        reached.insert(q.image_id2);
        grew = true;
      }
    }
  }
  return reached.size() == in.size();
}

// Two lanes of a street (images 1-60 one way, 61-120 the other), each a chain, the lanes joined
// by weak pairs every 12 views: every cluster is one piece of the graph, not stretches of the
// two lanes that only the other clusters join.
TEST(ViewGraphPartition, EveryClusterIsOnePieceOfTheGraph) {
  const int n = 60;
  std::vector<ImagePairMatches> pairs = ChainPairs(n, 3);
  for (ImagePairMatches q : ChainPairs(n, 3)) {
    q.image_id1 += n;
    q.image_id2 += n;
    pairs.push_back(q);
  }
  for (int i = 1; i <= n; i += 12) {
    ImagePairMatches q;
    q.image_id1 = static_cast<image_t>(i);
    q.image_id2 = static_cast<image_t>(2 * n + 1 - i);  // the other lane runs the other way
    q.geometry.config = TwoViewConfig::kCalibrated;
    q.geometry.inlier_matches.resize(20);
    pairs.push_back(q);
  }
  for (int max_views : {20, 30, 45}) {
    ViewGraphPartitionOptions o;
    o.max_cluster_views = max_views;
    const ViewGraphPartition p = PartitionViewGraph(Ids(2 * n), pairs, o);
    ASSERT_EQ(p.clusters.size(), static_cast<size_t>((2 * n + max_views - 1) / max_views));
    for (size_t c = 0; c < p.clusters.size(); ++c) {
      EXPECT_TRUE(OnePiece(p.clusters[c].own, pairs)) << "max " << max_views << " cluster " << c;
    }
  }
}

// Cameras along a street (nearly collinear centres, where a similarity from centres alone
// leaves the rotation about the street undetermined).
Reconstruction StreetCameras(int n, uint64_t seed) {
  Reconstruction rec;
  rec.AddCamera(Camera::Create(1, CameraModelId::kPinhole, 500, 640, 480));
  Rng rng(seed);
  for (int i = 1; i <= n; ++i) {
    Image image;
    image.image_id = static_cast<image_t>(i);
    image.camera_id = 1;
    image.name = "img" + std::to_string(i);
    rec.AddImage(image);
    const Eigen::Quaterniond r(Eigen::AngleAxisd(rng.Uniform(-0.3, 0.3), Eigen::Vector3d::UnitY()));
    const Eigen::Vector3d center(0.5 * i, rng.Uniform(-0.02, 0.02), rng.Uniform(-0.02, 0.02));
    rec.RegisterImage(image.image_id, Rigid3d(r, -(r * center)));
  }
  return rec;
}

TEST(ModelAlignment, KnownSimilarityIsRecovered) {
  const Reconstruction target = StreetCameras(8, 1);
  const Sim3d target_from_source(
      2.5, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(1, -2, 3));
  const Sim3d source_from_target = target_from_source.Inverse();
  Reconstruction source = target;
  Rng rng(2);
  for (image_t id : target.RegImageIds()) {
    Rigid3d pose = source_from_target.TransformCamFromWorld(target.GetImage(id).cam_from_world);
    // Small noise, and one shared image far off (an outlier the fit must ignore).
    pose.rotation = (pose.rotation *
                     Eigen::Quaterniond(Eigen::AngleAxisd(0.002, RandomVector(&rng).normalized())))
                        .normalized();
    if (id == 3)
      pose = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX())),
                     Eigen::Vector3d(5, 5, 5));
    source.RegisterImage(id, pose);
  }
  const ModelAlignment a = AlignModelsOnSharedImages(target, source, {});
  ASSERT_TRUE(a.success) << a.reason;
  EXPECT_EQ(a.num_shared, 8u);
  EXPECT_EQ(a.num_inliers, 7u);
  EXPECT_NEAR(a.target_from_source.scale, 2.5, 0.01);
  EXPECT_LT(RotationDistanceDeg(a.target_from_source.rotation, target_from_source.rotation), 0.2);
  EXPECT_LT((a.target_from_source.translation - target_from_source.translation).norm(), 0.05);
  EXPECT_LT(a.rotation_error_deg_median, 0.3);
}

TEST(ModelAlignment, WrongOverlapIsRefused) {
  const Reconstruction target = StreetCameras(8, 3);
  // The source's shared images are other views than the target's (the same names on different
  // cameras: a wrong overlap): no similarity fits most of them.
  Reconstruction source = target;
  Rng rng(4);
  for (image_t id : target.RegImageIds()) {
    const Eigen::Quaterniond r(
        Eigen::AngleAxisd(rng.Uniform(-3, 3), RandomVector(&rng).normalized()));
    const Eigen::Vector3d c = RandomVector(&rng) * 3;
    source.RegisterImage(id, Rigid3d(r, -(r * c)));
  }
  const ModelAlignment a = AlignModelsOnSharedImages(target, source, {});
  EXPECT_FALSE(a.success);
  EXPECT_LT(a.num_inliers, 5u) << a.reason;
  EXPECT_FALSE(a.reason.empty());
  // Two shared views are too few to check a fit at all.
  Reconstruction two = target;
  for (image_t id : target.RegImageIds()) {
    if (id > 2) two.DeRegisterImage(id);
  }
  const ModelAlignment b = AlignModelsOnSharedImages(target, two, {});
  EXPECT_FALSE(b.success);
  EXPECT_EQ(b.num_shared, 2u);
}

// A 30-view walk and the options of a partitioned mapping of it (3 clusters of 10 views and
// their overlaps), on one thread.
struct WalkInClusters {
  Reconstruction gt = test::MakeWalkGroundTruth(30, 6000, 500, 640, 480, 5);
  test::SyntheticSfmInput input = test::MakeSfmInput(gt, [] {
    test::SceneNoiseOptions noise;
    noise.random_seed = 6;
    return noise;
  }());
  MappingOptions options = [this] {
    MappingOptions o = test::KnownIntrinsics(gt, MapperType::kIncremental);
    o.partition = PartitionMode::kOn;
    o.partitioned.partition.max_cluster_views = 10;
    o.num_threads = 1;
    return o;
  }();
};

// The clusters handed to a scheduler, as a distributed run does: each cluster's model written
// as a COLMAP binary model and read back (its registered images only), the merge then completed
// with the input's images. The merged model is the one the mapper makes on threads; a process
// that does not merge gets no model, its clusters mapped.
TEST(PartitionedMapper, ClustersThroughASchedulerAndCOLMAPFilesGiveTheSameModel) {
  const WalkInClusters walk;
  const test::SyntheticSfmInput& input = walk.input;
  MappingOptions o = walk.options;
  const MappingResult threads = RunMapping(input.matches, input.features, o);
  ASSERT_TRUE(threads.summary.success) << threads.summary.Brief();
  ASSERT_GE(threads.summary.partition.clusters.size(), 3u);

  test::TempDir dir;
  size_t scheduled = 0;
  MappingProcess process;
  process.clusters = [&](size_t n, const std::function<ClusterOutcome(size_t)>& map_one)
      -> std::optional<std::vector<ClusterOutcome>> {
    scheduled = n;
    std::vector<ClusterOutcome> out(n);
    for (size_t c = 0; c < n; ++c) {
      out[c] = map_one(c);
      if (out[c].model.NumRegImages() == 0) continue;
      const std::string d = dir.File("c" + std::to_string(c));
      WriteColmapBinary(d, out[c].model);
      out[c].model = ReadColmapBinary(d);
      EXPECT_LT(out[c].model.NumImages(), input.matches.image_names.size());
    }
    return out;
  };
  const MappingResult files = RunMapping(input.matches, input.features, o, process);
  EXPECT_EQ(scheduled, threads.summary.partition.clusters.size());
  ASSERT_EQ(files.models.size(), threads.models.size());
  const Reconstruction& a = threads.models[0];
  const Reconstruction& b = files.models[0];
  ASSERT_EQ(b.NumRegImages(), a.NumRegImages());
  EXPECT_EQ(b.NumPoints3D(), a.NumPoints3D());
  for (image_t id : a.RegImageIds()) {
    ASSERT_TRUE(b.GetImage(id).registered) << id;
    EXPECT_LT(b.GetImage(id).cam_from_world.rotation.angularDistance(
                  a.GetImage(id).cam_from_world.rotation),
              1e-12)
        << id;
    EXPECT_LT(
        (b.GetImage(id).cam_from_world.translation - a.GetImage(id).cam_from_world.translation)
            .norm(),
        1e-12)
        << id;
  }

  process.merges = false;
  size_t mapped = 0;
  process.clusters = [&](size_t n, const std::function<ClusterOutcome(size_t)>& map_one)
      -> std::optional<std::vector<ClusterOutcome>> {
    mapped += map_one(n - 1).entry.num_registered > 0;
    return std::nullopt;
  };
  const MappingResult share = RunMapping(input.matches, input.features, o, process);
  EXPECT_EQ(mapped, 1u);
  EXPECT_TRUE(share.models.empty());
  // Without a partition, a process that does not merge maps nothing.
  o.partition = PartitionMode::kOff;
  mapped = 0;
  EXPECT_TRUE(RunMapping(input.matches, input.features, o, process).models.empty());
  EXPECT_EQ(mapped, 0u);
}

// A cluster whose mapper gave two models (its largest split in two halves here): both are
// pieces of the merge, so the views of the smaller one are in the merged model too.
TEST(PartitionedMapper, EveryModelOfAClusterIsMerged) {
  const WalkInClusters walk;
  const test::SyntheticSfmInput& input = walk.input;
  MappingOptions o = walk.options;
  std::vector<image_t> second_half;
  MappingProcess process;
  process.clusters = [&](size_t n, const std::function<ClusterOutcome(size_t)>& map_one)
      -> std::optional<std::vector<ClusterOutcome>> {
    std::vector<ClusterOutcome> out(n);
    for (size_t c = 0; c < n; ++c) out[c] = map_one(c);
    Reconstruction& whole = out[1].model;
    const std::vector<image_t> reg = whole.RegImageIds();
    Reconstruction first = whole, second = whole;
    for (size_t k = 0; k < reg.size(); ++k) {
      if (k < reg.size() / 2) {
        second.DeRegisterImage(reg[k]);
      } else {
        first.DeRegisterImage(reg[k]);
        second_half.push_back(reg[k]);
      }
    }
    out[1].model = std::move(first);
    out[1].other_models = {std::move(second)};
    return out;
  };
  const MappingResult result = RunMapping(input.matches, input.features, o, process);
  ASSERT_TRUE(result.summary.success) << result.summary.Brief();
  ASSERT_FALSE(second_half.empty());
  bool second_merged = false;
  for (const auto& m : result.summary.partition.merges) {
    if (m.cluster == 1 && m.model == 1) second_merged = m.alignment.success;
  }
  EXPECT_TRUE(second_merged);
  const Reconstruction& merged = result.models[0];
  EXPECT_EQ(merged.NumRegImages(), 30u);
  for (image_t id : second_half) EXPECT_TRUE(merged.GetImage(id).registered) << id;
}

}  // namespace
}  // namespace mvr
