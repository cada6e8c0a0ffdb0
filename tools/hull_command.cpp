// hull (shape from silhouette: a model and masks, or the pipeline's hull stage on a workspace,
// both with the stage's options) and eval-hull (a hull mesh against the true mesh).
#include <cmath>
#include <limits>
#include <memory>

#include "commands.h"
#include "mvr/core/logging.h"
#include "mvr/pipeline/hull_controller.h"
#include "stage_command.h"

namespace mvr::tools {

RunFn AddHull(CLI::App* sub) {
  struct Args {
    HullRunOptions options;
    std::string silhouettes = "masks";
    std::string outside_image = "unknown";
    std::vector<double> bbox, clip;
    double ground_z = std::numeric_limits<double>::quiet_NaN();
    bool no_check = false;
    ReconstructOptions stage;  // --workspace, --config, --threads; the hull stage's flags
  };
  auto a = std::make_shared<Args>();
  HullRunOptions& o = a->options;
  sub->add_option("--model", o.model_dir, "COLMAP model (text or binary) with the cameras");
  sub->add_option("--masks", o.masks_dir, "Folder of masks: NAME or NAME.png, non-zero = object");
  sub->add_option("--out", o.out_dir, "Output folder (hull.ply, hull.json)");
  sub->add_option("--workspace", a->stage.workspace,
                  "Workspace: the pipeline's hull stage (sparse/0 and the input's masks); "
                  "writes WS/hull/ (instead of --model, --masks and --out)");
  sub->add_option(
      "--images", o.images_dir,
      "Images: vertex colours, and silhouettes with --silhouettes threshold|background");
  sub->add_option("--silhouettes", a->silhouettes, "Where silhouettes come from")
      ->check(CLI::IsMember({"masks", "threshold", "background"}))
      ->capture_default_str();
  sub->add_option("--threshold", o.silhouettes.threshold,
                  "threshold: grey level in [0,1]; background: colour difference in [0,1]")
      ->capture_default_str();
  sub->add_flag("--dark-object", o.silhouettes.object_is_dark,
                "threshold: the object is darker than the background");
  sub->add_option("--background", o.silhouettes.background_path,
                  "background: one background image, or a folder with one per image NAME");
  sub->add_option("--dilate", o.silhouettes.dilate_px, "Silhouette clean-up: dilate by N pixels")
      ->capture_default_str();
  sub->add_option("--erode", o.silhouettes.erode_px, "Silhouette clean-up: then erode by N pixels")
      ->capture_default_str();
  sub->add_option("--outside-image", a->outside_image,
                  "What views say outside their image: unknown (conservative) or background")
      ->check(CLI::IsMember({"unknown", "background"}))
      ->capture_default_str();
  sub->add_option("--bbox", a->bbox,
                  "Carve this box instead of the silhouettes' one: X0 Y0 Z0 X1 Y1 Z1")
      ->expected(6);
  sub->add_option("--clip", a->clip,
                  "Intersect the box with this one: X0 Y0 Z0 X1 Y1 Z1 (e.g. above the ground)")
      ->expected(6);
  sub->add_option("--ground-z", a->ground_z,
                  "The object stands on the plane z = Z: clip the box to z >= Z");
  sub->add_option("--padding", o.carving.bounding_box_padding,
                  "Margin around the silhouettes' box, fraction of its longest side")
      ->capture_default_str();
  sub->add_flag("--no-check", a->no_check,
                "Do not compare the rasterised hull with the silhouettes");
  sub->add_flag("--write-projections", o.write_projections,
                "Write OUT/projections/NAME.png: mask (red) against the rasterised hull (green)");
  sub->add_option("--truth", o.truth_mesh, "True closed mesh (PLY): scores go into hull.json");
  sub->add_option("--samples", o.evaluation.num_samples, "Surface samples per mesh for --truth")
      ->capture_default_str();
  AddStageRunOptions(sub, &a->stage, /*known_intrinsics=*/false);
  auto flags = std::make_shared<StageFlags>(sub, "hull");
  return [a, flags] {
    flags->Finish(&a->stage);
    HullRunOptions& o = a->options;
    if (!a->stage.workspace.empty()) {
      if (!o.model_dir.empty() || !o.masks_dir.empty() || !o.out_dir.empty()) {
        throw OptionError("workspace", "give either --workspace or --model/--masks/--out");
      }
      a->stage.named_workspace = true;
      return RunStageCommand(a->stage, "hull");
    }
    if (o.model_dir.empty() || o.out_dir.empty()) {
      throw OptionError("model", "give --model and --out (or --workspace)");
    }
    o.silhouettes.source = a->silhouettes == "threshold"    ? SilhouetteSource::kThreshold
                           : a->silhouettes == "background" ? SilhouetteSource::kBackground
                                                            : SilhouetteSource::kMasks;
    o.carving.outside_image =
        a->outside_image == "background" ? OutsideImage::kBackground : OutsideImage::kUnknown;
    if (!a->bbox.empty()) {
      o.carving.use_bounding_box = true;
      o.carving.bounding_box =
          Eigen::AlignedBox3d(Eigen::Vector3d(a->bbox[0], a->bbox[1], a->bbox[2]),
                              Eigen::Vector3d(a->bbox[3], a->bbox[4], a->bbox[5]));
    }
    if (!a->clip.empty() || !std::isnan(a->ground_z)) {
      const double inf = std::numeric_limits<double>::infinity();
      Eigen::AlignedBox3d clip(Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf));
      if (!a->clip.empty()) {
        clip = Eigen::AlignedBox3d(Eigen::Vector3d(a->clip[0], a->clip[1], a->clip[2]),
                                   Eigen::Vector3d(a->clip[3], a->clip[4], a->clip[5]));
      }
      if (!std::isnan(a->ground_z)) clip.min().z() = std::max(clip.min().z(), a->ground_z);
      o.carving.use_clip_box = true;
      o.carving.clip_box = clip;
    }
    o.check_silhouettes = !a->no_check || o.write_projections;
    const HullRunSummary s = MakeHull(a->stage, o);
    WriteOutput("-", FormatHullRunSummary(s));
    LogInfo("wrote {} and {}", s.ply_path, s.json_path);
    return s.carving.empty ? kExitFailed : kExitOk;
  };
}

