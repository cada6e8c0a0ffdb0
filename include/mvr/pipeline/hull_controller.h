// The hull stage's controller: cameras from a COLMAP model, silhouettes from masks or images,
// the hull built in memory (hull/run_hull.h), OUT/hull.ply and OUT/hull.json written atomically,
// and - when a true mesh is given - the scores against it (eval/mesh_metrics.h).
#pragma once

#include <string>

#include "mvr/eval/mesh_metrics.h"
#include "mvr/hull/run_hull.h"
#include "mvr/io/ply.h"

namespace mvr {

// The hull's options with where it reads and writes.
struct HullRunOptions : HullOptions {
  std::string model_dir;             // COLMAP model (text or binary): cameras and registered images
  std::string masks_dir;             // masks/NAME or masks/NAME.png (SilhouetteSource::kMasks)
  std::string images_dir;            // images: for colours, and for extracted silhouettes
  std::string out_dir;               // receives hull.ply and hull.json
  std::string truth_mesh;            // optional closed true mesh file: scores go into hull.json
  MeshComparisonOptions evaluation;  // voxel_size 0: the carving's voxel
  void Check() const;
};

// A true mesh in the frame of the model, and where it came from (hull.json's truth_mesh).
struct TruthMesh {
  PlyData mesh;
  std::string source;
};

// Runs the stage and writes out_dir/hull.ply (binary) and out_dir/hull.json atomically. The
// hull is scored against `truth` when given, else against options.truth_mesh when set.
HullRunSummary RunHull(const HullRunOptions& options, const TruthMesh* truth = nullptr);
std::string HullRunSummaryToJson(const HullRunSummary& summary, const HullRunOptions& options,
                                 const std::string& truth_source);

// Scores a hull mesh file against a true mesh file. If hull_json (a hull.json) is given, the IoU
// grid spacing and the containment tolerance use its voxel size (unless options.voxel_size > 0).
MeshComparison EvaluateHullFiles(const std::string& hull_ply, const std::string& truth_ply,
                                 const std::string& hull_json, MeshComparisonOptions options);

}  // namespace mvr
