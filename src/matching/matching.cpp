#include "mvr/matching/matching.h"

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "matching/guided_matching.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/progress.h"
#include "mvr/core/string_util.h"
#include "mvr/core/timer.h"
#include "mvr/estimators/essential_matrix.h"

namespace mvr {
namespace {

uint64_t PairSeed(uint64_t seed, image_t a, image_t b) {
  uint64_t h = seed ^ (0x9E3779B97F4A7C15ull * (static_cast<uint64_t>(a) << 32 | b));
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 33;
  return h;
}

// Whether guided matching can follow the prescreen's geometry: an essential matrix (known
// intrinsics; for a planar pair the one of its relative pose when RANSAC gave none) or a
// fundamental matrix, of an epipolar or planar configuration. Panoramic pairs have no epipolar
// lines to follow.
bool GuidableGeometry(bool calibrated, TwoViewGeometry* g) {
  const bool epipolar =
      g->config == (calibrated ? TwoViewConfig::kCalibrated : TwoViewConfig::kUncalibrated);
  if (!epipolar && g->config != TwoViewConfig::kPlanar) return false;
  if (calibrated) {
    if (g->E.isZero() && g->config == TwoViewConfig::kPlanar) {
      g->E = EssentialMatrixFromPose(g->cam2_from_cam1);
    }
    return !g->E.isZero();
  }
  return !g->F.isZero();
}

}  // namespace

void MatchingOptions::Check() const {
  pairs.Check();
  matcher.Check();
  verification.Check();
  for (Camera c : cameras) {
    if (c.width <= 0 || c.height <= 0) c.width = c.height = 1;  // size taken from the features
    std::string why;
    MVR_CHECK_OPTION(c.VerifyParams(&why), "matching.cameras", "invalid camera: " + why);
  }
  MVR_CHECK_OPTION(guided_prescreen_features >= 0, "matching.guided_prescreen_features",
                   "must be >= 0 (0: off)");
  MVR_CHECK_OPTION(guided_band_px > 0, "matching.guided_band_px", "must be > 0");
  MVR_CHECK_OPTION(guided_max_ratio > 0 && guided_max_ratio <= 1, "matching.guided_max_ratio",
                   "must be in (0, 1]");
  MVR_CHECK_OPTION(guided_min_inliers >= 8, "matching.guided_min_inliers",
                   "must be >= 8 (as verification.min_num_inliers)");
  MVR_CHECK_OPTION(guided_max_trials >= 1, "matching.guided_max_trials", "must be >= 1");
  MVR_CHECK_OPTION(weak_image_min_pairs >= 0, "matching.weak_image_min_pairs",
                   "must be >= 0 (0: off)");
  MVR_CHECK_OPTION(weak_image_min_num_inliers >= 8, "matching.weak_image_min_num_inliers",
                   "must be >= 8 (as verification.min_num_inliers)");
  MVR_CHECK_OPTION(guided_significance_sigmas >= 0, "matching.guided_significance_sigmas",
                   "must be >= 0");
}

std::string MatchingSummary::ToText() const {
  std::string s = fmt::format(
      "images {}, pairs {} ({} selected by {}; exhaustive would be {}), matched {}, verified {}, "
      "failed {}\n",
      num_images, pair_selection.num_pairs, pair_selection.num_pairs,
      PairSelectionModeName(pair_selection.mode), pair_selection.num_exhaustive_pairs,
      num_pairs_matched, num_pairs_verified, num_pairs_failed);
  if (pair_selection.mode == PairSelectionMode::kRetrieval ||
      pair_selection.mode == PairSelectionMode::kSequential) {
    s += fmt::format(
        "  sequential {}, retrieval {}, loop candidates {}, loop expansion {}, words {}\n",
        pair_selection.num_sequential, pair_selection.num_retrieval,
        pair_selection.num_loop_candidates, pair_selection.num_expanded, pair_selection.num_words);
  }
  s += "  configurations:";
  for (const auto& [name, count] : num_pairs_by_config) s += fmt::format(" {} {}", name, count);
  s += fmt::format(
      "\n  putative matches {}, verified matches {}; matcher: {} pairs brute force ({}), {} FLANN; "
      "intrinsics {}\n",
      num_raw_matches, num_inlier_matches, num_pairs_bruteforce, kernel, num_pairs_flann,
      calibrated ? "known" : "unknown (F and H only)");
  s += fmt::format(
      "  time {:.2f} s (matching {:.2f} s, verification {:.2f} s summed over threads)\n",
      seconds_total, seconds_matching, seconds_verification);
  return s;
}

std::string MatchingSummary::ToJson() const {
  nlohmann::json j;
  j["num_images"] = num_images;
  j["pair_selection"] = {{"mode", PairSelectionModeName(pair_selection.mode)},
                         {"num_pairs", pair_selection.num_pairs},
                         {"num_exhaustive_pairs", pair_selection.num_exhaustive_pairs},
                         {"num_sequential", pair_selection.num_sequential},
                         {"num_retrieval", pair_selection.num_retrieval},
                         {"num_loop_candidates", pair_selection.num_loop_candidates},
                         {"num_expanded", pair_selection.num_expanded},
                         {"num_words", pair_selection.num_words},
                         {"seconds", pair_selection.seconds}};
  j["num_pairs_matched"] = num_pairs_matched;
  j["num_pairs_verified"] = num_pairs_verified;
  j["num_pairs_failed"] = num_pairs_failed;
  j["num_pairs_by_config"] = num_pairs_by_config;
  j["num_pairs_bruteforce"] = num_pairs_bruteforce;
  j["num_pairs_flann"] = num_pairs_flann;
  j["num_pairs_prescreened"] = num_pairs_prescreened;
  j["num_pairs_prescreen_failed"] = num_pairs_prescreen_failed;
  j["num_pairs_guided"] = num_pairs_guided;
  j["num_pairs_weak_image_verified"] = num_pairs_weak_image_verified;
  j["num_raw_matches"] = num_raw_matches;
  j["num_inlier_matches"] = num_inlier_matches;
  j["kernel"] = kernel;
  j["calibrated"] = calibrated;
  j["seconds_total"] = seconds_total;
  j["seconds_matching"] = seconds_matching;
  j["seconds_verification"] = seconds_verification;
  j["warnings"] = warnings;
  return j.dump(2) + "\n";
}

namespace {

// The cameras of the verification: the given intrinsics (one for all images or one per image,
// the image size from the features where the camera has none), or a guess from the image size
// (the keypoints' extent when the size is unknown too).
std::vector<Camera> ResolveCameras(const std::vector<std::string>& names,
                                   const std::vector<FeatureSet>& features,
                                   const MatchingOptions& options) {
  const int n = static_cast<int>(features.size());
  const bool calibrated = !options.cameras.empty();
  if (calibrated && options.cameras.size() != 1 && static_cast<int>(options.cameras.size()) != n) {
    throw OptionError(
        "matching.cameras",
        fmt::format("expected 1 camera or one per image ({}), got {}", n, options.cameras.size()));
  }
  if (options.cameras.size() == 1) {
    std::vector<int> widths(n), heights(n);
    for (int i = 0; i < n; ++i) {
      widths[i] = features[i].image_width;
      heights[i] = features[i].image_height;
    }
    const std::string why = ImagesOfAnotherSize(options.cameras[0], names, widths, heights);
    if (!why.empty()) throw OptionError("matching.cameras", why);
  }
  std::vector<Camera> cameras(n);
  for (int i = 0; i < n; ++i) {
    if (calibrated) {
      cameras[i] = options.cameras[options.cameras.size() == 1 ? 0 : i];
      if (cameras[i].width <= 0 || cameras[i].height <= 0) {  // size from the features
        cameras[i].width = features[i].image_width;
        cameras[i].height = features[i].image_height;
      }
    } else {
      int w = features[i].image_width, h = features[i].image_height;
      if (w <= 0 || h <= 0) {  // unknown size: the keypoints' extent
        float mx = 1, my = 1;
        for (const Keypoint& k : features[i].keypoints)
          mx = std::max(mx, k.x), my = std::max(my, k.y);
        w = static_cast<int>(std::ceil(mx)), h = static_cast<int>(std::ceil(my));
      }
      cameras[i] = GuessCamera(w, h);
    }
  }
  return cameras;
}

// Matches and verifies pairs of one image set, from any thread. Holds what pairs share, built
// per image on first use: FLANN forests and the guided matching's prescreen subsets.
class PairMatcher {
 public:
  PairMatcher(const std::vector<std::string>& names, const std::vector<FeatureSet>& features,
              const MatchingOptions& options)
      : names_(names),
        features_(features),
        options_(options),
        cameras_(ResolveCameras(names, features, options)),
        calibrated_(!options.cameras.empty()),
        flann_(features.size()),
        flann_once_(new std::once_flag[features.size()]),
        prescreen_(features.size()),
        prescreen_once_(new std::once_flag[features.size()]) {}

