// The incremental mapper: from the verified pairs of a set of images to one or more sparse models.
//
//   correspondence graph and tracks -> initial pair (two-view geometry, triangulation, BA) ->
//   repeat: next best view -> registration (P3P RANSAC + refinement) -> triangulation ->
//           loop check (loop_closure.h) -> local BA + filtering + track merging ->
//           global BA + re-triangulation + filtering whenever the model has grown by a factor
//   -> final global BA. Images left over start a new model when they form a valid initial pair.
//
// Each step lives in its own header (tracks, correspondence_graph, initial_pair, next_view,
// image_registration, triangulator, bundle_adjustment, observation_filter, loop_closure,
// pose_graph); this file only sequences them.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/io/match_file.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/correspondence_graph.h"
#include "mvr/sfm/image_registration.h"
#include "mvr/sfm/initial_pair.h"
#include "mvr/sfm/loop_closure.h"
#include "mvr/sfm/next_view.h"
#include "mvr/sfm/observation_filter.h"
#include "mvr/sfm/triangulator.h"

namespace mvr {

struct IncrementalMapperOptions {
  CorrespondenceGraphOptions graph;
  InitialPairOptions init;
  NextViewOptions next_view;
  RegistrationOptions registration;
  TriangulationOptions triangulation;
  ObservationFilterOptions filter;
  LoopClosureOptions loop;  // loop.enabled = false also leaves the loop pairs out of the graph
  BundleAdjustmentOptions local_ba = DefaultLocalBA();
  BundleAdjustmentOptions global_ba = DefaultGlobalBA();
  BundleAdjustmentOptions final_ba = DefaultFinalBA();  // the last global BA of each model
  // Local BA after each registration: kLocalImages adjusts the new image and its
  // local_ba_num_images - 1 most covisible neighbours with every point they see (as COLMAP);
  // kNewImage adjusts the new image and the young points it sees (seen by fewer than
  // local_ba_young_track_length other images), its neighbours and the older points held. The
  // global adjustments refine everything.
  enum class LocalBAMode { kLocalImages, kNewImage };
  LocalBAMode local_ba_mode = LocalBAMode::kNewImage;
  int local_ba_num_images = 6;
  int local_ba_young_track_length = 3;
  double global_ba_images_ratio = 1.5;  // global BA when the model has grown by this factor
  int global_ba_min_new_images = 1;     // ... and by at least this many images
  // An image that failed to register is tried again once it sees this factor more points.
  double retry_visible_ratio = 1.2;
  int max_registration_trials = 8;  // per image and model
  // The final adjustment runs once more when filtering and re-triangulation changed more than
  // this fraction of the observations.
  double final_ba_repeat_change = 0.005;
  // The final adjustments take the poses from tracks of at least this many images
  // (RunFinalBundleAdjustment); 2 = every point.
  int final_ba_min_track_length = 3;
  bool multiple_models = true;  // leftover images may start further models
  int min_model_size = 3;       // smaller models are discarded (their images stay available)
  int max_num_models = 20;
  int num_threads = -1;  // for every bundle adjustment
  uint64_t random_seed = 0;
  void Check() const;

  static BundleAdjustmentOptions DefaultLocalBA();
  static BundleAdjustmentOptions DefaultGlobalBA();
  static BundleAdjustmentOptions DefaultFinalBA();
};

// Time spent per stage, seconds.
struct MapperStageTimes {
  double graph = 0, initialization = 0, next_view = 0, registration = 0, triangulation = 0,
         local_ba = 0, global_ba = 0, filtering = 0, retriangulation = 0, loop_closure = 0,
         total = 0;
};

struct MapperBAEntry {
  std::string kind;  // "init", "local", "global", "loop", "final"
  int model = 0;
  size_t num_registered = 0;  // images registered at the time
  BundleAdjustmentSummary summary;
};

struct MapperReport {
  CorrespondenceGraphStatistics graph;
  std::vector<InitialPairReport> initial_pairs;  // every attempt
  size_t num_registration_attempts = 0;
  size_t num_registration_failures = 0;
  std::vector<MapperBAEntry> bundle_adjustments;
  std::vector<LoopClosureReport> loop_closures;  // every detected loop
  TriangulationStats triangulation;
  ObservationFilterReport filtering;
  MapperStageTimes times;
  std::vector<std::string> messages;  // what went wrong, for the user
};

struct MapperResult {
  std::vector<Reconstruction> models;  // largest first
  MapperReport report;
};

// `images` holds the cameras and every image (unregistered) with its keypoints as points2D; image
// ids are the match file's (1-based, in sequence order). `pairs` are the verified pairs.
MapperResult RunIncrementalMapper(const Reconstruction& images,
                                  const std::vector<ImagePairMatches>& pairs,
                                  const IncrementalMapperOptions& options);

}  // namespace mvr
