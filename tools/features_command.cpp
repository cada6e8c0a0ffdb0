// features (the pipeline's features stage), eval-features.
#include <memory>

#include "commands.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/io/line_reader.h"
#include "mvr/pipeline/feature_evaluation.h"
#include "stage_command.h"

namespace mvr::tools {
namespace {

// The extraction options every features command shares.
void AddFeatureOptions(CLI::App* sub, FeatureOptions* o) {
  sub->add_option("--detector", o->detector, "harris, sift (ours) or opencv-sift (cv::SIFT)")
      ->check(CLI::IsMember({"harris", "sift", "opencv-sift"}))
      ->capture_default_str();
  sub->add_option("--max-features", o->max_features,
                  "Feature budget per image (strongest, spread over the image); <= 0: all")
      ->capture_default_str();
  sub->add_option("--max-image-size", o->max_image_size,
                  "Longer side above which images are scaled down for extraction; <= 0: never")
      ->capture_default_str();
  sub->add_option("--num-octaves", o->num_octaves, "SIFT octaves (<= 0: as many as OpenCV)")
      ->capture_default_str();
  sub->add_option("--octave-resolution", o->octave_resolution, "SIFT DoG levels per octave")
      ->capture_default_str();
  sub->add_option("--first-octave", o->first_octave, "-1: upsample the image first, 0: don't")
      ->capture_default_str();
  sub->add_option("--peak-threshold", o->peak_threshold,
                  "SIFT peak threshold, COLMAP/VLFeat semantics (= OpenCV contrastThreshold / "
                  "octave resolution)")
      ->capture_default_str();
  sub->add_option("--edge-threshold", o->edge_threshold, "SIFT edge threshold")
      ->capture_default_str();
  sub->add_option("--max-orientations", o->max_orientations, "Orientations per detection")
      ->capture_default_str();
  sub->add_flag("--root-sift", o->root_sift, "RootSIFT normalisation");
  sub->add_flag("--upright", o->upright, "No orientation (0 for every keypoint)");
  sub->add_option("--harris-response", o->harris_response, "harris or shi-tomasi")
      ->capture_default_str();
}

}  // namespace

RunFn AddFeatures(CLI::App* sub) {
  auto o = std::make_shared<ReconstructOptions>();
  sub->add_option("--images", o->input,
                  "Folder of input images (or a dataset folder holding images/), as the INPUT of "
                  "reconstruct")
      ->required();
  sub->add_option("--out", o->workspace, "Workspace: writes WORKSPACE/features/NAME.feat")
      ->required();
  AddStageRunOptions(sub, o.get(), /*known_intrinsics=*/false);
  auto flags = std::make_shared<StageFlags>(sub, "features");
  return [o, flags] {
    flags->Finish(o.get());
    return RunStageCommand(*o, "features");
  };
}

RunFn AddEvalFeatures(CLI::App* sub) {
  struct Args {
    std::string dataset, pairs_file, json_out, detectors = "sift,opencv-sift,harris";
    bool json = false;
    FeatureEvaluationOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("DATASET_DIR", a->dataset, "Rendered dataset (images/, gt/, gt/depth/)")
      ->required();
  sub->add_option("--detectors", a->detectors,
                  "Comma-separated backends: sift, opencv-sift, harris, colmap (runs COLMAP's "
                  "CPU SIFT)")
      ->capture_default_str();
  sub->add_option("--pairs", a->pairs_file,
                  "File of image pairs 'NAME1 NAME2' per line "
                  "(default: consecutive images)");
  sub->add_option("--pair-step", a->options.pair_step, "Default pairs are (i, i + step)")
      ->capture_default_str();
  sub->add_option("--max-pairs", a->options.max_pairs, "At most this many pairs (<= 0: all)");
  sub->add_option("--eps", a->options.metrics.max_error_px,
                  "Transfer error of a repeated keypoint or correct match, pixels")
      ->capture_default_str();
  sub->add_option("--ratio", a->options.metrics.ratio, "Ratio test of the matching")
      ->capture_default_str();
  sub->add_option("--colmap-threads", a->options.colmap_threads,
                  "SiftExtraction.num_threads of the colmap entry")
      ->capture_default_str();
  sub->add_flag("--json", a->json, "Print JSON instead of the table");
  sub->add_option("--json-out", a->json_out, "Also write the JSON to this file");
  AddFeatureOptions(sub, &a->options.features);
  return [a] {
    a->options.detectors = Split(a->detectors, ",");
    if (!a->pairs_file.empty()) {
      LineReader reader(a->pairs_file);
      std::string line;
      while (reader.NextData(&line)) {
        const std::vector<std::string> t = Split(line, " \t");
        if (t.size() < 2) {
          throw InputError(a->pairs_file, reader.line_number(), "pair", "expected NAME1 NAME2");
        }
        a->options.pairs.emplace_back(t[0], t[1]);
      }
    }
    const FeatureEvaluation e = EvaluateFeatureDetectors(a->dataset, a->options);
    const std::string json = e.ToJson();
    WriteOutput("-", a->json ? json : e.ToTable());
    if (!a->json_out.empty()) WriteOutput(a->json_out, json);
    return kExitOk;
  };
}

}  // namespace mvr::tools