  // Fills `run`; an inconsistent feature set leaves run->ok false with the error.
  // min_num_inliers > 0 replaces verification.min_num_inliers.
  void Match(ImagePair ids, PairOutcome* run, int min_num_inliers = 0) {
    ImagePairMatches* out = &run->matches;
    const int i = static_cast<int>(ids.image_id1) - 1, j = static_cast<int>(ids.image_id2) - 1;
    try {
      CheckFeatureSets(i, j);
      TwoViewGeometryOptions vo = options_.verification;
      if (min_num_inliers > 0) vo.min_num_inliers = min_num_inliers;
      vo.random_seed = PairSeed(options_.verification.random_seed, ids.image_id1, ids.image_id2);
      out->image_id1 = ids.image_id1;
      out->image_id2 = ids.image_id2;
      TwoViewGeometryReport report;
      FeatureMatches raw;
      bool have_raw = false;
      if (UsesPrescreen(i, j) && Prescreen(i, j, vo, out, &raw, &have_raw, run)) {
        // The prescreen rejected the pair: its geometry and matches are the result.
      } else {
        if (!have_raw) raw = BruteForceOrFlann(i, j, run);
        Timer t;
        out->geometry =
            EstimateTwoViewGeometry(cameras_[i], cameras_[j], calibrated_, features_[i].keypoints,
                                    features_[j].keypoints, raw, vo, &report);
        run->seconds_verification += t.ElapsedSeconds();
      }
      LogDebug(
          "{} {}: {} matches, inliers F {} E {} H {} (trials {} {} {}), parallax {:.4f} -> {} "
          "with {} inliers",
          names_[i], names_[j], raw.size(), report.num_inliers_F, report.num_inliers_E,
          report.num_inliers_H, report.num_trials_F, report.num_trials_E, report.num_trials_H,
          report.planar_parallax, TwoViewConfigName(out->geometry.config),
          out->geometry.inlier_matches.size());
      if (options_.keep_raw_matches) out->raw_matches = std::move(raw);
      run->ok = true;
    } catch (const std::exception& e) {
      run->error = e.what();
    }
  }

