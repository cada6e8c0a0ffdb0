#include "mvr/hull/silhouette.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/progress.h"
#include "mvr/io/bitmap_io.h"

namespace fs = std::filesystem;

namespace mvr {

void SilhouetteOptions::Check() const {
  MVR_CHECK_OPTION(threshold >= 0 && threshold <= 1, "threshold", "must be in [0, 1]");
  MVR_CHECK_OPTION(dilate_px >= 0 && dilate_px <= 1000, "dilate_px", "must be in [0, 1000]");
  MVR_CHECK_OPTION(erode_px >= 0 && erode_px <= 1000, "erode_px", "must be in [0, 1000]");
  MVR_CHECK_OPTION(source != SilhouetteSource::kBackground || !background_path.empty(),
                   "background_path", "background subtraction needs a background image or folder");
}

BitmapU8 ThresholdSilhouette(const BitmapU8& image, double threshold, bool object_is_dark) {
  MVR_CHECK(image.channels == 1 || image.channels == 3);
  BitmapU8 mask(image.width, image.height, 1, 0);
  const size_t n = static_cast<size_t>(image.width) * image.height;
  for (size_t i = 0; i < n; ++i) {
    double grey;
    if (image.channels == 1) {
      grey = image.data[i] / 255.0;
    } else {
      const uint8_t* p = image.data.data() + 3 * i;  // RGB
      grey = (0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]) / 255.0;
    }
    const bool object = object_is_dark ? grey < threshold : grey > threshold;
    mask.data[i] = object ? 255 : 0;
  }
  return mask;
}

BitmapU8 BackgroundSilhouette(const BitmapU8& image, const BitmapU8& background, double threshold) {
  MVR_CHECK(image.width == background.width && image.height == background.height &&
            image.channels == background.channels);
  BitmapU8 mask(image.width, image.height, 1, 0);
  const size_t n = static_cast<size_t>(image.width) * image.height;
  const int c = image.channels;
  for (size_t i = 0; i < n; ++i) {
    int diff = 0;
    for (int k = 0; k < c; ++k)
      diff = std::max(diff, std::abs(int(image.data[c * i + k]) - int(background.data[c * i + k])));
    mask.data[i] = diff / 255.0 > threshold ? 255 : 0;
  }
  return mask;
}

void CleanSilhouette(int dilate_px, int erode_px, BitmapU8* mask) {
  MVR_CHECK(mask->channels == 1);
  cv::Mat m(mask->height, mask->width, CV_8U, mask->data.data());
  cv::threshold(m, m, 0, 255, cv::THRESH_BINARY);
  if (dilate_px > 0) {
    const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                                   cv::Size(2 * dilate_px + 1, 2 * dilate_px + 1));
    cv::dilate(m, m, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  if (erode_px > 0) {
    const cv::Mat disc =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * erode_px + 1, 2 * erode_px + 1));
    // Outside the image counts as object so that an object touching the border is not eaten.
    cv::erode(m, m, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  }
}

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
