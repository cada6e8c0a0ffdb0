#include "mvr/pipeline/hull_views.h"

#include <filesystem>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/progress.h"
#include "mvr/io/bitmap_io.h"

namespace fs = std::filesystem;

namespace mvr {

std::string FindMaskPath(const std::string& masks_dir, const std::string& image_name) {
  const fs::path exact = fs::path(masks_dir) / image_name;
  std::error_code ec;
  if (fs::is_regular_file(exact, ec)) return exact.string();
  const fs::path png = fs::path(masks_dir) / (image_name + ".png");
  if (fs::is_regular_file(png, ec)) return png.string();
  return "";
}

std::vector<HullView> LoadHullViews(const Reconstruction& model, const std::string& masks_dir,
                                    const std::string& images_dir, const SilhouetteOptions& options,
                                    std::vector<std::string>* warnings, int num_threads) {
  options.Check();
  const bool from_masks = options.source == SilhouetteSource::kMasks;
  MVR_CHECK_OPTION(!from_masks || !masks_dir.empty(), "masks_dir", "needed for mask silhouettes");
  MVR_CHECK_OPTION(from_masks || !images_dir.empty(), "images_dir",
                   "needed to extract silhouettes from the images");
  const std::vector<image_t> ids = model.RegImageIds();
  std::vector<HullView> views(ids.size());
  std::vector<std::string> skipped(ids.size());
  BitmapU8 shared_background;
  bool per_image_background = false;
  if (options.source == SilhouetteSource::kBackground) {
    per_image_background = fs::is_directory(options.background_path);
    if (!per_image_background) shared_background = ReadBitmap(options.background_path, 3);
  }
  auto check_size = [](const std::string& path, const BitmapU8& bitmap, const Camera& cam,
                       const std::string& name) {
    if (bitmap.width != cam.width || bitmap.height != cam.height) {
      throw InputError(path, 0, "size",
                       fmt::format("is {}x{} but the camera of image {} is {}x{}", bitmap.width,
                                   bitmap.height, name, cam.width, cam.height));
    }
  };
  Progress progress("silhouettes", ids.size());
  ParallelFor(
      0, static_cast<int64_t>(ids.size()),
      [&](int64_t i) {
        struct Advance {
          Progress& p;
          ~Advance() { p.Advance(); }
        } advance{progress};
        const Image& image = model.GetImage(ids[i]);
        const Camera& cam = model.GetCamera(image.camera_id);
        HullView& view = views[i];
        view.name = image.name;
        view.camera = cam;
        view.cam_from_world = image.cam_from_world;
        if (from_masks) {
          const std::string path = FindMaskPath(masks_dir, image.name);
          if (path.empty()) {
            skipped[i] =
                fmt::format("no mask for image {} in {}: view skipped", image.name, masks_dir);
            return;
          }
          view.silhouette = ReadBitmap(path, 1);
          check_size(path, view.silhouette, cam, image.name);
          if (options.dilate_px > 0 || options.erode_px > 0)
            CleanSilhouette(options.dilate_px, options.erode_px, &view.silhouette);
          return;
        }
        const std::string path = (fs::path(images_dir) / image.name).string();
        std::error_code ec;
        if (!fs::is_regular_file(path, ec)) {
          skipped[i] = fmt::format("no image file {}: view skipped", path);
          return;
        }
        const BitmapU8 rgb = ReadBitmap(path, 3);
        check_size(path, rgb, cam, image.name);
        if (options.source == SilhouetteSource::kThreshold) {
          view.silhouette = ThresholdSilhouette(rgb, options.threshold, options.object_is_dark);
        } else {
          BitmapU8 background = shared_background;
          std::string bg_path = options.background_path;
          if (per_image_background) {
            bg_path = (fs::path(options.background_path) / image.name).string();
            background = ReadBitmap(bg_path, 3);
          }
          check_size(bg_path, background, cam, image.name);
          view.silhouette = BackgroundSilhouette(rgb, background, options.threshold);
        }
        CleanSilhouette(options.dilate_px, options.erode_px, &view.silhouette);
      },
      num_threads);
  progress.Done();
  std::vector<HullView> out;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (!skipped[i].empty()) {
      LogWarning("{}", skipped[i]);
      if (warnings) warnings->push_back(skipped[i]);
      continue;
    }
    out.push_back(std::move(views[i]));
  }
  return out;
}

}  // namespace mvr
