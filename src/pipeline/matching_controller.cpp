#include "mvr/pipeline/matching_controller.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/io/pfm.h"
#include "mvr/matching/debug_image.h"
#include "mvr/matching/descriptor_matcher.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

void CheckDebugPairs(const MatchWorkspaceOptions& options, const std::vector<std::string>& names) {
  for (const auto& [a, b] : options.debug_pairs) {
    for (const std::string& name : {a, b}) {
      if (!std::binary_search(names.begin(), names.end(), name)) {
        throw InputError("--debug-pair", 0, "NAME", "unknown image \"" + name + "\"");
      }
    }
  }
}

void WriteDebugPictures(const Workspace& ws, const MatchWorkspaceOptions& options,
                        const std::vector<std::string>& names,
                        const std::vector<FeatureSet>& features, const MatchSet& matches) {
  for (const auto& [a, b] : options.debug_pairs) {
    const image_t ia =
        static_cast<image_t>(std::lower_bound(names.begin(), names.end(), a) - names.begin() + 1);
    const image_t ib =
        static_cast<image_t>(std::lower_bound(names.begin(), names.end(), b) - names.begin() + 1);
    const ImagePair p = ImagePair::Ordered(ia, ib);
    const auto it = std::find_if(matches.pairs.begin(), matches.pairs.end(), [&](const auto& m) {
      return m.image_id1 == p.image_id1 && m.image_id2 == p.image_id2;
    });
    if (it == matches.pairs.end()) {
      LogWarning("debug pair {} {} was not matched (not selected, or it failed)", a, b);
      continue;
    }
    const std::string n1 = names[p.image_id1 - 1], n2 = names[p.image_id2 - 1];
    try {
      const fs::path images(ws.ImagesDir());
      const BitmapU8 img1 = ReadBitmap((images / n1).string());
      const BitmapU8 img2 = ReadBitmap((images / n2).string());
      const std::string path = ws.MatchDebugPath(n1, n2);
      const MatchPicture picture = DrawMatches(img1, img2, features[p.image_id1 - 1].keypoints,
                                               features[p.image_id2 - 1].keypoints, it->raw_matches,
                                               it->geometry.inlier_matches);
      WriteBitmap(path, picture.image);
      const nlohmann::json info = {{"image1", n1},
                                   {"image2", n2},
                                   {"config", TwoViewConfigName(it->geometry.config)},
                                   {"inliers", picture.num_inliers},
                                   {"outliers", picture.num_outliers},
                                   {"drawn_inliers", picture.drawn_inliers},
                                   {"drawn_outliers", picture.drawn_outliers}};
      WriteStringAtomic(Workspace::DebugPictureInfoPath(path), info.dump(2) + "\n");
      LogInfo("debug picture of {} {}: {} ({} inliers of {} matches, {})", n1, n2, path,
              it->geometry.inlier_matches.size(), it->geometry.num_raw_matches,
              TwoViewConfigName(it->geometry.config));
    } catch (const WriteError&) {
      throw;  // an output of the stage that cannot be written fails it
    } catch (const Error& e) {
      LogWarning("debug picture of {} {} not written: {}", n1, n2, e.what());
    }
  }
}

}  // namespace

std::vector<FeatureSet> ReadWorkspaceFeatures(const Workspace& ws,
                                              const std::vector<std::string>& names,
                                              int num_threads) {
  std::vector<FeatureSet> features(names.size());
  ParallelFor(
      0, static_cast<int64_t>(names.size()),
      [&](int64_t i) { features[i] = ReadFeatureFile(ws.FeaturePath(names[i])); }, num_threads);
  return features;
}

MatchingSummary MatchWorkspace(const Workspace& ws, const MatchWorkspaceOptions& options) {
  options.matching.Check();
  const std::vector<std::string> names = ws.ListFeatureImages();
  if (names.empty()) {
    throw Error("no feature files in " + ws.FeaturesDir() + " (run the feature stage first)");
  }
  CheckDebugPairs(options, names);
  const std::vector<FeatureSet> features =
      ReadWorkspaceFeatures(ws, names, options.matching.num_threads);
  LogInfo("matching {} images ({} brute-force kernel)", names.size(), BruteForceKernelName());
  MatchingSummary summary;
  const MatchSet matches = MatchFeatureSets(names, features, options.matching, &summary);
  WriteMatchFile(ws.MatchFilePath(), matches);
  WriteStringAtomic(ws.MatchSummaryPath(), summary.ToJson());
  if (!options.export_colmap_path.empty()) {
    const size_t n =
        WriteColmapMatchList(options.export_colmap_path, matches, options.export_colmap_verified);
    LogInfo("wrote {} pairs to {}", n, options.export_colmap_path);
  }
  WriteDebugPictures(ws, options, names, features, matches);
  return summary;
}

MatchEvaluation EvaluateDatasetMatches(const std::string& dataset_dir, const MatchSet& matches,
                                       const std::vector<FeatureSet>& features,
                                       const MatchEvaluationOptions& options,
                                       const std::string& method) {
  const fs::path gt_dir = fs::path(dataset_dir) / "gt";
  const Reconstruction truth = ReadColmapText(gt_dir.string());
  for (const std::string& name : matches.image_names) {
    if (truth.FindImageWithName(name) == nullptr) {
      throw InputError((gt_dir / "images.txt").string(), 0, "NAME",
                       "image \"" + name + "\" of the matches is not in the ground truth");
    }
  }
  const TrueDepthSource depth = [&](const std::string& name) -> std::optional<BitmapF> {
    const fs::path p = gt_dir / "depth" / fs::path(name).replace_extension(".pfm");
    if (!fs::exists(p)) return std::nullopt;
    return ReadPfm(p.string());
  };
  return EvaluateMatchSet(truth, depth, matches, features, options, method);
}

MatchEvaluation EvaluateWorkspaceMatches(const std::string& dataset_dir, const Workspace& ws,
                                         const MatchEvaluationOptions& options) {
  const MatchSet matches = ReadMatchFile(ws.MatchFilePath());
  const std::vector<FeatureSet> features =
      ReadWorkspaceFeatures(ws, matches.image_names, options.num_threads);
  return EvaluateDatasetMatches(dataset_dir, matches, features, options, "mvrecon");
}

}  // namespace mvr
