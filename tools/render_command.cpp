// render: a synthetic scene file into images with complete ground truth.
#include <memory>

#include "commands.h"
#include "mvr/core/logging.h"
#include "mvr/synth/renderer.h"

namespace mvr::tools {

RunFn AddRender(CLI::App* sub) {
  struct Args {
    std::string scene, out, report_json;
    RenderOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("SCENE", a->scene,
                  "Scene file (JSON), or the name of a scene in datasets-synthetic/ (e.g. smoke)")
      ->required();
  sub->add_option("--out", a->out,
                  "Output folder (an earlier render there is replaced; other files are left alone)")
      ->required();
  sub->add_option("--seed", a->options.seed,
                  "Seed of sample jitter, sensor noise, ground-truth points")
      ->capture_default_str()
      ->check(Uint64Text());
  sub->add_option("--spp", a->options.samples_per_pixel,
                  "Samples per pixel (0 = the scene's value)")
      ->capture_default_str();
  sub->add_option("--gt-points", a->options.gt_points_per_image,
                  "Ground-truth surface points sampled per image (-1 = the scene's value)")
      ->capture_default_str();
  sub->add_option("--threads", a->options.num_threads, "Threads (-1 = all)")->capture_default_str();
  sub->add_option("--report-json", a->report_json, "Write the render report (timings) as JSON");
  return [a] {
    const std::string file = ResolveSceneFile(a->scene);
    const SceneDescription scene = LoadScene(file);
    const RenderReport r = RenderScene(scene, a->options, a->out);
    LogInfo("rendered {} images of {} ({}x{}, {} spp, {} triangles) into {}", r.num_images, r.scene,
            r.width, r.height, r.samples_per_pixel, r.num_triangles, r.out_dir);
    LogInfo(
        "{:.3f} s per image; BVH {:.3f} s, images {:.2f} s, ground truth {:.2f} s ({} points, "
        "{} observations), writing {:.2f} s, total {:.2f} s",
        r.SecondsPerImage(), r.bvh_seconds, r.render_seconds, r.ground_truth_seconds,
        r.num_points3D, r.num_observations, r.write_seconds, r.total_seconds);
    if (!a->report_json.empty()) WriteOutput(a->report_json, r.ToJson() + "\n");
    return kExitOk;
  };
}

}  // namespace mvr::tools
