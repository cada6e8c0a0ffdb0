// compare-models, model-convert, model-transform.
#include <memory>

#include "commands.h"
#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/eval/model_perturbation.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/io/colmap_model.h"

namespace mvr::tools {

RunFn AddCompareModels(CLI::App* sub) {
  struct Args {
    std::string gt_dir, est_dir, json_out;
    bool json = false, summary = false;
    ModelComparisonOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("GT_DIR", a->gt_dir, "Ground-truth COLMAP model (text or binary)")->required();
  sub->add_option("EST_DIR", a->est_dir, "Estimated COLMAP model (text or binary)")->required();
  sub->add_flag("--json", a->json, "Print JSON instead of the table");
  sub->add_option("--json-out", a->json_out, "Also write the JSON to this file");
  sub->add_flag("--summary", a->summary, "Leave out the per-image table");
  sub->add_flag(
      "--robust", a->options.robust_alignment,
      "Align with RANSAC over camera centres (outlier cameras do not bend the alignment)");
  sub->add_option("--robust-threshold", a->options.robust_threshold,
                  "RANSAC inlier threshold as a fraction of the scene extent")
      ->capture_default_str();
  sub->add_option("--seed", a->options.random_seed, "Seed of the robust alignment")
      ->check(Uint64Text());
  return [a] {
    const Reconstruction gt = ReadColmapModel(a->gt_dir);
    const Reconstruction est = ReadColmapModel(a->est_dir);
    const ModelComparison c = CompareModels(gt, est, a->options);
    const std::string json = ModelComparisonToJson(c);
    WriteOutput("-", a->json ? json : FormatModelComparison(c, !a->summary));
    if (!a->json_out.empty()) WriteOutput(a->json_out, json);
    return kExitOk;
  };
}

RunFn AddModelConvert(CLI::App* sub) {
  struct Args {
    std::string in, out, type = "txt";
  };
  auto a = std::make_shared<Args>();
  sub->add_option("INPUT", a->in, "COLMAP model folder (text or binary)")->required();
  sub->add_option("OUTPUT", a->out, "Output folder")->required();
  sub->add_option("--output-type", a->type, "txt or bin")
      ->check(CLI::IsMember({"txt", "bin"}))
      ->capture_default_str();
  return [a] {
    const Reconstruction rec = ReadColmapModel(a->in);
    if (a->type == "bin") {
      WriteColmapBinary(a->out, rec);
    } else {
      WriteColmapText(a->out, rec);
    }
    LogInfo("wrote {} cameras, {} images, {} points to {}", rec.NumCameras(), rec.NumRegImages(),
            rec.NumPoints3D(), a->out);
    return kExitOk;
  };
}

RunFn AddModelTransform(CLI::App* sub) {
  struct Args {
    std::string in, out;
    double scale = 1.0;
    std::vector<double> axis_angle_deg{0, 0, 0};
    std::vector<double> translation{0, 0, 0};
    ModelPerturbationOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("INPUT", a->in, "COLMAP model folder")->required();
  sub->add_option("OUTPUT", a->out, "Output folder (text model)")->required();
  sub->add_option("--scale", a->scale, "Scale of the similarity")->capture_default_str();
  sub->add_option("--rotation", a->axis_angle_deg,
                  "Rotation of the similarity as an axis-angle vector in degrees: AX AY AZ")
      ->expected(3);
  sub->add_option("--translation", a->translation, "Translation of the similarity: TX TY TZ")
      ->expected(3);
  sub->add_option("--rotation-noise-deg", a->options.rotation_noise_deg,
                  "Rotate every camera by this angle about a random axis");
  sub->add_option("--center-noise", a->options.center_noise,
                  "Move every camera centre by this distance in a random direction");
  sub->add_option("--seed", a->options.random_seed, "Seed of the perturbation")
      ->check(Uint64Text());
  return [a] {
    Reconstruction rec = ReadColmapModel(a->in);
    const Eigen::Vector3d aa(a->axis_angle_deg[0], a->axis_angle_deg[1], a->axis_angle_deg[2]);
    const double angle = aa.norm() * M_PI / 180.0;
    const Eigen::Quaterniond q = angle > 0
                                     ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, aa.normalized()))
                                     : Eigen::Quaterniond::Identity();
    a->options.new_from_old = Sim3d(
        a->scale, q, Eigen::Vector3d(a->translation[0], a->translation[1], a->translation[2]));
    PerturbModel(a->options, &rec);
    WriteColmapText(a->out, rec);
    return kExitOk;
  };
}

}  // namespace mvr::tools