  bool calibrated() const { return calibrated_; }

 private:
  struct PrescreenSet {
    std::vector<int> index;  // into the image's features, ascending
    FeatureDescriptors descriptors;
    std::unique_ptr<internal::GuidedDescriptors> guided;
  };

  void CheckFeatureSets(int i, int j) const {
    const FeatureSet& a = features_[i];
    const FeatureSet& b = features_[j];
    if (a.descriptors.rows() != static_cast<Eigen::Index>(a.keypoints.size()) ||
        b.descriptors.rows() != static_cast<Eigen::Index>(b.keypoints.size())) {
      throw InputError(names_[a.descriptors.rows() != Eigen::Index(a.keypoints.size()) ? i : j],
                       "number of descriptors differs from the number of keypoints");
    }
    if (a.descriptors.rows() > 0 && b.descriptors.rows() > 0 &&
        a.descriptors.cols() != b.descriptors.cols()) {
      throw InputError(
          names_[j], fmt::format("descriptor length {} differs from {}'s {}", b.descriptors.cols(),
                                 names_[i], a.descriptors.cols()));
    }
  }

  // Guided matching pays off only where both images have many more features than the prescreen.
  bool UsesPrescreen(int i, int j) const {
    const size_t k = static_cast<size_t>(options_.guided_prescreen_features);
    return k > 0 && features_[i].keypoints.size() > 2 * k && features_[j].keypoints.size() > 2 * k;
  }

