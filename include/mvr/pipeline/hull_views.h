// The hull stage's input read from files: the registered images of a model as hull views, their
// silhouettes from mask files or from the image files (hull/silhouette.h computes them in
// memory).
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/hull/silhouette.h"
#include "mvr/hull/visual_hull.h"

namespace mvr {

// masks_dir/NAME if it exists, else masks_dir/NAME.png if it exists, else "".
std::string FindMaskPath(const std::string& masks_dir, const std::string& image_name);

// The registered images of a model as hull views (in image id order). Silhouettes come from
// masks_dir (kMasks) or from images_dir (kThreshold, kBackground). An image without a mask (or
// without an image file) is skipped with a warning (appended to *warnings); a mask or image whose
// size differs from its camera's throws InputError naming the file.
std::vector<HullView> LoadHullViews(const Reconstruction& model, const std::string& masks_dir,
                                    const std::string& images_dir, const SilhouetteOptions& options,
                                    std::vector<std::string>* warnings, int num_threads = -1);

}  // namespace mvr
