// Shared set-up of the sfm component tests: a synthetic input, the mapper's starting model and
// correspondence graph, and helpers to register images at their true poses.
#pragma once

#include "mvr/sfm/correspondence_graph.h"
#include "mvr/sfm/mapping.h"
#include "sfm_test_scenes.h"

namespace mvr::test {

struct GraphFixture {
  SyntheticSfmInput input;
  Reconstruction rec;  // cameras (true intrinsics) and unregistered images with keypoints
  CorrespondenceGraph graph;

  explicit GraphFixture(const Reconstruction& gt, const SceneNoiseOptions& noise = {},
                        const CorrespondenceGraphOptions& graph_options = {}) {
    input = MakeSfmInput(gt, noise);
    CameraOptions camera;
    const Camera& c = gt.Cameras().begin()->second;
    camera.model = c.ModelName();
    camera.params = c.params;
    rec = MakeMappingInput(input.matches, input.features, camera);
    std::vector<uint32_t> counts;
    for (const FeatureSet& f : input.features) counts.push_back(f.keypoints.size());
    graph.Build(counts, input.matches.pairs, graph_options);
  }

  void RegisterAtTruth(image_t id) { rec.RegisterImage(id, input.gt.GetImage(id).cam_from_world); }
};

}  // namespace mvr::test