  // The image's strongest features (ties by index) and its descriptors in the guided matcher's
  // form.
  const PrescreenSet& PrescreenOf(int i) {
    std::call_once(prescreen_once_[i], [&] {
      const FeatureSet& f = features_[i];
      std::vector<int> idx(f.keypoints.size());
      std::iota(idx.begin(), idx.end(), 0);
      const size_t k =
          std::min(idx.size(), static_cast<size_t>(options_.guided_prescreen_features));
      std::partial_sort(idx.begin(), idx.begin() + k, idx.end(), [&](int x, int y) {
        const Keypoint &a = f.keypoints[x], &b = f.keypoints[y];
        if (a.response != b.response) return a.response > b.response;
        return x < y;
      });
      idx.resize(k);
      std::sort(idx.begin(), idx.end());
      PrescreenSet& p = prescreen_[i];
      p.descriptors.resize(static_cast<Eigen::Index>(k), f.descriptors.cols());
      for (size_t r = 0; r < k; ++r) {
        p.descriptors.row(static_cast<Eigen::Index>(r)) = f.descriptors.row(idx[r]);
      }
      p.index = std::move(idx);
      p.guided = std::make_unique<internal::GuidedDescriptors>(f.descriptors);
    });
    return prescreen_[i];
  }

  // Matches the prescreen subsets and verifies them leniently (the pair only gets a guided
  // matching, which the full verification then judges). Returns true when that settles the pair
  // (rejected: `out` holds the prescreen's geometry, `raw` its matches); otherwise, where the
  // geometry can guide, `raw` holds the matches along its epipolar lines (*have_raw).
  bool Prescreen(int i, int j, const TwoViewGeometryOptions& vo, ImagePairMatches* out,
                 FeatureMatches* raw, bool* have_raw, PairOutcome* run) {
    run->prescreened = true;
    Timer t;
    const PrescreenSet& pa = PrescreenOf(i);
    const PrescreenSet& pb = PrescreenOf(j);
    FeatureMatches small = MatchDescriptors(pa.descriptors, pb.descriptors, options_.matcher);
    for (FeatureMatch& m : small) {
      m.idx1 = static_cast<point2D_t>(pa.index[m.idx1]);
      m.idx2 = static_cast<point2D_t>(pb.index[m.idx2]);
    }
    run->seconds_matching += t.ElapsedSeconds();
    t.Restart();
    TwoViewGeometryOptions pvo = vo;
    pvo.min_num_inliers = std::min(vo.min_num_inliers, options_.guided_min_inliers);
    pvo.significance_sigmas = std::min(vo.significance_sigmas, options_.guided_significance_sigmas);
    pvo.compute_relative_pose = true;
    pvo.max_num_trials = std::min(vo.max_num_trials, options_.guided_max_trials);
    TwoViewGeometryReport report;
    TwoViewGeometry g =
        EstimateTwoViewGeometry(cameras_[i], cameras_[j], calibrated_, features_[i].keypoints,
                                features_[j].keypoints, small, pvo, &report);
    run->seconds_verification += t.ElapsedSeconds();
    t.Restart();
    if (g.config == TwoViewConfig::kDegenerate) {
      run->prescreen_failed = true;
      out->geometry = std::move(g);
      *raw = std::move(small);
      return true;
    }
    if (options_.guided_epipolar && GuidableGeometry(calibrated_, &g)) {
      run->guided = true;
      MatcherOptions gm = options_.matcher;
      gm.max_ratio = std::min(gm.max_ratio, options_.guided_max_ratio);
      *raw = internal::GuidedMatch(features_[i], *pa.guided, cameras_[i], features_[j], *pb.guided,
                                   cameras_[j], calibrated_, g, gm, options_.guided_band_px);
      if (options_.guided_global_check) {
        *raw = internal::KeepGlobalNearest(features_[i].descriptors, features_[j].descriptors, *raw,
                                           options_.matcher);
      }
      *have_raw = true;
      run->seconds_matching += t.ElapsedSeconds();
    }
    return false;
  }

