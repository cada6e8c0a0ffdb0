#include "mvr/matching/match_evaluation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/matching/matching.h"

namespace mvr {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  return v[k];
}

}  // namespace

void MatchEvaluationOptions::Check() const {
  metrics.Check();
  MVR_CHECK_OPTION(min_common_points >= 1, "evaluation.min_common_points", "must be >= 1");
  MVR_CHECK_OPTION(loop_min_gap >= 0, "evaluation.loop_min_gap", "must be >= 0");
  MVR_CHECK_OPTION(max_view_angle_deg > 0 && max_view_angle_deg <= 180,
                   "evaluation.max_view_angle_deg", "must be in (0, 180]");
}

MatchEvaluation EvaluateMatchSet(const Reconstruction& gt, const TrueDepthSource& true_depth,
                                 const MatchSet& matches, const std::vector<FeatureSet>& features,
                                 const MatchEvaluationOptions& options, const std::string& method) {
  options.Check();
  MVR_CHECK(features.size() == matches.image_names.size());
  const int n = static_cast<int>(matches.image_names.size());
  // Ground truth per image (by name) and its point ids.
  std::vector<const Image*> gt_images(n, nullptr);
  std::vector<std::vector<point3D_t>> points(n);
  for (int i = 0; i < n; ++i) {
    gt_images[i] = gt.FindImageWithName(matches.image_names[i]);
    if (gt_images[i] == nullptr) {
      throw Error("image \"" + matches.image_names[i] +
                  "\" of the matches is not in the ground truth");
    }
    for (const Point2D& p : gt_images[i]->points2D) {
      if (p.HasPoint3D()) points[i].push_back(p.point3D_id);
    }
    std::sort(points[i].begin(), points[i].end());
    points[i].erase(std::unique(points[i].begin(), points[i].end()), points[i].end());
  }
  auto common = [&](int i, int j) {
    std::vector<point3D_t> c;
    std::set_intersection(points[i].begin(), points[i].end(), points[j].begin(), points[j].end(),
                          std::back_inserter(c));
    return static_cast<int>(c.size());
  };
  // Depth maps, asked for on first use.
  std::vector<std::optional<BitmapF>> depth(n);
  std::unique_ptr<std::once_flag[]> once(new std::once_flag[n]);
  auto depth_of = [&](int i) -> const BitmapF* {
    std::call_once(once[i], [&] {
      if (true_depth) depth[i] = true_depth(matches.image_names[i]);
    });
    return depth[i] ? &*depth[i] : nullptr;
  };
  auto view_of = [&](int i) {
    FeatureEvalView v;
    v.camera = gt.GetCamera(gt_images[i]->camera_id);
    v.cam_from_world = gt_images[i]->cam_from_world;
    v.depth = depth_of(i);
    return v;
  };

  MatchEvaluation e;
  e.method = method;
  e.num_images = n;
  e.num_pairs_exhaustive = n * (n - 1) / 2;
  e.num_pairs_selected = static_cast<int>(matches.pairs.size());
  e.pairs.resize(matches.pairs.size());
  ParallelFor(
      0, static_cast<int64_t>(matches.pairs.size()),
      [&](int64_t k) {
        const ImagePairMatches& p = matches.pairs[k];
        const int i = static_cast<int>(p.image_id1) - 1, j = static_cast<int>(p.image_id2) - 1;
        MatchPairEvaluation& out = e.pairs[k];
        out.name1 = matches.image_names[i];
        out.name2 = matches.image_names[j];
        out.config = p.geometry.config;
        out.num_raw_matches = p.geometry.num_raw_matches;
        out.num_common_points = common(i, j);
        const bool verified = p.geometry.config != TwoViewConfig::kDegenerate &&
                              p.geometry.config != TwoViewConfig::kUndefined;
        const bool with_pose = verified && p.geometry.config != TwoViewConfig::kPlanarOrPanoramic &&
                               p.geometry.cam2_from_cam1.rotation.norm() > 0 &&
                               (p.geometry.cam2_from_cam1.translation.norm() > 0 ||
                                p.geometry.config == TwoViewConfig::kPanoramic);
        const FeatureEvalView v1 = view_of(i), v2 = view_of(j);
        out.metrics =
            EvaluateMatchPair(features[i].keypoints, v1, features[j].keypoints, v2,
                              verified ? p.geometry.inlier_matches : FeatureMatches{},
                              with_pose ? &p.geometry.cam2_from_cam1 : nullptr, options.metrics);
      },
      options.num_threads);

  // Totals; the truly overlapping pairs of the whole set (selected or not).
  std::map<std::pair<int, int>, const MatchPairEvaluation*> selected;
  for (size_t k = 0; k < e.pairs.size(); ++k) {
    selected[{matches.pairs[k].image_id1 - 1, matches.pairs[k].image_id2 - 1}] = &e.pairs[k];
  }
  std::vector<double> rot, trans, crot, ctrans;
  for (const MatchPairEvaluation& pe : e.pairs) {
    const bool verified =
        pe.config != TwoViewConfig::kDegenerate && pe.config != TwoViewConfig::kUndefined;
    e.num_pairs_verified += verified;
    e.num_verified_not_overlapping += verified && pe.num_common_points == 0;
    const MatchPairMetrics& m = pe.metrics;
    e.num_verified_matches += m.num_verified;
    e.num_epipolar_correct += m.num_epipolar_correct;
    e.num_depth_evaluable += m.num_depth_evaluable;
    e.num_depth_correct += m.num_depth_correct;
    if (m.has_pose) {
      rot.push_back(m.rotation_error_deg);
      if (m.translation_error_deg >= 0) trans.push_back(m.translation_error_deg);
      if (pe.config == TwoViewConfig::kCalibrated) {
        crot.push_back(m.rotation_error_deg);
        if (m.translation_error_deg >= 0) ctrans.push_back(m.translation_error_deg);
      }
    }
  }
  const double cos_max = std::cos(options.max_view_angle_deg * M_PI / 180.0);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (common(i, j) < options.min_common_points) continue;
      if (gt_images[i]->ViewingDirection().dot(gt_images[j]->ViewingDirection()) < cos_max) {
        continue;
      }
      const bool loop = j - i > (options.loop_min_gap > 0 ? options.loop_min_gap : n / 2);
      const auto it = selected.find({i, j});
      const bool sel = it != selected.end();
      const bool ver = sel && it->second->config != TwoViewConfig::kDegenerate &&
                       it->second->config != TwoViewConfig::kUndefined;
      ++e.num_overlapping;
      e.num_overlapping_selected += sel;
      e.num_overlapping_verified += ver;
      if (loop) {
        ++e.num_loop_pairs;
        e.num_loop_selected += sel;
        e.num_loop_verified += ver;
        if (!sel) e.missed_loop_pairs.emplace_back(matches.image_names[i], matches.image_names[j]);
      }
      if (sel) {
        // Recall counts the true correspondences of every truly overlapping pair that was
        // selected (a pair wrongly rejected contributes its correspondences, not its matches).
        e.num_true_correspondences += it->second->metrics.num_true_correspondences;
        e.num_true_recovered += it->second->metrics.num_true_recovered;
      }
    }
  }
  if (e.num_verified_matches > 0) {
    e.precision_epipolar = double(e.num_epipolar_correct) / e.num_verified_matches;
  }
  if (e.num_depth_evaluable > 0)
    e.precision_depth = double(e.num_depth_correct) / e.num_depth_evaluable;
  if (e.num_true_correspondences > 0) {
    e.recall = double(e.num_true_recovered) / e.num_true_correspondences;
  }
  e.num_poses = static_cast<int>(rot.size());
  e.rotation_error_median_deg = Quantile(rot, 0.5);
  e.rotation_error_p90_deg = Quantile(rot, 0.9);
  e.translation_error_median_deg = Quantile(trans, 0.5);
  e.translation_error_p90_deg = Quantile(trans, 0.9);
  e.num_calibrated_poses = static_cast<int>(crot.size());
  e.calibrated_rotation_error_median_deg = Quantile(crot, 0.5);
  e.calibrated_rotation_error_p90_deg = Quantile(crot, 0.9);
  e.calibrated_translation_error_median_deg = Quantile(ctrans, 0.5);
  e.calibrated_translation_error_p90_deg = Quantile(ctrans, 0.9);
  return e;
}

