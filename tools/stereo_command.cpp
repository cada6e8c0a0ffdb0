// stereo (one rectified pair, or the pipeline's stereo stage on a workspace, both with the stage's
// options) and eval-stereo.
#include <cmath>
#include <memory>

#include "commands.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/pipeline/stereo_dataset.h"
#include "mvr/stereo/stereo_pipeline.h"
#include "stage_command.h"

namespace mvr::tools {
namespace {

// eval-stereo's matcher options (the methods come from --methods): disparity range, threads,
// the SGM knobs.
struct MatchArgs {
  std::string method = "sgm";
  std::string cost = StereoCostName(SgmOptions{}.cost);
  std::string subpixel = "parabola";
  int min_disparity = 0;
  int max_disparity = 128;
  StereoMatchOptions options;
};

void AddMatchOptions(CLI::App* sub, MatchArgs* a) {
  sub->add_option("--min-disparity", a->min_disparity, "Smallest disparity searched")
      ->capture_default_str();
  sub->add_option("--max-disparity", a->max_disparity,
                  "Disparities searched: min-disparity .. max-disparity - 1 (a range from the "
                  "scene's points replaces it where the scene has them)")
      ->capture_default_str();
  sub->add_option("--threads", a->options.num_threads, "Threads (<= 0: all)")
      ->capture_default_str();
  SgmOptions& g = a->options.sgm;
  sub->add_option("--paths", g.num_paths, "SGM paths: 8 or 4")->capture_default_str();
  sub->add_option("--cost", a->cost,
                  "SGM matching cost: census9x7 | census9x7-sparse | census5x5 | ad-gradient | "
                  "census+ad-gradient")
      ->capture_default_str();
  sub->add_option("--p1", g.p1, "SGM penalty for disparity changes of 1")->capture_default_str();
  sub->add_option("--p2", g.p2, "SGM penalty for larger jumps (lowered across edges)")
      ->capture_default_str();
  sub->add_option("--uniqueness", g.uniqueness_ratio, "Uniqueness margin in percent (0: off)")
      ->capture_default_str();
  sub->add_option("--lr-max-diff", g.lr_max_diff, "Left-right check tolerance (-1: off)")
      ->capture_default_str();
  sub->add_option("--speckle-size", g.speckle_window_size, "Remove regions below this size")
      ->capture_default_str();
  sub->add_option("--subpixel", a->subpixel, "none | parabola | equiangular")
      ->capture_default_str();
  sub->add_flag("--fill-holes", g.fill_holes, "Fill invalid pixels with the background disparity");
  sub->add_flag(
      "--no-simd", [g = &g](int64_t) { g->use_simd = false; },
      "Use the scalar kernels (identical results, slower)");
  sub->add_flag(
      "--no-avx512", [g = &g](int64_t) { g->use_avx512 = false; },
      "Use the AVX2 kernels where the CPU has AVX-512 (identical results)");
}

void FinishMatchOptions(MatchArgs* a) {
  StereoMatchOptions& o = a->options;
  if (!StereoMethodFromName(a->method, &o.method)) {
    throw OptionError("method", "unknown method '" + a->method + "'");
  }
  if (!StereoCostFromName(a->cost.c_str(), &o.sgm.cost)) {
    throw OptionError("cost", "unknown cost '" + a->cost + "'");
  }
  if (a->subpixel == "none") {
    o.sgm.subpixel = SubpixelFit::kNone;
  } else if (a->subpixel == "parabola") {
    o.sgm.subpixel = SubpixelFit::kParabola;
  } else if (a->subpixel == "equiangular") {
    o.sgm.subpixel = SubpixelFit::kEquiangular;
  } else {
    throw OptionError("subpixel", "unknown fit '" + a->subpixel + "'");
  }
  if (a->max_disparity <= a->min_disparity) {
    throw OptionError("max-disparity", "must exceed min-disparity");
  }
  o.min_disparity = a->min_disparity;
  o.num_disparities = a->max_disparity - a->min_disparity;
}

}  // namespace

RunFn AddStereo(CLI::App* sub) {
  struct Args {
    ReconstructOptions options;
    std::string left, right, out, calibration_file;
    double focal = 0, baseline = 0, doffs = 0;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--left", a->left, "Left image of a rectified pair");
  sub->add_option("--right", a->right, "Right image of a rectified pair");
  sub->add_option("--out", a->out, "Output folder of the pair");
  sub->add_option("--workspace", a->options.workspace,
                  "Workspace: the pipeline's stereo stage (the pairs of stereo_pairs.txt, or "
                  "with --pairs model neighbouring pairs of the SfM model); writes WS/stereo/");
  sub->add_option("--focal", a->focal, "Focal length in pixels (pair mode; with --baseline)");
  sub->add_option("--baseline", a->baseline, "Baseline (pair mode; with --focal)");
  sub->add_option("--doffs", a->doffs, "cx_right - cx_left in pixels")->capture_default_str();
  sub->add_option("--calibration", a->calibration_file,
                  "Calibration file (Middlebury calib.txt, or focal/cx/cy/baseline/doffs lines)");
  AddStageRunOptions(sub, &a->options, /*known_intrinsics=*/false);
  auto flags = std::make_shared<StageFlags>(sub, "stereo");
  return [a, flags] {
    flags->Finish(&a->options);
    if (!a->options.workspace.empty()) {
      if (!a->left.empty() || !a->right.empty() || !a->out.empty()) {
        throw OptionError("workspace", "give either --workspace or --left/--right/--out");
      }
      a->options.named_workspace = true;
      return RunStageCommand(a->options, "stereo");
    }
    if (a->left.empty() || a->right.empty() || a->out.empty()) {
      throw OptionError("left", "pair mode needs --left, --right and --out (or --workspace)");
    }
    StereoCalibration calibration;
    if (!a->calibration_file.empty()) {
      int ndisp = 0;
      calibration = ReadStereoCalibration(a->calibration_file, &ndisp);
    } else if (a->focal > 0 || a->baseline > 0) {
      if (!(a->focal > 0 && a->baseline > 0)) {
        throw OptionError("focal", "--focal and --baseline go together (both > 0)");
      }
      calibration.focal = a->focal;
      calibration.baseline = a->baseline;
      calibration.doffs = a->doffs;
      calibration.cx = calibration.cy = std::nan("");
    }
    const StereoPairSummary s = MatchStereoPair(a->options, a->left, a->right, a->out, calibration);
    LogInfo("stereo: {} {}x{}, disparities {}..{}, {:.1f} ms, {:.1f}% valid -> {}",
            StereoMethodName(s.stats.method), s.width, s.height, s.stats.min_disparity,
            s.stats.min_disparity + s.stats.num_disparities - 1, s.stats.compute_ms,
            100 * s.stats.valid_fraction, a->out);
    return kExitOk;
  };
}

RunFn AddEvalStereo(CLI::App* sub) {
  struct Args {
    MatchArgs match;
    std::string dataset, json_out, methods, out;
    bool json = false;
    StereoEvaluationOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("DATASET_DIR", a->dataset, "stereo_pairs.txt, images/ and gt/disparity/STEM.pfm")
      ->required();
  AddMatchOptions(sub, &a->match);
  sub->add_option("--methods", a->methods,
                  "Comma-separated: sgm, sgm-4, sgm-8, sgm-fill, sgm-avx2, sgm-scalar, "
                  "opencv-sgbm, opencv-sgbm-5dir, "
                  "opencv-sgbm-hh, opencv-bm (default: all but sgm)");
  sub->add_flag("--range-from-truth", a->options.range_from_truth,
                "Search the disparities the true disparity needs instead of --max-disparity");
  sub->add_option("--repetitions", a->options.repetitions, "Runs per method (fastest counts)")
      ->capture_default_str();
  sub->add_option("--out", a->out, "Also write every method's disparity (PFM, PNG) here");
  sub->add_flag("--json", a->json, "Print JSON instead of the table");
  sub->add_option("--json-out", a->json_out, "Also write the JSON to this file");
  return [a] {
    FinishMatchOptions(&a->match);
    a->options.match = a->match.options;
    for (const std::string& name : Split(a->methods, ",")) {
      StereoVariant v;
      if (!StereoVariantFromName(Trim(name), a->options.match.sgm, &v)) {
        throw OptionError("methods", "unknown method '" + name + "'");
      }
      a->options.variants.push_back(v);
    }
    const StereoEvaluation ev = EvaluateStereoDataset(a->dataset, a->options, a->out);
    const std::string json = StereoEvaluationToJson(ev);
    WriteOutput("-", a->json ? json : FormatStereoEvaluation(ev));
    if (!a->json_out.empty()) WriteOutput(a->json_out, json);
    return kExitOk;
  };
}

}  // namespace mvr::tools
