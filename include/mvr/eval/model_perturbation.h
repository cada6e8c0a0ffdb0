// Moves a model by a known similarity and perturbs its poses by known amounts: the way to check
// that the evaluation reports exactly what was done to a model.
#pragma once

#include <cstdint>

#include "mvr/core/reconstruction.h"
#include "mvr/core/rigid3.h"

namespace mvr {

struct ModelPerturbationOptions {
  Sim3d new_from_old;               // applied first, to points and cameras
  double rotation_noise_deg = 0.0;  // each camera rotated by exactly this angle about a random axis
                                    // through its centre (the centre stays)
  double center_noise = 0.0;        // each centre moved by this distance in a random direction
                                    // (units of the model after new_from_old)
  uint64_t random_seed = 0;
  void Check() const;
};

void PerturbModel(const ModelPerturbationOptions& options, Reconstruction* reconstruction);

}  // namespace mvr