RunFn AddEvalHull(CLI::App* sub) {
  struct Args {
    std::string hull, truth, hull_json, json_out;
    bool json = false;
    MeshComparisonOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--hull", a->hull, "Hull mesh (PLY)")->required();
  sub->add_option("--truth", a->truth, "True closed mesh (PLY)")->required();
  sub->add_option("--hull-json", a->hull_json,
                  "hull.json of the run: its voxel size sets the IoU grid and the tolerance");
  sub->add_option("--voxel-size", a->options.voxel_size,
                  "IoU grid spacing (overrides --hull-json)");
  sub->add_option("--resolution", a->options.resolution,
                  "IoU grid voxels along the longest side when no voxel size is known")
      ->capture_default_str();
  sub->add_option("--samples", a->options.num_samples, "Surface samples per mesh")
      ->capture_default_str();
  sub->add_option("--seed", a->options.random_seed, "Seed of the surface sampling")
      ->check(Uint64Text());
  sub->add_option("--threads", a->options.num_threads, "Threads (<= 0: all)");
  sub->add_flag("--json", a->json, "Print JSON instead of the table");
  sub->add_option("--json-out", a->json_out, "Also write the JSON to this file");
  return [a] {
    const MeshComparison c = EvaluateHullFiles(a->hull, a->truth, a->hull_json, a->options);
    const std::string json = MeshComparisonToJson(c);
    WriteOutput("-", a->json ? json + "\n" : FormatMeshComparison(c));
    if (!a->json_out.empty()) WriteOutput(a->json_out, json + "\n");
    return kExitOk;
  };
}

}  // namespace mvr::tools
