// The sparse stage's controller: reads WS/features/NAME.feat and WS/matches/matches.bin (and the
// images' EXIF for focal-length priors), maps in memory (RunMapping, or
// TriangulateWithKnownPoses against known poses; sfm/mapping.h), scores model 0 against the
// input's true cameras when it has them, and writes WS/sparse/0, 1, ... (COLMAP text models,
// largest first), WS/sparse/points.ply (model 0, coloured from the images when present; each
// model also gets its own points.ply) and WS/sparse/summary.json.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/pipeline/distributed_run.h"
#include "mvr/pipeline/workspace.h"
#include "mvr/sfm/mapping.h"

namespace mvr {

struct MapWorkspaceOptions {
  MappingOptions mapping;
  // A COLMAP model of known poses: triangulate against them instead of mapping ("" = map).
  std::string known_poses_dir;
  bool color_points = true;  // colours from the workspace's images when present
};

// Reads the workspace, maps, writes WS/sparse/ (see the file comment) and returns the summary.
// Degenerate input (no initial pair, images that never register, several pieces) is reported in
// the summary and written as far as it got; it is not an exception. No match file is an
// InputError.
MappingSummary MapWorkspace(const Workspace& ws, const MapWorkspaceOptions& options);

// The same on every rank of a distributed run (a collective call). A partitioned mapping maps
// cluster c on rank c mod size: each rank writes its cluster models to WS/sparse/clusters/C/
// (a COLMAP binary model and cluster.json with the outcome and the key, written atomically, so
// that a rerun after a killed rank keeps the finished ones: `distributed.resumable`, paths
// relative to WS/sparse), rank 0 reads the others', merges, refines and writes WS/sparse/ as
// MapWorkspace does, then removes the cluster files. Without partitioning rank 0 maps alone.
// Only rank 0's summary is the stage's (the others return an empty one).
MappingSummary MapWorkspace(const Workspace& ws, const MapWorkspaceOptions& options,
                            const DistributedRun& distributed);

// Writes models as DIR/0, DIR/1, ... (COLMAP text), DIR/points.ply and DIR/N/points.ply
// (coloured from images_dir when it is not empty and holds the images) and DIR/summary.json,
// replacing those files (file by file: other files in DIR stay; in a workspace the pipeline
// removes the models of an earlier run that this one did not write again).
void WriteSparseModels(const std::string& sparse_dir, std::vector<Reconstruction>* models,
                       const MappingSummary& summary, const std::string& images_dir);

// Point colours: the mean of the image pixels at each point's observations. Images that cannot
// be read are skipped (LogWarning). Returns the number of images read.
size_t ColorPointsFromImages(const std::string& images_dir, Reconstruction* reconstruction,
                             int num_threads = -1);

}  // namespace mvr
