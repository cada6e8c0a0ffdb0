#include "mvr/sfm/incremental_mapper.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <unordered_map>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"

namespace mvr {

BundleAdjustmentOptions IncrementalMapperOptions::DefaultLocalBA() {
  BundleAdjustmentOptions o;
  o.loss = LossType::kSoftL1;
  o.loss_scale = 1.0;
  o.max_num_iterations = 25;
  o.function_tolerance = 1e-5;
  return o;
}

BundleAdjustmentOptions IncrementalMapperOptions::DefaultGlobalBA() {
  BundleAdjustmentOptions o = DefaultLocalBA();  // the same robust loss, more iterations
  o.max_num_iterations = 30;
  return o;
}

BundleAdjustmentOptions IncrementalMapperOptions::DefaultFinalBA() {
  BundleAdjustmentOptions o;
  // Robust, at a scale set by the model's own residuals: the observations a few pixels off
  // that the filter has not yet removed must not bend the poses along their weak directions
  // (a camera facing a wall trades rotation for translation), and a noisy sequence keeps its
  // wider core of residuals at full weight.
  o.loss = LossType::kHuber;
  o.loss_scale = 1.0;
  o.loss_scale_sigmas = 6;
  o.max_num_iterations = 100;
  // 1e-7, not 1e-8: on a 600-view street the last 16 of 36 iterations lowered the cost by
  // 1e-6 of it and moved no pose measurably (same median rotation and centre errors), at 40% of
  // the adjustment's time; 1e-6 starts to cost centre accuracy there (README "Design
  // measurements").
  o.function_tolerance = 1e-7;
  o.parameter_tolerance = 1e-10;
  return o;
}

void IncrementalMapperOptions::Check() const {
  graph.Check();
  init.Check();
  next_view.Check();
  registration.Check();
  triangulation.Check();
  filter.Check();
  loop.Check();
  local_ba.Check();
  global_ba.Check();
  final_ba.Check();
  MVR_CHECK_OPTION(local_ba_num_images >= 1, "mapper.local_ba_num_images", "must be >= 1");
  MVR_CHECK_OPTION(local_ba_young_track_length >= 2, "mapper.local_ba_young_track_length",
                   "must be >= 2");
  MVR_CHECK_OPTION(global_ba_images_ratio > 1, "mapper.global_ba_images_ratio", "must be > 1");
  MVR_CHECK_OPTION(global_ba_min_new_images >= 1, "mapper.global_ba_min_new_images",
                   "must be >= 1");
  MVR_CHECK_OPTION(retry_visible_ratio >= 1, "mapper.retry_visible_ratio", "must be >= 1");
  MVR_CHECK_OPTION(max_registration_trials >= 1, "mapper.max_registration_trials", "must be >= 1");
  MVR_CHECK_OPTION(min_model_size >= 2, "mapper.min_model_size", "must be >= 2");
  MVR_CHECK_OPTION(final_ba_min_track_length >= 2, "mapper.final_ba_min_track_length",
                   "must be >= 2");
  MVR_CHECK_OPTION(max_num_models >= 1, "mapper.max_num_models", "must be >= 1");
}

namespace {

// Builds one model from the images not used by earlier models.
class ModelBuilder {
 public:
  ModelBuilder(const CorrespondenceGraph& graph, const IncrementalMapperOptions& options,
               const Reconstruction& images, const std::vector<char>& available, int model_index,
               std::set<uint32_t>* tried_pairs, MapperReport* report)
      : graph_(graph),
        o_(options),
        rec_(images),
        available_(available),
        model_(model_index),
        tried_pairs_(*tried_pairs),
        report_(*report),
        triangulator_(graph, &rec_, o_.triangulation) {
    const size_t n = graph.NumImages() + 1;
    trials_.assign(n, 0);
    visible_at_failure_.assign(n, 0);
    for (BundleAdjustmentOptions* ba : {&o_.local_ba, &o_.global_ba, &o_.final_ba}) {
      ba->num_threads = o_.num_threads;
    }
  }

  // Returns false if no initial pair could be found among the available images.
  bool Build() {
    if (!Initialize()) return false;
    Grow();
    return true;
  }

  Reconstruction& model() { return rec_; }