  // The putative matches of the whole feature sets (brute force or FLANN by their sizes).
  FeatureMatches BruteForceOrFlann(int i, int j, PairOutcome* run) {
    Timer t;
    const FeatureSet& a = features_[i];
    const FeatureSet& b = features_[j];
    const MatcherType type =
        ResolveMatcherType(options_.matcher, static_cast<int>(a.keypoints.size()),
                           static_cast<int>(b.keypoints.size()));
    const FlannDescriptorIndex* fi = nullptr;
    const FlannDescriptorIndex* fj = nullptr;
    if (type == MatcherType::kFlann) {
      fj = FlannOf(j);
      if (options_.matcher.cross_check) fi = FlannOf(i);
    }
    FeatureMatches raw =
        MatchDescriptors(a.descriptors, b.descriptors, options_.matcher, fi, fj, &run->matcher);
    run->seconds_matching += t.ElapsedSeconds();
    return raw;
  }

  const FlannDescriptorIndex* FlannOf(int i) {
    std::call_once(flann_once_[i], [&] {
      flann_[i] =
          std::make_unique<FlannDescriptorIndex>(features_[i].descriptors, options_.matcher);
    });
    return flann_[i].get();
  }

  const std::vector<std::string>& names_;
  const std::vector<FeatureSet>& features_;
  const MatchingOptions& options_;
  const std::vector<Camera> cameras_;
  const bool calibrated_;
  std::vector<std::unique_ptr<FlannDescriptorIndex>> flann_;
  std::unique_ptr<std::once_flag[]> flann_once_;
  std::vector<PrescreenSet> prescreen_;
  std::unique_ptr<std::once_flag[]> prescreen_once_;
};

// Loop expansion: the sequence neighbours of every verified pair of [begin, end) farther apart
// than the window, those not tested yet (added to `tested`), sorted; with max_per_image, at most
// that many per image over all rounds (counted in expanded_per_image).
std::vector<ImagePair> ExpandLoopPairs(const std::vector<SelectedPair>& pairs,
                                       const std::vector<PairOutcome>& runs, size_t begin,
                                       size_t end, int num_images, int window, int max_per_image,
                                       std::vector<int>* expanded_per_image,
                                       std::set<ImagePair>* tested) {
  std::vector<ImagePair> next;
  std::vector<int>& count = *expanded_per_image;
  const auto full = [&](int image) { return max_per_image > 0 && count[image] >= max_per_image; };
  for (size_t p = begin; p < end; ++p) {
    if (!runs[p].ok || runs[p].matches.geometry.config == TwoViewConfig::kDegenerate) continue;
    const int i = static_cast<int>(pairs[p].pair.image_id1) - 1;
    const int j = static_cast<int>(pairs[p].pair.image_id2) - 1;
    if (j - i <= window) continue;
    for (const auto& [di, dj] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b >= num_images || b - a <= window || full(a) || full(b)) continue;
      const ImagePair q = ImagePair::Ordered(a + 1, b + 1);
      if (!tested->insert(q).second) continue;
      next.push_back(q);
      ++count[a];
      ++count[b];
    }
  }
  std::sort(next.begin(), next.end());
  return next;
}

// The pairs (indices) that failed verification and touch an image with fewer than min_pairs
// verified pairs.
std::vector<size_t> PairsOfWeakImages(const std::vector<SelectedPair>& pairs,
                                      const std::vector<PairOutcome>& runs, int num_images,
                                      int min_pairs) {
  std::vector<int> verified(num_images + 1, 0);
  auto ok = [&](size_t p) {
    return runs[p].ok && runs[p].matches.geometry.config != TwoViewConfig::kDegenerate;
  };
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (!ok(p)) continue;
    ++verified[pairs[p].pair.image_id1];
    ++verified[pairs[p].pair.image_id2];
  }
  std::vector<size_t> weak;
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (!runs[p].ok || ok(p)) continue;
    if (verified[pairs[p].pair.image_id1] < min_pairs ||
        verified[pairs[p].pair.image_id2] < min_pairs) {
      weak.push_back(p);
    }
  }
  return weak;
}