std::string FormatMatchEvaluations(const std::vector<MatchEvaluation>& evals, bool per_pair) {
  std::string s = fmt::format("{:<34}", "");
  for (const MatchEvaluation& e : evals) s += fmt::format("{:>14}", e.method);
  s += "\n";
  auto row = [&](const std::string& label, auto fn) {
    s += fmt::format("{:<34}", label);
    for (const MatchEvaluation& e : evals) s += fmt::format("{:>14}", fn(e));
    s += "\n";
  };
  auto pct = [](double v) { return fmt::format("{:.4f}", v); };
  row("time (s)", [](const MatchEvaluation& e) {
    return e.seconds > 0 ? fmt::format("{:.2f}", e.seconds) : std::string("-");
  });
  row("pairs selected / exhaustive", [](const MatchEvaluation& e) {
    return fmt::format("{}/{}", e.num_pairs_selected, e.num_pairs_exhaustive);
  });
  row("pairs verified",
      [](const MatchEvaluation& e) { return std::to_string(e.num_pairs_verified); });
  row("overlapping pairs (gt)",
      [](const MatchEvaluation& e) { return std::to_string(e.num_overlapping); });
  row("  selected",
      [](const MatchEvaluation& e) { return std::to_string(e.num_overlapping_selected); });
  row("  verified",
      [](const MatchEvaluation& e) { return std::to_string(e.num_overlapping_verified); });
  row("loop pairs (gt)", [](const MatchEvaluation& e) { return std::to_string(e.num_loop_pairs); });
  row("  selected", [](const MatchEvaluation& e) { return std::to_string(e.num_loop_selected); });
  row("  verified", [](const MatchEvaluation& e) { return std::to_string(e.num_loop_verified); });
  row("verified, no common gt point",
      [](const MatchEvaluation& e) { return std::to_string(e.num_verified_not_overlapping); });
  row("verified matches",
      [](const MatchEvaluation& e) { return std::to_string(e.num_verified_matches); });
  row("precision (sym. epipolar < 2px)",
      [&](const MatchEvaluation& e) { return pct(e.precision_epipolar); });
  row("precision (depth transfer)",
      [&](const MatchEvaluation& e) { return pct(e.precision_depth); });
  row("recall (true correspondences)", [&](const MatchEvaluation& e) { return pct(e.recall); });
  row("pairs with a pose", [](const MatchEvaluation& e) { return std::to_string(e.num_poses); });
  row("rotation error median / p90", [](const MatchEvaluation& e) {
    return fmt::format("{:.3f}/{:.3f}", e.rotation_error_median_deg, e.rotation_error_p90_deg);
  });
  row("translation error median / p90", [](const MatchEvaluation& e) {
    return fmt::format("{:.2f}/{:.2f}", e.translation_error_median_deg,
                       e.translation_error_p90_deg);
  });
  row("calibrated pairs with a pose",
      [](const MatchEvaluation& e) { return std::to_string(e.num_calibrated_poses); });
  row("  rotation error median / p90", [](const MatchEvaluation& e) {
    return fmt::format("{:.3f}/{:.3f}", e.calibrated_rotation_error_median_deg,
                       e.calibrated_rotation_error_p90_deg);
  });
  row("  translation error median / p90", [](const MatchEvaluation& e) {
    return fmt::format("{:.2f}/{:.2f}", e.calibrated_translation_error_median_deg,
                       e.calibrated_translation_error_p90_deg);
  });
  if (per_pair && !evals.empty()) {
    s += fmt::format("\n{:<12} {:<12} {:>13} {:>6} {:>7} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7}\n",
                     "image1", "image2", "config", "common", "raw", "verified", "p_epi", "p_depth",
                     "recall", "rot", "trans");
    for (const MatchPairEvaluation& p : evals[0].pairs) {
      const MatchPairMetrics& m = p.metrics;
      s += fmt::format(
          "{:<12} {:<12} {:>13} {:>6} {:>7} {:>8} {:>7.4f} {:>7.4f} {:>7.4f} {:>7} {:>7}\n",
          p.name1, p.name2, TwoViewConfigName(p.config), p.num_common_points, p.num_raw_matches,
          m.num_verified, m.precision_epipolar, m.precision_depth, m.recall,
          m.has_pose ? fmt::format("{:.3f}", m.rotation_error_deg) : "-",
          m.has_pose && m.translation_error_deg >= 0
              ? fmt::format("{:.2f}", m.translation_error_deg)
              : "-");
    }
  }
  return s;
}