 private:
  bool Initialize() {
    Timer timer;
    for (int relax = 0; relax <= o_.init.num_angle_relaxations; ++relax) {
      const double angle = o_.init.min_tri_angle_deg / std::pow(2.0, relax);
      const std::vector<uint32_t> ranked = RankInitialPairs(graph_, available_, o_.init, angle);
      int tried = 0;
      for (uint32_t index : ranked) {
        if (tried >= o_.init.max_num_trials) break;
        if (tried_pairs_.count(index)) continue;
        ++tried;
        InitialPairReport r = InitializeFromPair(graph_, index, o_.init, o_.triangulation, angle,
                                                 o_.random_seed + index, &rec_);
        report_.initial_pairs.push_back(r);
        if (!r.success) {
          LogDebug("initial pair {} / {} rejected: {}", rec_.GetImage(r.image_id1).name,
                   rec_.GetImage(r.image_id2).name, r.reason);
          // A pair rejected at this angle may pass a relaxed one; remember only final failures.
          if (relax == o_.init.num_angle_relaxations) tried_pairs_.insert(index);
          continue;
        }
        tried_pairs_.insert(index);
        init_image1_ = r.image_id1;
        init_image2_ = r.image_id2;
        RunGlobalBA("init", o_.global_ba);
        FilterAll();
        if (rec_.NumRegImages() == 2 &&
            rec_.NumPoints3D() >= static_cast<size_t>(o_.init.min_num_points)) {
          LogInfo(
              "model {}: initial pair {} / {} ({} points, median triangulation angle {:.1f} "
              "deg)",
              model_, rec_.GetImage(r.image_id1).name, rec_.GetImage(r.image_id2).name,
              rec_.NumPoints3D(), r.median_tri_angle_deg);
          last_global_ba_images_ = 2;
          report_.times.initialization += timer.ElapsedSeconds();
          return true;
        }
        Reset();
      }
    }
    report_.times.initialization += timer.ElapsedSeconds();
    return false;
  }

  void Reset() {
    for (image_t id : rec_.RegImageIds()) rec_.DeRegisterImage(id);
    std::vector<point3D_t> ids;
    for (const auto& [id, p] : rec_.Points3D()) ids.push_back(id);
    for (point3D_t id : ids) rec_.DeletePoint3D(id);
  }

  void Grow() {
    std::vector<char> excluded(graph_.NumImages() + 1, 0);
    for (size_t id = 0; id < excluded.size(); ++id) excluded[id] = !available_[id];
    while (true) {
      Timer nbv_timer;
      const std::vector<NextViewCandidate> candidates =
          RankNextViews(graph_, rec_, excluded, o_.next_view);
      report_.times.next_view += nbv_timer.ElapsedSeconds();
      bool registered = false;
      for (const NextViewCandidate& c : candidates) {
        if (trials_[c.image_id] >= o_.max_registration_trials) continue;
        if (visible_at_failure_[c.image_id] > 0 &&
            c.num_visible_points < o_.retry_visible_ratio * visible_at_failure_[c.image_id]) {
          continue;
        }
        Timer timer;
        ++trials_[c.image_id];
        ++report_.num_registration_attempts;
        const RegistrationReport r =
            RegisterImage(graph_, c.image_id, o_.registration,
                          o_.random_seed + 7919 * c.image_id + trials_[c.image_id], &rec_);
        report_.times.registration += timer.ElapsedSeconds();
        if (!r.success) {
          ++report_.num_registration_failures;
          visible_at_failure_[c.image_id] = std::max<size_t>(1, c.num_visible_points);
          LogDebug("model {}: {} not registered: {}", model_, rec_.GetImage(c.image_id).name,
                   r.reason);
          continue;
        }
        LogDebug("model {}: registered {} ({} of {} correspondences, {} trials)", model_,
                 rec_.GetImage(c.image_id).name, r.num_inliers, r.num_correspondences,
                 r.num_trials);
        AfterRegistration(c.image_id);
        registered = true;
        break;
      }
      if (!registered) break;
    }
    // Final adjustment (unless the last global one saw this very model), clean-up and
    // re-triangulation, and the adjustment once more if those changed much.
    if (last_global_ba_images_ != rec_.NumRegImages()) RunGlobalBA("final", o_.final_ba);
    const size_t before = rec_.ComputeNumObservations();
    const size_t changed = FilterAll() + Retriangulate();
    if (changed > o_.final_ba_repeat_change * before) {
      RunGlobalBA("final", o_.final_ba);
      FilterAll();
    }
  }