// Counts the pairs into the summary and keeps those that ran (a failed pair is a warning).
MatchSet CollectPairs(const std::vector<std::string>& names, const std::vector<SelectedPair>& pairs,
                      std::vector<PairOutcome>* outcomes, MatchingSummary* summary) {
  const std::vector<PairOutcome>& runs = *outcomes;
  MatchSet kept;
  kept.image_names = names;
  for (size_t p = 0; p < pairs.size(); ++p) {
    summary->seconds_matching += runs[p].seconds_matching;
    summary->seconds_verification += runs[p].seconds_verification;
    if (!runs[p].ok) {
      ++summary->num_pairs_failed;
      const std::string msg =
          fmt::format("pair {} {} failed: {}", names[pairs[p].pair.image_id1 - 1],
                      names[pairs[p].pair.image_id2 - 1], runs[p].error);
      LogWarning("{}", msg);
      summary->warnings.push_back(msg);
      continue;
    }
    ImagePairMatches& m = (*outcomes)[p].matches;
    ++summary->num_pairs_matched;
    (runs[p].matcher == MatcherType::kFlann ? summary->num_pairs_flann
                                            : summary->num_pairs_bruteforce)++;
    ++summary->num_pairs_by_config[TwoViewConfigName(m.geometry.config)];
    if (m.geometry.config != TwoViewConfig::kDegenerate) ++summary->num_pairs_verified;
    summary->num_raw_matches += m.geometry.num_raw_matches;
    summary->num_inlier_matches += m.geometry.inlier_matches.size();
    kept.pairs.push_back(std::move(m));
  }
  return kept;
}

}  // namespace

