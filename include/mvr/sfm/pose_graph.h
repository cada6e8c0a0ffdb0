// Pose-graph optimisation over Sim(3): camera poses as similarities cam_from_world (rotation,
// translation and scale, so that the scale drift of a monocular model can be corrected), edges
// as measured relative similarities a_from_b. Used by loop closing to spread the correction of a
// loop over the images between its two ends.
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

#include "mvr/core/rigid3.h"
#include "mvr/core/types.h"

namespace mvr {

struct PoseGraphEdge {
  image_t image_id_a = kInvalidImageId;
  image_t image_id_b = kInvalidImageId;
  Sim3d a_from_b;  // measured cam_a_from_cam_b
  double weight = 1.0;
};

struct PoseGraphOptions {
  int max_num_iterations = 100;
  // Translation residuals are divided by this length (scene units; <= 0: the median length of
  // the measured translations), so that they weigh like the rotation residuals in radians.
  double translation_scale = 0.0;
  int num_threads = -1;
  void Check() const;
};

struct PoseGraphSummary {
  bool success = false;
  std::string message;
  int num_iterations = 0;
  double seconds = 0.0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  size_t num_nodes = 0;
  size_t num_edges = 0;
};

// Optimises the poses in place (cams_from_world: Sim(3) cam_from_world per image); images in
// `fixed` are held. Nodes without an edge are left as they are. On failure the poses are
// unchanged.
PoseGraphSummary OptimizeSim3PoseGraph(const std::vector<PoseGraphEdge>& edges,
                                       const std::set<image_t>& fixed,
                                       const PoseGraphOptions& options,
                                       std::map<image_t, Sim3d>* cams_from_world);

}  // namespace mvr