  void AfterRegistration(image_t image_id) {
    Timer timer;
    const TriangulationStats tri = triangulator_.TriangulateImage(image_id);
    report_.triangulation += tri;
    report_.times.triangulation += timer.ElapsedSeconds();

    bool global_done = false;
    if (o_.loop.enabled) {
      Timer loop_timer;
      LoopClosureReport loop = DetectAndCloseLoop(graph_, image_id, init_image1_, o_.loop,
                                                  o_.random_seed + image_id, &triangulator_, &rec_);
      report_.times.loop_closure += loop_timer.ElapsedSeconds();
      if (loop.detected) {
        if (!loop.closed) {
          LogDebug("model {}: loop at {} not closed: {}", model_, rec_.GetImage(image_id).name,
                   loop.reason);
        }
        const bool corrected = loop.corrected;
        report_.loop_closures.push_back(std::move(loop));
        if (corrected) {
          RunGlobalBA("loop", o_.global_ba);
          FilterAll();
          Retriangulate();
          RunGlobalBA("loop", o_.global_ba);
          FilterAll();
          last_global_ba_images_ = rec_.NumRegImages();
          global_done = true;
        }
      }
    }
    if (!global_done) LocalBA(image_id);

    const size_t n = rec_.NumRegImages();
    if (!global_done && n >= o_.global_ba_images_ratio * last_global_ba_images_ &&
        n >= last_global_ba_images_ + o_.global_ba_min_new_images) {
      RunGlobalBA("global", o_.global_ba);
      FilterAll();
      Retriangulate();
      last_global_ba_images_ = n;
    }
  }

  // The new image and its most covisible registered neighbours.
  void LocalBA(image_t image_id) {
    Timer timer;
    const std::vector<std::pair<size_t, image_t>> ranked = RankCovisibleImages(image_id);
    BundleAdjustmentConfig config = LocalBAConfig(image_id, ranked);
    SetLocalGauge(image_id, ranked, &config);
    const BundleAdjustmentSummary s = RunBundleAdjustment(o_.local_ba, config, &rec_);
    report_.bundle_adjustments.push_back({"local", model_, rec_.NumRegImages(), s});
    report_.times.local_ba += timer.ElapsedSeconds();
    FilterLocalPoints(config.images);
  }

  // The images sharing points with image_id, by (shared points, image id): most first, then the
  // lowest id.
  std::vector<std::pair<size_t, image_t>> RankCovisibleImages(image_t image_id) const {
    std::unordered_map<image_t, size_t> shared;
    for (const Point2D& p : rec_.GetImage(image_id).points2D) {
      if (!p.HasPoint3D()) continue;
      for (const TrackElement& el : rec_.GetPoint3D(p.point3D_id).track) {
        if (el.image_id != image_id) ++shared[el.image_id];
      }
    }
    std::vector<std::pair<size_t, image_t>> ranked;
    for (const auto& [id, count] : shared) ranked.emplace_back(count, id);
    std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    return ranked;
  }

  // What the local adjustment refines: the new image with its best neighbours (local images),
  // or the new image with its points, the old ones held (new image).
  BundleAdjustmentConfig LocalBAConfig(
      image_t image_id, const std::vector<std::pair<size_t, image_t>>& ranked) const {
    BundleAdjustmentConfig config;
    config.images.insert(image_id);
    if (o_.local_ba_mode == IncrementalMapperOptions::LocalBAMode::kLocalImages) {
      for (size_t k = 0;
           k < ranked.size() && config.images.size() < static_cast<size_t>(o_.local_ba_num_images);
           ++k) {
        config.images.insert(ranked[k].second);
      }
      return config;
    }
    for (const Point2D& p : rec_.GetImage(image_id).points2D) {
      if (!p.HasPoint3D()) continue;
      config.points.insert(p.point3D_id);
      if (rec_.GetPoint3D(p.point3D_id).track.size() >
          static_cast<size_t>(o_.local_ba_young_track_length)) {
        config.constant_points.insert(p.point3D_id);
      }
    }
    return config;
  }

  // Up to two registered images outside the local set that observe its points.
  std::set<image_t> OutsideObservers(const BundleAdjustmentConfig& config) const {
    std::set<image_t> observers;
    auto note_observers = [&](point3D_t pid) {
      for (const TrackElement& el : rec_.GetPoint3D(pid).track) {
        if (!config.images.count(el.image_id) && rec_.GetImage(el.image_id).registered) {
          observers.insert(el.image_id);
        }
      }
      return observers.size() >= 2;
    };
    if (!config.points.empty()) {
      for (point3D_t pid : config.points) {
        if (note_observers(pid)) break;
      }
      return observers;
    }
    for (image_t id : config.images) {
      for (const Point2D& p : rec_.GetImage(id).points2D) {
        if (p.HasPoint3D() && note_observers(p.point3D_id)) return observers;
      }
    }
    return observers;
  }

