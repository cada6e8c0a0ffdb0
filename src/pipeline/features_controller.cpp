#include "mvr/pipeline/features_controller.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/progress.h"
#include "mvr/core/timer.h"
#include "mvr/features/batch.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_features.h"
#include "mvr/io/feature_file.h"

namespace fs = std::filesystem;

namespace mvr {

void FeatureExtractionOptions::Check() const {
  features.Check();
}

std::string FeatureExtractionReport::Summary() const {
  std::ostringstream s;
  s << num_succeeded << " images, " << num_keypoints << " keypoints";
  if (num_succeeded > 0) s << " (" << num_keypoints / num_succeeded << " per image)";
  s << ", " << num_failed << " failed, " << seconds << " s";
  return s.str();
}

FeatureExtractionReport ExtractWorkspaceFeatures(const Workspace& ws,
                                                 const FeatureExtractionOptions& options) {
  options.Check();
  Timer timer;
  const std::string images_dir = ws.ImagesDir();
  std::vector<std::string> unreadable;
  const std::vector<std::string> names = ListImageFiles(images_dir, &unreadable);
  fs::create_directories(ws.FeaturesDir());
  FeatureOptions per_image = options.features;
  per_image.num_threads = 1;
  FeatureExtractionReport report;
  report.images.resize(names.size());
  Progress progress("features", names.size());
  ParallelFor(
      0, static_cast<int64_t>(names.size()),
      [&](int64_t i) {
        ImageFeatureResult& r = report.images[i];
        r.name = names[i];
        try {
          const BitmapU8 gray = ReadBitmap(images_dir + "/" + r.name, 1, options.max_image_pixels);
          Timer t;
          const FeatureSet f = ExtractFeatures(gray, per_image);
          r.seconds = t.ElapsedSeconds();
          r.num_keypoints = static_cast<int>(f.keypoints.size());
          WriteFeatureFile(ws.FeaturePath(r.name), f);
          if (!options.export_colmap_dir.empty()) {
            WriteColmapFeatureText(options.export_colmap_dir + "/" + r.name + ".txt", f);
          }
          if (r.name == options.debug_image) {
            const BitmapU8 rgb = ReadBitmap(images_dir + "/" + r.name, 3, options.max_image_pixels);
            const std::string picture = ws.FeatureDebugPath(r.name);
            WriteBitmap(picture, DrawKeypoints(rgb, f.keypoints, kDefaultMaxDrawnKeypoints));
            const nlohmann::json info = {
                {"image", r.name},
                {"keypoints", f.keypoints.size()},
                {"drawn_keypoints",
                 std::min<size_t>(f.keypoints.size(), kDefaultMaxDrawnKeypoints)}};
            WriteStringAtomic(Workspace::DebugPictureInfoPath(picture), info.dump(2) + "\n");
          }
          r.success = true;
        } catch (const WriteError& e) {
          // Not a bad image: the stage cannot finish (see below).
          r.success = false;
          r.error = e.what();
          r.write_failed = true;
        } catch (const std::exception& e) {
          r.success = false;
          r.error = e.what();
          LogWarning("features: skipping image {}: {}", r.name, e.what());
        }
        progress.Advance();
      },
      options.num_threads);
  progress.Done();
  // A stage is done only when every image that could be read has its feature file.
  size_t num_unwritten = 0;
  const ImageFeatureResult* first_unwritten = nullptr;
  for (const ImageFeatureResult& r : report.images) {
    if (!r.write_failed) continue;
    if (!first_unwritten) first_unwritten = &r;
    ++num_unwritten;
  }
  if (first_unwritten) {
    throw Error(fmt::format("features: the outputs of {} of {} images could not be written: {}",
                            num_unwritten, names.size(), first_unwritten->error));
  }
  for (const std::string& entry : unreadable) {
    ImageFeatureResult r;
    r.name = entry.substr(0, entry.find(": "));
    r.error = "unreadable folder entry: " + entry.substr(entry.find(": ") + 2);
    LogWarning("features: skipping {}: {}", (fs::path(images_dir) / r.name).string(), r.error);
    report.images.push_back(r);
  }
  for (const ImageFeatureResult& r : report.images) {
    if (r.success) {
      ++report.num_succeeded;
      report.num_keypoints += r.num_keypoints;
    } else {
      ++report.num_failed;
    }
  }
  if (!options.debug_image.empty() &&
      std::find(names.begin(), names.end(), options.debug_image) == names.end()) {
    LogWarning("features: --debug-image {} is not an image of {}", options.debug_image, images_dir);
  }
  report.seconds = timer.ElapsedSeconds();
  return report;
}

}  // namespace mvr
