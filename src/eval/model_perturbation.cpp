#include "mvr/eval/model_perturbation.h"

#include <cmath>

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {
namespace {

Eigen::Vector3d RandomUnitVector(Rng* rng) {
  while (true) {
    const Eigen::Vector3d v(rng->Normal(), rng->Normal(), rng->Normal());
    const double n = v.norm();
    if (n > 1e-6) return v / n;
  }
}

}  // namespace

void ModelPerturbationOptions::Check() const {
  MVR_CHECK_OPTION(new_from_old.scale > 0 && std::isfinite(new_from_old.scale), "scale",
                   "must be a positive number");
  MVR_CHECK_OPTION(rotation_noise_deg >= 0, "rotation_noise_deg", "must be >= 0");
  MVR_CHECK_OPTION(center_noise >= 0, "center_noise", "must be >= 0");
}

void PerturbModel(const ModelPerturbationOptions& options, Reconstruction* rec) {
  options.Check();
  rec->Transform(options.new_from_old);
  Rng rng(options.random_seed);
  const double angle = options.rotation_noise_deg * M_PI / 180.0;
  for (image_t id : rec->RegImageIds()) {
    Image& image = rec->GetImage(id);
    Eigen::Vector3d center = image.ProjectionCenter();
    Eigen::Quaterniond r = image.cam_from_world.rotation;
    if (angle > 0) {
      r = Eigen::Quaterniond(Eigen::AngleAxisd(angle, RandomUnitVector(&rng))) * r;
      r.normalize();
    }
    if (options.center_noise > 0) center += options.center_noise * RandomUnitVector(&rng);
    image.cam_from_world = Rigid3d(r, -(r * center));
  }
}

}  // namespace mvr