  // Gauge: the images outside the local set that observe the points are held. With fewer than
  // two of them, hold the pose of the best neighbour in the set and the distance to the next
  // (or what the global adjustment holds when the set is the whole model).
  void SetLocalGauge(image_t image_id, const std::vector<std::pair<size_t, image_t>>& ranked,
                     BundleAdjustmentConfig* config) const {
    const std::set<image_t> observers = OutsideObservers(*config);
    if (observers.size() == 1) {
      config->scale_reference_image = *observers.begin();
      config->scale_fixed_image = image_id;
      return;
    }
    if (!observers.empty()) return;
    if (config->images.size() >= rec_.NumRegImages()) {
      SetGlobalGauge(config);
      return;
    }
    // The set's own best neighbour anchors it.
    std::vector<image_t> members;
    for (const auto& [count, id] : ranked) {
      if (config->images.count(id)) members.push_back(id);
    }
    if (!members.empty()) {
      config->constant_poses.insert(members[0]);
      config->scale_reference_image = members[0];
      config->scale_fixed_image = members.size() > 1 ? members[1] : image_id;
    }
  }

  // Merges, completes and filters the points of the local images.
  void FilterLocalPoints(const std::set<image_t>& images) {
    Timer filter_timer;
    std::vector<point3D_t> point_ids;
    for (image_t id : images) {
      for (const Point2D& p : rec_.GetImage(id).points2D) {
        if (p.HasPoint3D()) point_ids.push_back(p.point3D_id);
      }
    }
    std::sort(point_ids.begin(), point_ids.end());
    point_ids.erase(std::unique(point_ids.begin(), point_ids.end()), point_ids.end());
    report_.triangulation += triangulator_.MergeTracks(point_ids);
    report_.triangulation += triangulator_.CompleteTracks(point_ids);
    const ObservationFilterReport f = FilterObservations(o_.filter, point_ids, &rec_);
    report_.filtering.num_observations_removed += f.num_observations_removed;
    report_.filtering.num_points_removed += f.num_points_removed;
    report_.times.filtering += filter_timer.ElapsedSeconds();
  }

  void SetGlobalGauge(BundleAdjustmentConfig* config) const {
    image_t fixed = init_image1_, scale = init_image2_;
    const std::vector<image_t> reg = rec_.RegImageIds();
    if (!rec_.GetImage(fixed).registered) fixed = reg.empty() ? kInvalidImageId : reg[0];
    if (!rec_.GetImage(scale).registered || scale == fixed) {
      scale = kInvalidImageId;
      for (image_t id : reg) {
        if (id != fixed) {
          scale = id;
          break;
        }
      }
    }
    if (fixed != kInvalidImageId) config->constant_poses.insert(fixed);
    config->scale_fixed_image = scale;
    config->scale_reference_image = fixed;
  }

  void RunGlobalBA(const char* kind, const BundleAdjustmentOptions& options) {
    Timer timer;
    BundleAdjustmentConfig config;
    for (image_t id : rec_.RegImageIds()) config.images.insert(id);
    SetGlobalGauge(&config);
    const BundleAdjustmentSummary s =
        std::string(kind) == "final"
            ? RunFinalBundleAdjustment(options, config, o_.final_ba_min_track_length, &rec_)
            : RunBundleAdjustment(options, config, &rec_);
    report_.bundle_adjustments.push_back({kind, model_, rec_.NumRegImages(), s});
    report_.times.global_ba += timer.ElapsedSeconds();
  }

  // Returns the number of observations removed.
  size_t FilterAll() {
    Timer timer;
    const ObservationFilterReport f = FilterObservations(o_.filter, {}, &rec_);
    report_.filtering.num_observations_removed += f.num_observations_removed;
    report_.filtering.num_points_removed += f.num_points_removed;
    // An image left with too few points has lost its pose support: unregister it (it may come
    // back later), unless it is one of the initial pair.
    for (image_t id : rec_.RegImageIds()) {
      if (id == init_image1_ || id == init_image2_) continue;
      if (rec_.GetImage(id).NumPoints3D() <
          static_cast<size_t>(o_.registration.min_num_inliers) / 2) {
        LogDebug("model {}: {} deregistered (too few points left)", model_, rec_.GetImage(id).name);
        rec_.DeRegisterImage(id);
      }
    }
    report_.times.filtering += timer.ElapsedSeconds();
    return f.num_observations_removed;
  }

