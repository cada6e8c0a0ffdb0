// map: the sfm stage on a workspace (features + matches -> sparse models).
#include <memory>

#include "commands.h"
#include "mvr/core/string_util.h"
#include "mvr/sfm/mapping.h"

namespace mvr::tools {

RunFn AddMap(CLI::App* sub) {
  struct Args {
    std::string workspace, camera_params;
    MappingOptions options;
    bool no_loop_closing = false;
    bool multiple_cameras = false;
    std::string local_ba = "new-image";
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--workspace", a->workspace,
                  "Workspace with features/ and matches/matches.bin; writes sparse/")
      ->required();
  sub->add_option("--camera-model", a->options.camera.model,
                  "COLMAP camera model: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV")
      ->capture_default_str();
  sub->add_option("--camera-params", a->camera_params,
                  "Known intrinsics in COLMAP's parameter order, comma-separated (default: "
                  "estimated from the image size and refined)");
  sub->add_flag("--refine-intrinsics", a->options.camera.refine_intrinsics,
                "Refine given intrinsics too (focal length and distortion)");
  sub->add_flag("--refine-principal-point", a->options.camera.refine_principal_point,
                "Also refine the principal point when intrinsics are refined");
  sub->add_flag("--camera-per-image", a->multiple_cameras,
                "One camera per image instead of one shared camera");
  sub->add_flag("--no-loop-closing", a->no_loop_closing,
                "Ignore loop pairs (images far apart in sequence): a purely sequential mapper");
  sub->add_option("--loop-min-gap", a->options.mapper.graph.loop_min_sequence_gap,
                  "Pairs whose images are at least this far apart in sequence are loop pairs")
      ->capture_default_str();
  sub->add_option("--local-ba", a->local_ba,
                  "Local bundle adjustment after each image: local-images (the new image and its "
                  "neighbours with all their points) or new-image (the new image and its points)")
      ->check(CLI::IsMember({"local-images", "new-image"}))
      ->capture_default_str();
  sub->add_option("--threads", a->options.num_threads, "Threads (<= 0: all)")
      ->capture_default_str();
  sub->add_option("--seed", a->options.random_seed, "Random seed")->capture_default_str();
  return [a] {
    if (!a->camera_params.empty()) {
      double v;
      for (const std::string& token : Split(a->camera_params, ", \t")) {
        if (!ParseDouble(token, &v)) {
          throw OptionError("--camera-params", "'" + token + "' is not a number");
        }
        a->options.camera.params.push_back(v);
      }
    }
    a->options.camera.single_camera = !a->multiple_cameras;
    a->options.loop_closing = !a->no_loop_closing;
    a->options.mapper.local_ba_mode = a->local_ba == "new-image"
                                          ? IncrementalMapperOptions::LocalBAMode::kNewImage
                                          : IncrementalMapperOptions::LocalBAMode::kLocalImages;
    const MappingSummary summary = MapWorkspace(a->workspace, a->options);
    return summary.success ? kExitOk : kExitFailed;
  };
}

}  // namespace mvr::tools