std::string MatchEvaluationsToJson(const std::vector<MatchEvaluation>& evals) {
  nlohmann::json out = nlohmann::json::array();
  for (const MatchEvaluation& e : evals) {
    nlohmann::json j;
    j["method"] = e.method;
    j["seconds"] = e.seconds;
    j["num_images"] = e.num_images;
    j["num_pairs_exhaustive"] = e.num_pairs_exhaustive;
    j["num_pairs_selected"] = e.num_pairs_selected;
    j["num_pairs_verified"] = e.num_pairs_verified;
    j["num_overlapping"] = e.num_overlapping;
    j["num_overlapping_selected"] = e.num_overlapping_selected;
    j["num_overlapping_verified"] = e.num_overlapping_verified;
    j["num_loop_pairs"] = e.num_loop_pairs;
    j["num_loop_selected"] = e.num_loop_selected;
    j["num_loop_verified"] = e.num_loop_verified;
    j["num_verified_not_overlapping"] = e.num_verified_not_overlapping;
    j["missed_loop_pairs"] = e.missed_loop_pairs;
    j["num_verified_matches"] = e.num_verified_matches;
    j["num_epipolar_correct"] = e.num_epipolar_correct;
    j["num_depth_evaluable"] = e.num_depth_evaluable;
    j["num_depth_correct"] = e.num_depth_correct;
    j["num_true_correspondences"] = e.num_true_correspondences;
    j["num_true_recovered"] = e.num_true_recovered;
    j["precision_epipolar"] = e.precision_epipolar;
    j["precision_depth"] = e.precision_depth;
    j["recall"] = e.recall;
    j["num_poses"] = e.num_poses;
    j["rotation_error_median_deg"] = e.rotation_error_median_deg;
    j["rotation_error_p90_deg"] = e.rotation_error_p90_deg;
    j["translation_error_median_deg"] = e.translation_error_median_deg;
    j["translation_error_p90_deg"] = e.translation_error_p90_deg;
    j["num_calibrated_poses"] = e.num_calibrated_poses;
    j["calibrated_rotation_error_median_deg"] = e.calibrated_rotation_error_median_deg;
    j["calibrated_rotation_error_p90_deg"] = e.calibrated_rotation_error_p90_deg;
    j["calibrated_translation_error_median_deg"] = e.calibrated_translation_error_median_deg;
    j["calibrated_translation_error_p90_deg"] = e.calibrated_translation_error_p90_deg;
    nlohmann::json pairs = nlohmann::json::array();
    for (const MatchPairEvaluation& p : e.pairs) {
      const MatchPairMetrics& m = p.metrics;
      pairs.push_back({{"image1", p.name1},
                       {"image2", p.name2},
                       {"config", TwoViewConfigName(p.config)},
                       {"num_raw_matches", p.num_raw_matches},
                       {"num_common_points", p.num_common_points},
                       {"num_verified", m.num_verified},
                       {"num_epipolar_correct", m.num_epipolar_correct},
                       {"num_depth_evaluable", m.num_depth_evaluable},
                       {"num_depth_correct", m.num_depth_correct},
                       {"num_true_correspondences", m.num_true_correspondences},
                       {"num_true_recovered", m.num_true_recovered},
                       {"has_pose", m.has_pose},
                       {"rotation_error_deg", m.rotation_error_deg},
                       {"translation_error_deg", m.translation_error_deg}});
    }
    j["pairs"] = pairs;
    out.push_back(j);
  }
  return out.dump(2) + "\n";
}

}  // namespace mvr