  // Returns the number of observations added.
  size_t Retriangulate() {
    Timer timer;
    const size_t before = rec_.ComputeNumObservations();
    report_.triangulation += triangulator_.Retriangulate();
    report_.times.retriangulation += timer.ElapsedSeconds();
    const size_t after = rec_.ComputeNumObservations();
    return after > before ? after - before : 0;
  }

  const CorrespondenceGraph& graph_;
  IncrementalMapperOptions o_;
  Reconstruction rec_;
  const std::vector<char>& available_;
  int model_;
  std::set<uint32_t>& tried_pairs_;
  MapperReport& report_;
  Triangulator triangulator_;
  std::vector<int> trials_;
  std::vector<size_t> visible_at_failure_;
  image_t init_image1_ = kInvalidImageId, init_image2_ = kInvalidImageId;
  size_t last_global_ba_images_ = 2;
};

// Models one after the other from the images no model holds yet, until no initial pair is left
// (or after the first, unless options.multiple_models).
void BuildModels(const CorrespondenceGraph& graph, const Reconstruction& images,
                 const IncrementalMapperOptions& options, MapperResult* result_out) {
  MapperResult& result = *result_out;
  MapperReport& report = result.report;
  std::vector<char> available(graph.NumImages() + 1, 0);
  for (const auto& [id, image] : images.Images()) available[id] = 1;
  std::set<uint32_t> tried_pairs;
  for (int m = 0; m < options.max_num_models; ++m) {
    ModelBuilder builder(graph, options, images, available, static_cast<int>(result.models.size()),
                         &tried_pairs, &report);
    if (!builder.Build()) {
      if (result.models.empty()) {
        report.messages.push_back(
            "no valid initial pair: no verified pair has enough inliers with a wide enough "
            "triangulation angle and a non-panoramic geometry");
        LogWarning("mapping: {}", report.messages.back());
      }
      break;
    }
    Reconstruction& model = builder.model();
    const size_t n = model.NumRegImages();
    if (n < static_cast<size_t>(options.min_model_size)) {
      LogInfo("model of {} images discarded (fewer than {})", n, options.min_model_size);
      continue;
    }
    for (image_t id : model.RegImageIds()) available[id] = 0;
    LogInfo("model {}: {} images, {} points", result.models.size(), n, model.NumPoints3D());
    result.models.push_back(std::move(model));
    if (!options.multiple_models) break;
    size_t left = 0;
    for (char a : available) left += a;
    if (left < 2) break;
  }
}

}  // namespace

MapperResult RunIncrementalMapper(const Reconstruction& images,
                                  const std::vector<ImagePairMatches>& pairs,
                                  const IncrementalMapperOptions& options_in) {
  options_in.Check();
  IncrementalMapperOptions options = options_in;
  options.graph.ignore_loop_pairs = options.graph.ignore_loop_pairs || !options.loop.enabled;
  MapperResult result;
  MapperReport& report = result.report;
  Timer total;

  Timer graph_timer;
  const CorrespondenceGraph graph = BuildMapperGraph(images, pairs, options.graph);
  report.graph = graph.statistics();
  report.times.graph = graph_timer.ElapsedSeconds();
  LogInfo(
      "correspondence graph: {} images, {} of {} pairs ({} loop candidates{}), {} tracks "
      "(mean length {:.2f}, {} conflicting matches refused)",
      images.NumImages(), report.graph.num_pairs, report.graph.num_input_pairs,
      report.graph.num_loop_candidates, report.graph.num_ignored_loop_pairs ? ", ignored" : "",
      report.graph.tracks.num_tracks, report.graph.tracks.mean_length,
      report.graph.tracks.num_refused_matches);
  if (graph.pairs().empty()) {
    report.messages.push_back("no verified image pair with enough inlier matches");
    LogWarning("mapping: {}", report.messages.back());
    report.times.total = total.ElapsedSeconds();
    return result;
  }

  BuildModels(graph, images, options, &result);
  std::stable_sort(result.models.begin(), result.models.end(),
                   [](const Reconstruction& a, const Reconstruction& b) {
                     return a.NumRegImages() > b.NumRegImages();
                   });
  if (result.models.size() > 1) {
    report.messages.push_back(
        fmt::format("the scene fell apart into {} models", result.models.size()));
  }
  report.times.total = total.ElapsedSeconds();
  return result;
}

}  // namespace mvr
