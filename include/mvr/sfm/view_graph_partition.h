// Overlapping clusters of a view graph, for mapping a large scene cluster by cluster
// (partitioned_mapper.h): images are the vertices, verified pairs the edges, weighted by their
// inlier matches. A balanced min-cut partition (METIS, when the build has it: MVR_WITH_METIS)
// gives each image one cluster; each cluster then takes in the images of its neighbouring
// clusters that are most strongly connected to it, so that every two clusters joined by an edge
// of the graph share at least `overlap_views` images, on which their models can be aligned.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mvr/core/types.h"
#include "mvr/io/match_file.h"

namespace mvr {

struct ViewGraphPartitionOptions {
  int max_cluster_views = 80;  // clusters before the overlap: ceil(views / this) of them
  int overlap_views = 6;       // images shared by two clusters joined by a pair (at least)
  int min_num_inliers = 15;    // pairs with fewer inlier matches are no edges
  uint64_t random_seed = 0;    // METIS' seed
  void Check() const;
};

struct ViewGraphPartition {
  // Per cluster: its own images (the partition, ascending), then those it took in for the
  // overlap (ascending). Every image of the graph is the own image of exactly one cluster.
  struct Cluster {
    std::vector<image_t> own;
    std::vector<image_t> overlap;
    std::vector<image_t> Images() const;  // own and overlap, ascending
  };
  std::vector<Cluster> clusters;
  std::string method;    // "metis" or "bfs" (a breadth-first order cut in chunks, no METIS)
  int64_t edge_cut = 0;  // inlier matches of the pairs between different clusters' own images
  std::vector<image_t> isolated;  // images without an edge: in no cluster
};

// Whether this build partitions with METIS.
bool BuiltWithMetis();

// `images`: the vertices (ids); pairs between other images are ignored. Deterministic for the
// same input and seed. One cluster when the images fit into max_cluster_views.
ViewGraphPartition PartitionViewGraph(const std::vector<image_t>& images,
                                      const std::vector<ImagePairMatches>& pairs,
                                      const ViewGraphPartitionOptions& options);

}  // namespace mvr