// Steps: select the pairs; match and verify them in parallel (PairMatcher); with loop
// expansion, further rounds on the neighbours of verified loop pairs until none is new; the weak
// images' second try; collect.
MatchSet MatchFeatureSets(const std::vector<std::string>& names,
                          const std::vector<FeatureSet>& features, const MatchingOptions& options,
                          MatchingSummary* summary_out, const MatchingRunners& runners) {
  options.Check();
  MVR_CHECK(names.size() == features.size());
  Timer timer;
  const int n = static_cast<int>(names.size());
  MatchingSummary summary;
  summary.num_images = n;
  summary.kernel = BruteForceKernelName();
  PairMatcher matcher(names, features, options);
  summary.calibrated = matcher.calibrated();

  std::vector<const FeatureDescriptors*> descriptors(n);
  for (int i = 0; i < n; ++i) descriptors[i] = &features[i].descriptors;
  const SelectPairsHere select_here = [&](PairSelectionReport* report) {
    return SelectImagePairs(names, descriptors, options.pairs, report);
  };
  std::vector<SelectedPair> all_pairs = runners.select
                                            ? runners.select(select_here, &summary.pair_selection)
                                            : select_here(&summary.pair_selection);
  std::set<ImagePair> tested;
  for (const SelectedPair& sp : all_pairs) tested.insert(sp.pair);
  std::vector<int> expanded_per_image(n, 0);

  std::unique_ptr<Progress> progress;
  if (options.show_progress) progress = std::make_unique<Progress>("matching", all_pairs.size());
  // One round: the pairs matched here (on threads) or by the runner; the progress counts the
  // pairs matched here, then the round's total.
  auto run_round = [&](const std::string& round, const std::vector<ImagePair>& pairs,
                       int min_num_inliers, bool count_progress) {
    const MatchPairsHere here = [&](const std::vector<ImagePair>& mine) {
      std::vector<PairOutcome> out(mine.size());
      ParallelFor(
          0, static_cast<int64_t>(mine.size()),
          [&](int64_t k) {
            matcher.Match(mine[k], &out[k], min_num_inliers);
            if (progress && count_progress) progress->Advance();
          },
          options.num_threads);
      return out;
    };
    const size_t before = progress ? progress->count() : 0;
    std::vector<PairOutcome> out = runners.round ? runners.round(round, pairs, here) : here(pairs);
    MVR_CHECK(out.size() == pairs.size());
    if (progress && count_progress && progress->count() < before + pairs.size()) {
      progress->Advance(before + pairs.size() - progress->count());
    }
    return out;
  };
  std::vector<PairOutcome> runs;
  std::vector<PairOutcome> extra;  // the weak images' second tries, counted in the summary
  size_t round_begin = 0;
  for (int round = 0; round_begin < all_pairs.size(); ++round) {
    const size_t begin = round_begin, round_end = all_pairs.size();
    std::vector<ImagePair> pairs;
    for (size_t p = begin; p < round_end; ++p) pairs.push_back(all_pairs[p].pair);
    for (PairOutcome& o : run_round(std::to_string(round), pairs, 0, true)) {
      runs.push_back(std::move(o));
    }
    round_begin = round_end;
    if (!options.pairs.expand_loops || options.pairs.mode == PairSelectionMode::kExhaustive ||
        options.pairs.mode == PairSelectionMode::kFile) {
      break;
    }
    const std::vector<ImagePair> next =
        ExpandLoopPairs(all_pairs, runs, begin, round_end, n, options.pairs.window,
                        options.pairs.expand_loops_max_per_image, &expanded_per_image, &tested);
    for (const ImagePair& q : next)
      all_pairs.push_back(SelectedPair{q, PairSource::kExpansion, 0.0});
    summary.pair_selection.num_expanded += static_cast<int>(next.size());
    if (progress && !next.empty()) {
      progress->Done();
      progress = std::make_unique<Progress>("matching (loop expansion)", next.size());
    }
  }
  if (progress) progress->Done();
  summary.pair_selection.num_pairs = static_cast<int>(all_pairs.size());
  if (options.weak_image_min_pairs > 0) {
    const std::vector<size_t> weak =
        PairsOfWeakImages(all_pairs, runs, n, options.weak_image_min_pairs);
    std::vector<ImagePair> pairs;
    for (size_t p : weak) pairs.push_back(all_pairs[p].pair);
    std::vector<PairOutcome> again =
        weak.empty() ? std::vector<PairOutcome>()
                     : run_round("weak", pairs, options.weak_image_min_num_inliers, false);
    for (size_t k = 0; k < weak.size(); ++k) {
      extra.push_back(again[k]);
      extra.back().matches = ImagePairMatches();
      if (!again[k].ok || again[k].matches.geometry.config == TwoViewConfig::kDegenerate) continue;
      again[k].seconds_matching += runs[weak[k]].seconds_matching;
      again[k].seconds_verification += runs[weak[k]].seconds_verification;
      // The flags of the first try are counted once, with it.
      again[k].prescreened = runs[weak[k]].prescreened;
      again[k].prescreen_failed = runs[weak[k]].prescreen_failed;
      again[k].guided = runs[weak[k]].guided;
      runs[weak[k]] = std::move(again[k]);
      ++summary.num_pairs_weak_image_verified;
    }
  }
  for (const std::vector<PairOutcome>* v : {&runs, &extra}) {
    for (const PairOutcome& o : *v) {
      summary.num_pairs_prescreened += o.prescreened;
      summary.num_pairs_prescreen_failed += o.prescreen_failed;
      summary.num_pairs_guided += o.guided;
    }
  }

  MatchSet kept = CollectPairs(names, all_pairs, &runs, &summary);
  summary.seconds_total = timer.ElapsedSeconds();
  if (summary_out) *summary_out = summary;
  return kept;
}

}  // namespace mvr
