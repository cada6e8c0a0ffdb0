// Internal: the one place where the stages' outputs are scored against ground truth (through
// eval/). The controllers read the truth from the workspace and pass it in memory.
#pragma once

#include "mvr/core/reconstruction.h"
#include "mvr/sfm/mapping.h"

namespace mvr::internal {

// Model 0 of the sparse stage against the true cameras: registered share, median rotation and
// centre errors, AUC at 3 degrees and, for ordered sequences, the final drift. Logs a line.
MappingGroundTruthScores ScoreSparseModel(const Reconstruction& gt, const Reconstruction& model);

}  // namespace mvr::internal
