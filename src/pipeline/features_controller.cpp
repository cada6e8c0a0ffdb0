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
#include "mvr/pipeline/stage.h"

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

namespace {

nlohmann::json ResultToJson(const ImageFeatureResult& r) {
  return {{"name", r.name},
          {"success", r.success},
          {"error", r.error},
          {"write_failed", r.write_failed},
          {"num_keypoints", r.num_keypoints},
          {"seconds", r.seconds}};
}

ImageFeatureResult ResultFromJson(const nlohmann::json& j) {
  ImageFeatureResult r;
  r.name = j.at("name");
  r.success = j.at("success");
  r.error = j.at("error");
  r.write_failed = j.at("write_failed");
  r.num_keypoints = j.at("num_keypoints");
  r.seconds = j.at("seconds");
  return r;
}

}  // namespace

FeatureExtractionReport ExtractWorkspaceFeatures(const Workspace& ws,
                                                 const FeatureExtractionOptions& options,
                                                 const Communicator* communicator) {
  options.Check();
  Timer timer;
  const Communicator single;
  const Communicator& comm = communicator ? *communicator : single;
  const std::string images_dir = ws.ImagesDir();
  std::vector<std::string> unreadable;
  const std::vector<std::string> names = ListImageFiles(images_dir, &unreadable);
  FeatureOptions per_image = options.features;
  per_image.num_threads = 1;
  FeatureExtractionReport report;
  report.images.resize(names.size());
  // This rank's images: every size-th from its rank on (all of them in one process).
  std::vector<size_t> mine;
  for (size_t i = comm.rank(); i < names.size(); i += comm.size()) mine.push_back(i);
  const bool keep_finished = options.export_colmap_dir.empty();
  try {
    fs::create_directories(ws.FeaturesDir());
  } catch (const fs::filesystem_error& e) {
    // Each image's write then fails and names the folder (and the other ranks go on).
    LogDebug("features: {}", e.what());
  }
  {
    Progress progress("features", mine.size());
    ParallelFor(
        0, static_cast<int64_t>(mine.size()),
        [&](int64_t k) {
          ImageFeatureResult& r = report.images[mine[k]];
          r.name = names[mine[k]];
          try {
            const std::string feat = ws.FeaturePath(r.name);
            if (keep_finished && r.name != options.debug_image &&
                options.finished_images.count(r.name)) {
              r.num_keypoints = static_cast<int>(ReadFeatureFile(feat).keypoints.size());
              TouchFile(feat);
              r.success = true;
              progress.Advance();
              return;
            }
            const BitmapU8 gray =
                ReadBitmap(images_dir + "/" + r.name, 1, options.max_image_pixels);
            Timer t;
            const FeatureSet f = ExtractFeatures(gray, per_image);
            r.seconds = t.ElapsedSeconds();
            r.num_keypoints = static_cast<int>(f.keypoints.size());
            WriteFeatureFile(feat, f);
            if (!options.export_colmap_dir.empty()) {
              WriteColmapFeatureText(options.export_colmap_dir + "/" + r.name + ".txt", f);
            }
            if (r.name == options.debug_image) {
              const BitmapU8 rgb =
                  ReadBitmap(images_dir + "/" + r.name, 3, options.max_image_pixels);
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
  }
  if (comm.distributed()) {
    nlohmann::json part = nlohmann::json::array();
    for (size_t i : mine) part.push_back(ResultToJson(report.images[i]));
    const std::vector<std::string> parts = comm.Gather(part.dump());
    if (!comm.is_root()) {
      FeatureExtractionReport own;
      for (size_t i : mine) own.images.push_back(report.images[i]);
      own.seconds = timer.ElapsedSeconds();
      return own;
    }
    for (int rank = 1; rank < comm.size(); ++rank) {
      size_t i = rank;
      for (const nlohmann::json& j : nlohmann::json::parse(parts[rank])) {
        report.images[i] = ResultFromJson(j);
        i += comm.size();
      }
    }
  }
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
