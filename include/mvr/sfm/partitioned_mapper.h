// The partitioned mapper: a large view graph mapped cluster by cluster, the cluster models merged.
//
//   view graph -> overlapping clusters (view_graph_partition.h) -> each cluster mapped on its own
//   (any mapper: a ClusterMapper) -> the cluster models aligned by Sim(3) on their shared images
//   (robust over the shared cameras' rotations and centres, residuals checked; a cluster that
//   does not fit is refused) in the order of a maximum spanning tree of the overlap graph ->
//   the merged poses, every track triangulated against them -> rounds of bundle adjustment,
//   filtering and re-triangulation of the whole model -> final adjustment.
//
// The mapper's cost grows faster than the number of views (each global adjustment is over all
// views registered so far); clusters bound it, and clusters are independent units of work.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/estimators/ransac.h"
#include "mvr/io/match_file.h"
#include "mvr/sfm/incremental_mapper.h"
#include "mvr/sfm/view_graph_partition.h"

namespace mvr {

struct ModelAlignmentOptions {
  // A shared image is an inlier of the similarity when its rotation is within max_rotation_deg
  // and its centre within max_center_rel of the shared centres' spread (their median distance
  // from their centroid, in the target model) of where the similarity puts them.
  double max_rotation_deg = 2.0;
  double max_center_rel = 0.1;
  int min_inliers = 3;            // shared images that fit, at least
  double min_inlier_ratio = 0.6;  // of the shared images
  uint64_t random_seed = 0;
  void Check() const;
};

struct ModelAlignment {
  bool success = false;
  std::string reason;  // why refused, for the report
  Sim3d target_from_source;
  size_t num_shared = 0;  // images registered in both models
  size_t num_inliers = 0;
  double rotation_error_deg_median = 0;  // over the inliers
  double center_error_rel_median = 0;    // of the spread, over the inliers
};

// Target_from_source from the images (by id) registered in both models.
ModelAlignment AlignModelsOnSharedImages(const Reconstruction& target, const Reconstruction& source,
                                         const ModelAlignmentOptions& options);

// The RANSAC estimator of that alignment (sample: two shared images; the local estimator is
// the least-squares fit on any number). X: the source model's cam_from_world; Y: the target
// model's, with the inlier thresholds (the residual is the larger of the two errors over their
// thresholds, so the driver's max_error is 1).
struct SharedPoseTarget {
  Rigid3d cam_from_world;
  double max_rotation_deg = 2.0;
  double max_center_error = 1.0;  // target units
};
struct SharedPoseSim3Estimator {
  using X = Rigid3d;
  using Y = SharedPoseTarget;
  using M = Sim3d;
  static constexpr int kMinNumSamples = 2;
  static void Estimate(const std::vector<X>& source, const std::vector<Y>& target,
                       std::vector<M>* models);
  static void Residuals(const std::vector<X>& source, const std::vector<Y>& target,
                        const M& target_from_source, std::vector<double>* squared_residuals);
};

struct PartitionedMapperOptions {
  ViewGraphPartitionOptions partition;
  ModelAlignmentOptions alignment;
  // The merged model's refinement: the incremental mapper's graph, triangulation, filter and
  // adjustment options (global_ba for the rounds, final_ba last).
  IncrementalMapperOptions refinement;
  int num_refinements = 3;    // (adjust, filter, re-triangulate) rounds before the final BA
  int min_image_points = 15;  // merged images left with fewer points are deregistered
  // Clusters mapped at once, each on its own thread (ClusterMapper must then be safe to call
  // concurrently; the mappers are). Peak memory grows with it: one mapper per cluster in flight.
  // 0: RunMapping makes it its number of threads (and gives each cluster's mapper an equal share
  // of them); RunPartitionedMapper maps one at a time.
  int num_parallel_clusters = 0;
  void Check() const;
};

struct PartitionedMapperReport {
  std::string method;  // of the partition
  int64_t edge_cut = 0;
  struct ClusterEntry {
    size_t num_images = 0, num_own = 0, num_overlap = 0;
    size_t num_registered = 0;  // in the cluster's largest model
    size_t num_models = 0;
    double seconds = 0;
  };
  std::vector<ClusterEntry> clusters;
  struct MergeEntry {
    int cluster = 0;
    int model = 0;             // of the cluster's models (0: its largest)
    size_t merged_before = 0;  // views of the merged model it was aligned with
    ModelAlignment alignment;
  };
  std::vector<MergeEntry> merges;  // in merge order (refused ones too)
  // The cluster the merge started from: the one whose shared views the other cluster models
  // confirm most (summed share of shared views fitting their pairwise similarities).
  int root = 0;
  double root_agreement = 0;
  size_t num_refused = 0;
  double seconds_partition = 0, seconds_clusters = 0, seconds_merge = 0, seconds_refinement = 0;
};

// Maps one cluster: `images` is the whole mapper input (every image, unregistered), `pairs` the
// cluster's pairs only. Returns models largest first, as the mappers do.
using ClusterMapper = std::function<MapperResult(const Reconstruction& images,
                                                 const std::vector<ImagePairMatches>& pairs)>;

// One cluster mapped: what the merge takes from it.
struct ClusterOutcome {
  // The cluster's largest model, without the keypoints of the images it did not register; or
  // empty (no model). A model that lacks images of the input (read back from a COLMAP model,
  // which holds the registered ones only) is completed with them, unregistered.
  Reconstruction model;
  // The cluster mapper's further models (pieces it could not join), the same way; merged like
  // the largest, each on its own shared views.
  std::vector<Reconstruction> other_models;
  PartitionedMapperReport::ClusterEntry entry;
  std::vector<std::string> messages;  // the cluster mapper's
  size_t num_registration_attempts = 0;
  size_t num_registration_failures = 0;
};

// Maps the clusters 0 .. num_clusters - 1 (map_one(c) maps cluster c; safe to call
// concurrently) and returns their outcomes by cluster. Without one, the clusters are mapped
// num_parallel_clusters at a time on threads. A caller that spreads them over processes
// (pipeline: MPI ranks) maps its share in each and gathers the others' outcomes in the process
// that merges; elsewhere it returns nullopt and RunPartitionedMapper returns no model.
using ClusterScheduler = std::function<std::optional<std::vector<ClusterOutcome>>(
    size_t num_clusters, const std::function<ClusterOutcome(size_t)>& map_one)>;

// Same input as RunIncrementalMapper. Models largest first: the merged one, then cluster models
// that could not be merged (without the images the merged model holds; smaller than
// refinement.min_model_size: dropped).
MapperResult RunPartitionedMapper(const Reconstruction& images,
                                  const std::vector<ImagePairMatches>& pairs,
                                  const PartitionedMapperOptions& options,
                                  const ClusterMapper& map_cluster, PartitionedMapperReport* report,
                                  const ClusterScheduler& schedule = {});

}  // namespace mvr
