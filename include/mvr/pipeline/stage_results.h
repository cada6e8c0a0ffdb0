// What each stage of the batch pipeline reports, as typed structs: counts of what it made and,
// where ground truth exists, its errors against it.
//
// Every struct lists its fields once, in Fields(): the name report.json gives the field, the
// section it goes in ("counts" or "errors" against ground truth) and the member. That one list is
// what writes report.json and reads it back (src/pipeline/stage_results_json.h; the bench reads
// its child processes' reports), and what prints the run summary and the HTML report's table
// (ResultValues), so a field cannot be spelt two ways.
// Integer counts are int64_t, flags bool (true/false in report.json), measures double; a field
// that only some runs have (truth scores, a model's statistics) is std::optional and is left out
// of report.json when empty.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace mvr {

enum class ResultSection { kCounts, kErrors };  // report.json's "counts" and "errors"

// Calls visit(name, section, member) for each member of an optional group of fields: on a const
// group only when it is set; on a mutable one (when reading) into a new value that is kept when
// the visitor found at least one of its fields (visitors count what they find in `found`).
template <class Optional, class Visitor, class Each>
void VisitOptionalGroup(Optional& group, Visitor& visit, Each&& each) {
  if constexpr (std::is_const_v<Optional>) {
    if (group) each(*group, visit);
  } else {
    typename Optional::value_type value{};
    const int before = visit.found;
    each(value, visit);
    if (visit.found > before) group = value;
  }
}

struct RenderResult {
  int64_t images = 0;
  int64_t triangles = 0;
  int64_t gt_points3D = 0;
  double seconds_per_image = 0.0;

  template <class Self, class Visitor>
  static void Fields(Self& r, Visitor& v) {
    v("images", ResultSection::kCounts, r.images);
    v("triangles", ResultSection::kCounts, r.triangles);
    v("gt_points3D", ResultSection::kCounts, r.gt_points3D);
    v("seconds_per_image", ResultSection::kCounts, r.seconds_per_image);
  }
};

struct FeaturesResult {
  int64_t images = 0;  // read and described
  int64_t failed_images = 0;
  int64_t keypoints = 0;
  double keypoints_per_image = 0.0;

  template <class Self, class Visitor>
  static void Fields(Self& r, Visitor& v) {
    v("images", ResultSection::kCounts, r.images);
    v("failed_images", ResultSection::kCounts, r.failed_images);
    v("keypoints", ResultSection::kCounts, r.keypoints);
    v("keypoints_per_image", ResultSection::kCounts, r.keypoints_per_image);
  }
};

struct MatchingResult {
  int64_t images = 0;
  int64_t pairs_tested = 0;
  int64_t pairs_verified = 0;
  int64_t inlier_matches = 0;
  bool known_intrinsics = false;
  bool pair_mode_exhaustive = false;
  struct Prescreen {  // only when guided matching prescreened pairs
    int64_t pairs_prescreened = 0;
    int64_t pairs_prescreen_rejected = 0;
    int64_t pairs_guided = 0;
  };
  std::optional<Prescreen> prescreen;
  // Pairs of images with too few verified pairs, verified again at the lower inlier minimum
  // (matching.weak_image_min_pairs); only when there were any.
  std::optional<int64_t> pairs_weak_image_verified;

  template <class Self, class Visitor>
  static void Fields(Self& r, Visitor& v) {
    v("images", ResultSection::kCounts, r.images);
    v("pairs_tested", ResultSection::kCounts, r.pairs_tested);
    v("pairs_verified", ResultSection::kCounts, r.pairs_verified);
    v("inlier_matches", ResultSection::kCounts, r.inlier_matches);
    v("known_intrinsics", ResultSection::kCounts, r.known_intrinsics);
    v("pair_mode_exhaustive", ResultSection::kCounts, r.pair_mode_exhaustive);
    VisitOptionalGroup(r.prescreen, v, [](auto& p, Visitor& w) {
      w("pairs_prescreened", ResultSection::kCounts, p.pairs_prescreened);
      w("pairs_prescreen_rejected", ResultSection::kCounts, p.pairs_prescreen_rejected);
      w("pairs_guided", ResultSection::kCounts, p.pairs_guided);
    });
    VisitOptionalGroup(r.pairs_weak_image_verified, v, [](auto& n, Visitor& w) {
      w("pairs_weak_image_verified", ResultSection::kCounts, n);
    });
  }
};

struct SparseResult {
  bool known_poses = false;  // triangulated into given poses instead of mapped
  int64_t images = 0;
  int64_t models = 0;
  bool loop_closing = false;
  bool mapper_global = false;      // the global mapper was asked for
  bool ran_global_mapper = false;  // it ran (asked for, or chosen by auto)
  int64_t loops_closed = 0;
  struct Model {  // the largest model, when there is one
    int64_t registered = 0;
    int64_t points3D = 0;
    double mean_track_length = 0.0;
    double mean_reprojection_error_px = 0.0;
  };
  std::optional<Model> model;
  struct Truth {  // against the true cameras, when the input has them
    double registered_share = 0.0;
    double rotation_error_deg_median = 0.0;
    double center_error_rel_median = 0.0;
    double auc_3deg = 0.0;
    double final_drift_rel = 0.0;
  };
  std::optional<Truth> truth;

