// Internal: the one place where the stages' outputs are scored against ground truth (through
// eval/). The controllers read the truth from the workspace and pass it in memory.
#pragma once

#include <string>

#include "mvr/core/reconstruction.h"
#include "mvr/eval/mesh_metrics.h"
#include "mvr/io/ply.h"
#include "mvr/pipeline/hull_controller.h"
#include "mvr/sfm/mapping.h"

namespace mvr::internal {

// Model 0 of the sparse stage against the true cameras: registered share, median rotation and
// centre errors, AUC at 3 degrees and, for ordered sequences, the final drift. Logs a line.
MappingGroundTruthScores ScoreSparseModel(const Reconstruction& gt, const Reconstruction& model);

// The hull against the true mesh (in the hull's frame). False, with *warning set (and logged),
// when either mesh has no faces.
bool ScoreHull(const PlyData& hull, const TruthMesh& truth, const MeshComparisonOptions& options,
               MeshComparison* comparison, std::string* warning);

// The true mesh (in the ground truth's frame) brought into the frame of `model` by the similarity
// that aligns the model's cameras with the true ones. False when they cannot be aligned.
bool TruthMeshInModelFrame(const Reconstruction& gt, const Reconstruction& model, PlyData mesh,
                           PlyData* in_model_frame);

}  // namespace mvr::internal
