#include "mvr/pipeline/matching_controller.h"

#include <algorithm>
#include <exception>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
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
#include "mvr/pipeline/stage.h"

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

namespace {

constexpr const char* kPartsDir = "parts";

// One block of a round, as a part file: a line of JSON (the part's key, and per pair whether it
// ran, its error, times, matcher and guided-matching flags), then a match file of the pairs that
// ran.
std::string PartText(const std::string& part_key, const std::vector<std::string>& names,
                     const std::vector<PairOutcome>& outcomes) {
  nlohmann::json head;
  head["key"] = part_key;
  nlohmann::json pairs = nlohmann::json::array();
  MatchSet set;
  set.image_names = names;
  for (const PairOutcome& o : outcomes) {
    pairs.push_back({o.ok, o.error, o.seconds_matching, o.seconds_verification,
                     static_cast<int>(o.matcher), o.prescreened, o.prescreen_failed, o.guided});
    if (o.ok) set.pairs.push_back(o.matches);
  }
  head["pairs"] = pairs;
  return head.dump() + "\n" + SerializeMatchFile(set);
}

// The outcomes of a part file; false when it is not the part of `part_key` (or unreadable).
bool ReadPart(const std::string& path, const std::string& part_key, size_t num_pairs,
              std::vector<PairOutcome>* outcomes, std::string* why) {
  try {
    const std::string text = ReadFileToString(path);
    const size_t eol = text.find('\n');
    if (eol == std::string::npos) throw std::invalid_argument("no header line");
    const nlohmann::json head = nlohmann::json::parse(text.substr(0, eol));
    if (head.at("key") != part_key) throw std::invalid_argument("made from other inputs");
    const nlohmann::json& pairs = head.at("pairs");
    if (pairs.size() != num_pairs) throw std::invalid_argument("wrong number of pairs");
    MatchSet set = ParseMatchFile(text.substr(eol + 1), path);
    std::vector<PairOutcome> out(num_pairs);
    size_t next = 0;
    for (size_t k = 0; k < num_pairs; ++k) {
      const nlohmann::json& p = pairs[k];
      PairOutcome& o = out[k];
      o.ok = p.at(0);
      o.error = p.at(1);
      o.seconds_matching = p.at(2);
      o.seconds_verification = p.at(3);
      o.matcher = static_cast<MatcherType>(p.at(4).get<int>());
      o.prescreened = p.at(5);
      o.prescreen_failed = p.at(6);
      o.guided = p.at(7);
      if (o.ok) {
        if (next >= set.pairs.size()) throw std::invalid_argument("fewer pairs than ran");
        o.matches = std::move(set.pairs[next++]);
      }
    }
    *outcomes = std::move(out);
    return true;
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
}

// The round runner of a distributed run (see MatchWorkspace with a DistributedRun).
PairRoundRunner BlockRunner(const Workspace& ws, const std::vector<std::string>& names,
                            const DistributedRun& d) {
  return [&ws, &names, &d](const std::string& round, const std::vector<ImagePair>& pairs,
                           const MatchPairsHere& here) {
    const Communicator& comm = *d.communicator;
    // About eight blocks per rank (a rank's share stays balanced when some pairs cost more than
    // others), at most 256 pairs each.
    const size_t per_rank = 8 * static_cast<size_t>(comm.size());
    const size_t block = std::clamp<size_t>((pairs.size() + per_rank - 1) / per_rank, 1, 256);
    const size_t num_blocks = (pairs.size() + block - 1) / block;
    auto pairs_of = [&](size_t b) {
      return std::vector<ImagePair>(pairs.begin() + b * block,
                                    pairs.begin() + std::min(pairs.size(), (b + 1) * block));
    };
    auto rel_path = [&](size_t b) {
      return std::string(kPartsDir) + "/" + round + "-" + std::to_string(b) + ".part";
    };
    auto key_of = [&](size_t b) {
      Hasher h;
      h.Add(d.key).Add(round).Add(static_cast<int64_t>(names.size()));
      for (const ImagePair& p : pairs_of(b)) {
        h.Add(static_cast<int64_t>(p.image_id1)).Add(static_cast<int64_t>(p.image_id2));
      }
      return h.HexDigest();
    };
    const fs::path dir(ws.MatchesDir());
    std::string problem;
    size_t kept_blocks = 0;
    for (size_t b = comm.rank(); b < num_blocks && problem.empty(); b += comm.size()) {
      try {
        const std::vector<ImagePair> mine = pairs_of(b);
        const std::string path = (dir / rel_path(b)).string();
        std::vector<PairOutcome> kept;
        std::string why;
        if (d.IsResumable(rel_path(b)) && ReadPart(path, key_of(b), mine.size(), &kept, &why)) {
          TouchFile(path);
          ++kept_blocks;
          continue;
        }
        WriteStringAtomic(path, PartText(key_of(b), names, here(mine)));
      } catch (const std::exception& e) {
        problem = e.what();
      }
    }
    if (kept_blocks > 0) {
      LogInfo("matching: kept {} blocks of pairs of round {} from an unfinished run", kept_blocks,
              round);
    }
    if (!comm.AllTrue(problem.empty())) {
      throw Error(problem.empty() ? "matching: another rank could not write its blocks" : problem);
    }
    std::vector<PairOutcome> all;
    for (size_t b = 0; b < num_blocks && problem.empty(); ++b) {
      std::vector<PairOutcome> part;
      std::string why;
      if (!ReadPart((dir / rel_path(b)).string(), key_of(b), pairs_of(b).size(), &part, &why)) {
        problem = (dir / rel_path(b)).string() + ": " + why;
      }
      for (PairOutcome& o : part) all.push_back(std::move(o));
    }
    if (!comm.AllTrue(problem.empty())) {
      throw Error(problem.empty() ? "matching: another rank could not read the blocks" : problem);
    }
    return all;
  };
}

// The pair selection of a distributed run: rank 0 selects, every other rank receives its list
// (one retrieval, one reading of a pair list file, one report). A failure on rank 0 reaches every
// rank: rank 0 rethrows its own exception, the others throw an Error that quotes it.
PairSelectionRunner RootSelection(const DistributedRun& d) {
  return [&d](const SelectPairsHere& here, PairSelectionReport* report) {
    const Communicator& comm = *d.communicator;
    std::vector<SelectedPair> pairs;
    std::exception_ptr error;
    std::string message;  // 'S' + the selection, or 'E' + why rank 0 has none
    if (comm.is_root()) {
      try {
        pairs = here(report);
        message = "S" + SelectionToText(pairs, *report);
      } catch (const std::exception& e) {
        error = std::current_exception();
        message = std::string("E") + e.what();
      }
    }
    message = comm.Broadcast(message);
    if (comm.is_root()) {
      if (error) std::rethrow_exception(error);
      return pairs;
    }
    if (message.empty() || message[0] != 'S') {
      throw Error("matching: rank 0 could not select the pairs: " +
                  (message.empty() ? std::string("(no message)") : message.substr(1)));
    }
    return SelectionFromText(message.substr(1), report);
  };
}

// Reads the features and matches them: in this process, or with the blocks of a distributed run.
MatchingSummary MatchAndWrite(const Workspace& ws, const MatchWorkspaceOptions& options,
                              const DistributedRun* distributed) {
  options.matching.Check();
  const std::vector<std::string> names = ws.ListFeatureImages();
  if (names.empty()) {
    throw Error("no feature files in " + ws.FeaturesDir() + " (run the feature stage first)");
  }
  CheckDebugPairs(options, names);
  const std::vector<FeatureSet> features =
      ReadWorkspaceFeatures(ws, names, options.matching.num_threads);
  const bool root = !distributed || distributed->communicator->is_root();
  if (root) {
    LogInfo("matching {} images ({} brute-force kernel)", names.size(), BruteForceKernelName());
  }
  MatchingSummary summary;
  MatchingOptions mo = options.matching;
  mo.show_progress = mo.show_progress && root;
  MatchingRunners runners;
  if (distributed) runners = {RootSelection(*distributed), BlockRunner(ws, names, *distributed)};
  const MatchSet matches = MatchFeatureSets(names, features, mo, &summary, runners);
  if (!root) return summary;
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

}  // namespace

MatchingSummary MatchWorkspace(const Workspace& ws, const MatchWorkspaceOptions& options) {
  return MatchAndWrite(ws, options, nullptr);
}

MatchingSummary MatchWorkspace(const Workspace& ws, const MatchWorkspaceOptions& options,
                               const DistributedRun& distributed) {
  if (!distributed.distributed()) return MatchAndWrite(ws, options, nullptr);
  MatchingSummary summary;
  // The parts go once every rank has read them and rank 0 has written the match file; a failed
  // run keeps them for the next one.
  RunOnEveryRank(distributed, "matching", (fs::path(ws.MatchesDir()) / kPartsDir).string(),
                 [&] { summary = MatchAndWrite(ws, options, &distributed); });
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