  template <class Self, class Visitor>
  static void Fields(Self& r, Visitor& v) {
    v("known_poses", ResultSection::kCounts, r.known_poses);
    v("images", ResultSection::kCounts, r.images);
    v("models", ResultSection::kCounts, r.models);
    v("loop_closing", ResultSection::kCounts, r.loop_closing);
    v("mapper_global", ResultSection::kCounts, r.mapper_global);
    v("ran_global_mapper", ResultSection::kCounts, r.ran_global_mapper);
    v("loops_closed", ResultSection::kCounts, r.loops_closed);
    VisitOptionalGroup(r.model, v, [](auto& m, Visitor& w) {
      w("registered", ResultSection::kCounts, m.registered);
      w("points3D", ResultSection::kCounts, m.points3D);
      w("mean_track_length", ResultSection::kCounts, m.mean_track_length);
      w("mean_reprojection_error_px", ResultSection::kCounts, m.mean_reprojection_error_px);
    });
    VisitOptionalGroup(r.truth, v, [](auto& t, Visitor& w) {
      w("registered_share", ResultSection::kErrors, t.registered_share);
      w("rotation_error_deg_median", ResultSection::kErrors, t.rotation_error_deg_median);
      w("center_error_rel_median", ResultSection::kErrors, t.center_error_rel_median);
      w("auc_3deg", ResultSection::kErrors, t.auc_3deg);
      w("final_drift_rel", ResultSection::kErrors, t.final_drift_rel);
    });
  }
};

struct StereoResult {
  int64_t pairs = 0;
  int64_t failed_pairs = 0;
  int64_t fused_points = 0;
  struct Matched {  // means over the pairs that were matched
    double valid_fraction = 0.0;
    double compute_ms_per_pair = 0.0;
  };
  std::optional<Matched> matched;
  struct Truth {  // means over the given pairs scored against their true disparity
    double bad2 = 0.0;
    double epe_px = 0.0;
  };
  std::optional<Truth> truth;

  template <class Self, class Visitor>
  static void Fields(Self& r, Visitor& v) {
    v("pairs", ResultSection::kCounts, r.pairs);
    v("failed_pairs", ResultSection::kCounts, r.failed_pairs);
    v("fused_points", ResultSection::kCounts, r.fused_points);
    VisitOptionalGroup(r.matched, v, [](auto& m, Visitor& w) {
      w("valid_fraction", ResultSection::kCounts, m.valid_fraction);
      w("compute_ms_per_pair", ResultSection::kCounts, m.compute_ms_per_pair);
    });
    VisitOptionalGroup(r.truth, v, [](auto& t, Visitor& w) {
      w("bad2", ResultSection::kErrors, t.bad2);
      w("epe_px", ResultSection::kErrors, t.epe_px);
    });
  }
};

struct HullResult {
  int64_t views = 0;
  int64_t triangles = 0;
  bool watertight = false;
  double carve_seconds = 0.0;
  double silhouette_mean_iou = 0.0;
  struct Truth {  // against the true mesh, when the input has it
    double iou = 0.0;
    double chamfer_mean_rel = 0.0;
    double containment = 0.0;
  };
  std::optional<Truth> truth;

  template <class Self, class Visitor>
  static void Fields(Self& r, Visitor& v) {
    v("views", ResultSection::kCounts, r.views);
    v("triangles", ResultSection::kCounts, r.triangles);
    v("watertight", ResultSection::kCounts, r.watertight);
    v("carve_seconds", ResultSection::kCounts, r.carve_seconds);
    v("silhouette_mean_iou", ResultSection::kCounts, r.silhouette_mean_iou);
    VisitOptionalGroup(r.truth, v, [](auto& t, Visitor& w) {
      w("iou", ResultSection::kErrors, t.iou);
      w("chamfer_mean_rel", ResultSection::kErrors, t.chamfer_mean_rel);
      w("containment", ResultSection::kErrors, t.containment);
    });
  }
};

// A stage that has not run (skipped, cached, failed before it reported) has no result.
using StageResult = std::variant<std::monostate, RenderResult, FeaturesResult, MatchingResult,
                                 SparseResult, StereoResult, HullResult>;

// One field of a result, for display: flags and integer counts print as such.
struct ResultValue {
  enum class Kind { kInteger, kReal, kFlag };
  std::string name;
  ResultSection section = ResultSection::kCounts;
  Kind kind = Kind::kReal;
  double value = 0.0;
};
std::vector<ResultValue> ResultValues(const StageResult& result);
// "12904", "0.0645", "yes"/"no": how the run summary and the HTML report print a value.
std::string FormatResultValue(const ResultValue& value);

}  // namespace mvr
