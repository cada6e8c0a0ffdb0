// Scores the stereo matchers (stereo/stereo_evaluation.h) on every pair of a data set in the
// synth module's layout:
//   DATASET/stereo_pairs.txt        "LEFT_NAME RIGHT_NAME [BASELINE]"
//   DATASET/images/NAME             the rectified images
//   DATASET/gt/disparity/STEM.pfm   true disparity of the left image (STEM = LEFT_NAME without
//                                   extension), non-finite where there is none
#pragma once

#include <string>

#include "mvr/stereo/stereo_evaluation.h"

namespace mvr {

// output_dir, if set, receives OUT/STEM/LABEL.pfm and .png (each variant's disparity and its
// colour map). Throws InputError naming the file that is missing, unreadable or of the wrong size.
StereoEvaluation EvaluateStereoDataset(const std::string& dataset_dir,
                                       const StereoEvaluationOptions& options,
                                       const std::string& output_dir = "");

}  // namespace mvr
