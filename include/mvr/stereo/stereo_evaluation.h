// Scores the matchers against true disparity: this module's SGM (in a few configurations) and the
// OpenCV references side by side, on one rectified pair in memory, at one thread count, with the
// same disparity range for all. The pipeline's EvaluateStereoDataset
// (pipeline/stereo_dataset.h) reads a data set's pairs and truths and calls it per pair.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/eval/stereo_metrics.h"
#include "mvr/stereo/stereo_matcher.h"

namespace mvr {

// One configuration to run: a method and, for kSgm, its options.
struct StereoVariant {
  std::string label;
  StereoMethod method = StereoMethod::kSgm;
  SgmOptions sgm;  // kSgm only; the disparity range and threads come from the evaluation
};

// "sgm" (the given SGM options), "sgm-4" / "sgm-8" (with 4 / 8 paths), "sgm-fill" (with hole
// filling), "sgm-avx2" / "sgm-scalar" (the given options on a narrower kernel path: the same
// disparities, for speed per path), and every OpenCV method name of stereo_matcher.h. False for
// an unknown name.
bool StereoVariantFromName(const std::string& name, const SgmOptions& sgm, StereoVariant* variant);

struct StereoEvaluationOptions {
  // Empty: sgm-4, sgm-8, sgm-fill, the narrower kernel paths the CPU has (sgm-avx2 where it runs
  // AVX-512, sgm-scalar where it runs AVX2) and the OpenCV methods.
  std::vector<StereoVariant> variants;
  StereoMatchOptions match;  // disparity range, threads, OpenCV parameters
  // Use the disparity range the true disparity needs (its finite range plus a margin) instead of
  // match's; the same range for every method.
  bool range_from_truth = false;
  int repetitions = 3;  // compute_ms is the fastest of these runs
  DisparityEvaluationOptions evaluation;
  void Check() const;
};

struct StereoVariantResult {
  std::string label;
  StereoMethod method = StereoMethod::kSgm;
  DisparityMetrics metrics;
  double compute_ms = 0;  // fastest of the repetitions
};

struct StereoPairEvaluation {
  std::string left, right;
  int width = 0, height = 0;
  int min_disparity = 0, num_disparities = 0;
  std::vector<StereoVariantResult> results;  // in the order of the variants
};

struct StereoEvaluation {
  int num_threads = 1;
  std::vector<std::string> labels;
  std::vector<StereoPairEvaluation> pairs;
  // Per variant over all pairs: means of the per-pair metrics and of compute_ms.
  std::vector<StereoVariantResult> mean;
};

// The variants to run: options.variants, or the default set when it is empty.
std::vector<StereoVariant> StereoVariantsToRun(const StereoEvaluationOptions& options);

// Runs every variant on one rectified pair and scores it against the true disparity of the left
// image (non-finite where there is none); the three must have one size (InputError naming
// left_name / right_name otherwise). disparities (optional) receives each variant's disparity, in
// the order of the variants.
StereoPairEvaluation EvaluateStereoPair(const BitmapU8& left, const BitmapU8& right,
                                        const BitmapF& truth, const std::string& left_name,
                                        const std::string& right_name,
                                        const std::vector<StereoVariant>& variants,
                                        const StereoEvaluationOptions& options,
                                        std::vector<BitmapF>* disparities = nullptr);
// Fills evaluation->mean: per variant, the means of the pairs' metrics and compute_ms.
void AddStereoEvaluationMeans(StereoEvaluation* evaluation);

std::string FormatStereoEvaluation(const StereoEvaluation& evaluation);
std::string StereoEvaluationToJson(const StereoEvaluation& evaluation);

}  // namespace mvr
