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

MatchSet MatchFeatureSets(const std::vector<std::string>& names,
                          const std::vector<FeatureSet>& features, const MatchingOptions& options,
                          MatchingSummary* summary_out) {
  options.Check();
  MVR_CHECK(names.size() == features.size());
  Timer timer;
  const int n = static_cast<int>(names.size());
  MatchingSummary summary;
  summary.num_images = n;
  summary.kernel = BruteForceKernelName();
  const bool calibrated = !options.cameras.empty();
  summary.calibrated = calibrated;
  if (calibrated && options.cameras.size() != 1 && static_cast<int>(options.cameras.size()) != n) {
    throw OptionError(
        "matching.cameras",
        fmt::format("expected 1 camera or one per image ({}), got {}", n, options.cameras.size()));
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

  std::vector<const FeatureDescriptors*> descriptors(n);
  for (int i = 0; i < n; ++i) descriptors[i] = &features[i].descriptors;
  const std::vector<SelectedPair> pairs =
      SelectImagePairs(names, descriptors, options.pairs, &summary.pair_selection);

  // FLANN forests are built once per image, on first use.
  std::vector<std::unique_ptr<FlannDescriptorIndex>> flann(n);
  std::unique_ptr<std::once_flag[]> flann_once(new std::once_flag[n]);
  auto flann_index = [&](int i) {
    std::call_once(flann_once[i], [&] {
      flann[i] = std::make_unique<FlannDescriptorIndex>(features[i].descriptors, options.matcher);
    });
    return flann[i].get();
  };

  // Guided matching: per image (on first use) the prescreen subset, its strongest features (ties
  // by index), and the descriptors in the guided matcher's form.
  const int prescreen = options.guided_prescreen_features;
  struct Prescreen {
    std::vector<int> index;  // into the image's features, ascending
    FeatureDescriptors descriptors;
    std::unique_ptr<internal::GuidedDescriptors> guided;
  };
  std::vector<Prescreen> pre(n);
  std::unique_ptr<std::once_flag[]> pre_once(new std::once_flag[n]);
  auto prescreen_of = [&](int i) -> const Prescreen& {
    std::call_once(pre_once[i], [&] {
      const FeatureSet& f = features[i];
      std::vector<int> idx(f.keypoints.size());
      std::iota(idx.begin(), idx.end(), 0);
      const size_t k = std::min(idx.size(), static_cast<size_t>(prescreen));
      std::partial_sort(idx.begin(), idx.begin() + k, idx.end(), [&](int x, int y) {
        const Keypoint &a = f.keypoints[x], &b = f.keypoints[y];
        if (a.response != b.response) return a.response > b.response;
        return x < y;
      });
      idx.resize(k);
      std::sort(idx.begin(), idx.end());
      pre[i].descriptors.resize(static_cast<Eigen::Index>(k), f.descriptors.cols());
      for (size_t r = 0; r < k; ++r) {
        pre[i].descriptors.row(static_cast<Eigen::Index>(r)) = f.descriptors.row(idx[r]);
      }
      pre[i].index = std::move(idx);
      pre[i].guided = std::make_unique<internal::GuidedDescriptors>(f.descriptors);
    });
    return pre[i];
  };
  std::atomic<int> num_prescreened{0}, num_prescreen_failed{0}, num_guided{0};

  // Rounds: the selected pairs, then (with expand_loops) the neighbours in the sequence of every
  // verified pair farther apart than the window, until no new pair verifies.
  std::vector<SelectedPair> all_pairs = pairs;
  std::set<ImagePair> tested;
  for (const SelectedPair& sp : all_pairs) tested.insert(sp.pair);
  MatchSet result;
  result.image_names = names;
  std::vector<char> ok;
  std::vector<std::string> errors;
  std::vector<double> t_match, t_verify;
  std::vector<MatcherType> used;
  std::unique_ptr<Progress> progress;
  if (options.show_progress) progress = std::make_unique<Progress>("matching", all_pairs.size());
  size_t round_begin = 0;
  while (round_begin < all_pairs.size()) {
    const size_t begin = round_begin, round_end = all_pairs.size();
    result.pairs.resize(round_end);
    ok.resize(round_end, 0);
    errors.resize(round_end);
    t_match.resize(round_end, 0.0);
    t_verify.resize(round_end, 0.0);
    used.resize(round_end, MatcherType::kBruteForce);
    ParallelFor(
        static_cast<int64_t>(round_begin), static_cast<int64_t>(round_end),
        [&](int64_t p) {
          const ImagePair ids = all_pairs[p].pair;
          const int i = static_cast<int>(ids.image_id1) - 1,
                    j = static_cast<int>(ids.image_id2) - 1;
          try {
            Timer t;
            const FeatureSet& a = features[i];
            const FeatureSet& b = features[j];
            if (a.descriptors.rows() != static_cast<Eigen::Index>(a.keypoints.size()) ||
                b.descriptors.rows() != static_cast<Eigen::Index>(b.keypoints.size())) {
              throw InputError(
                  names[a.descriptors.rows() != Eigen::Index(a.keypoints.size()) ? i : j],
                  "number of descriptors differs from the number of keypoints");
            }
            if (a.descriptors.rows() > 0 && b.descriptors.rows() > 0 &&
                a.descriptors.cols() != b.descriptors.cols()) {
              throw InputError(names[j],
                               fmt::format("descriptor length {} differs from {}'s {}",
                                           b.descriptors.cols(), names[i], a.descriptors.cols()));
            }
            TwoViewGeometryOptions vo = options.verification;
            vo.random_seed =
                PairSeed(options.verification.random_seed, ids.image_id1, ids.image_id2);
            ImagePairMatches& out = result.pairs[p];
            out.image_id1 = ids.image_id1;
            out.image_id2 = ids.image_id2;
            TwoViewGeometryReport report;
            // With guided matching: prescreen first; `done` when it settles the pair,
            // `have_raw` when the guided matcher gave the putative matches.
            FeatureMatches raw;
            bool done = false, have_raw = false;
            const bool guided = prescreen > 0 &&
                                a.keypoints.size() > 2 * static_cast<size_t>(prescreen) &&
                                b.keypoints.size() > 2 * static_cast<size_t>(prescreen);
            if (guided) {
              ++num_prescreened;
              const Prescreen& pa = prescreen_of(i);
              const Prescreen& pb = prescreen_of(j);
              FeatureMatches small =
                  MatchDescriptors(pa.descriptors, pb.descriptors, options.matcher);
              for (FeatureMatch& m : small) {
                m.idx1 = static_cast<point2D_t>(pa.index[m.idx1]);
                m.idx2 = static_cast<point2D_t>(pb.index[m.idx2]);
              }
              t_match[p] += t.ElapsedSeconds();
              t.Restart();
              // A lenient test: the pair only gets a guided matching, which the full
              // verification below then judges.
              TwoViewGeometryOptions pvo = vo;
              pvo.min_num_inliers = std::min(vo.min_num_inliers, options.guided_min_inliers);
              pvo.significance_sigmas =
                  std::min(vo.significance_sigmas, options.guided_significance_sigmas);
              pvo.compute_relative_pose = true;
              pvo.max_num_trials = std::min(vo.max_num_trials, options.guided_max_trials);
              TwoViewGeometry g =
                  EstimateTwoViewGeometry(cameras[i], cameras[j], calibrated, a.keypoints,
                                          b.keypoints, small, pvo, &report);
              t_verify[p] += t.ElapsedSeconds();
              t.Restart();
              if (g.config == TwoViewConfig::kDegenerate) {
                ++num_prescreen_failed;
                out.geometry = std::move(g);
                raw = std::move(small);
                done = true;
              } else if (options.guided_epipolar && GuidableGeometry(calibrated, &g)) {
                ++num_guided;
                MatcherOptions gm = options.matcher;
                gm.max_ratio = std::min(gm.max_ratio, options.guided_max_ratio);
                raw = internal::GuidedMatch(a, *pa.guided, cameras[i], b, *pb.guided, cameras[j],
                                            calibrated, g, gm, options.guided_band_px);
                if (options.guided_global_check) {
                  raw = internal::KeepGlobalNearest(a.descriptors, b.descriptors, raw,
                                                    options.matcher);
                }
                have_raw = true;
                t_match[p] += t.ElapsedSeconds();
                t.Restart();
              }
            }
            if (!done) {
              if (!have_raw) {
                const MatcherType type =
                    ResolveMatcherType(options.matcher, static_cast<int>(a.keypoints.size()),
                                       static_cast<int>(b.keypoints.size()));
                const FlannDescriptorIndex* fi = nullptr;
                const FlannDescriptorIndex* fj = nullptr;
                if (type == MatcherType::kFlann) {
                  fj = flann_index(j);
                  if (options.matcher.cross_check) fi = flann_index(i);
                }
                raw = MatchDescriptors(a.descriptors, b.descriptors, options.matcher, fi, fj,
                                       &used[p]);
                t_match[p] += t.ElapsedSeconds();
                t.Restart();
              }
              out.geometry = EstimateTwoViewGeometry(cameras[i], cameras[j], calibrated,
                                                     a.keypoints, b.keypoints, raw, vo, &report);
            }
            LogDebug(
                "{} {}: {} matches, inliers F {} E {} H {} (trials {} {} {}), parallax {:.4f} -> "
                "{} with {} inliers",
                names[i], names[j], raw.size(), report.num_inliers_F, report.num_inliers_E,
                report.num_inliers_H, report.num_trials_F, report.num_trials_E, report.num_trials_H,
                report.planar_parallax, TwoViewConfigName(out.geometry.config),
                out.geometry.inlier_matches.size());
            if (options.keep_raw_matches) out.raw_matches = std::move(raw);
            t_verify[p] += t.ElapsedSeconds();
            ok[p] = 1;
          } catch (const std::exception& e) {
            errors[p] = e.what();
          }
          if (progress) progress->Advance();
        },
        options.num_threads);
    round_begin = round_end;
    if (!options.pairs.expand_loops || options.pairs.mode == PairSelectionMode::kExhaustive ||
        options.pairs.mode == PairSelectionMode::kFile) {
      break;
    }
    // Verified loop pairs (farther apart than the window) propose their neighbours.
    std::vector<ImagePair> next;
    for (size_t p = begin; p < round_end; ++p) {
      if (!ok[p] || result.pairs[p].geometry.config == TwoViewConfig::kDegenerate) continue;
      const int i = static_cast<int>(all_pairs[p].pair.image_id1) - 1;
      const int j = static_cast<int>(all_pairs[p].pair.image_id2) - 1;
      if (j - i <= options.pairs.window) continue;
      for (const auto& [di, dj] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
        const int a = i + di, b = j + dj;
        if (a < 0 || b >= n || b - a <= options.pairs.window) continue;
        const ImagePair q = ImagePair::Ordered(a + 1, b + 1);
        if (tested.insert(q).second) next.push_back(q);
      }
    }
    std::sort(next.begin(), next.end());
    for (const ImagePair& q : next)
      all_pairs.push_back(SelectedPair{q, PairSource::kExpansion, 0.0});
    summary.pair_selection.num_expanded += static_cast<int>(next.size());
    if (progress && !next.empty()) {
      progress->Done();
      progress = std::make_unique<Progress>("matching (loop expansion)", next.size());
    }
  }
  if (progress) progress->Done();
  const int num_pairs = static_cast<int>(all_pairs.size());
  summary.pair_selection.num_pairs = num_pairs;

  MatchSet kept;
  kept.image_names = names;
  for (int p = 0; p < num_pairs; ++p) {
    summary.seconds_matching += t_match[p];
    summary.seconds_verification += t_verify[p];
    if (!ok[p]) {
      ++summary.num_pairs_failed;
      const std::string msg =
          fmt::format("pair {} {} failed: {}", names[all_pairs[p].pair.image_id1 - 1],
                      names[all_pairs[p].pair.image_id2 - 1], errors[p]);
      LogWarning("{}", msg);
      summary.warnings.push_back(msg);
      continue;
    }
    ImagePairMatches& m = result.pairs[p];
    ++summary.num_pairs_matched;
    (used[p] == MatcherType::kFlann ? summary.num_pairs_flann : summary.num_pairs_bruteforce)++;
    ++summary.num_pairs_by_config[TwoViewConfigName(m.geometry.config)];
    if (m.geometry.config != TwoViewConfig::kDegenerate) ++summary.num_pairs_verified;
    summary.num_raw_matches += m.geometry.num_raw_matches;
    summary.num_inlier_matches += m.geometry.inlier_matches.size();
    kept.pairs.push_back(std::move(m));
  }
  summary.num_pairs_prescreened = num_prescreened.load();
  summary.num_pairs_prescreen_failed = num_prescreen_failed.load();
  summary.num_pairs_guided = num_guided.load();
  summary.seconds_total = timer.ElapsedSeconds();
  if (summary_out) *summary_out = summary;
  return kept;
}

}  // namespace mvr
