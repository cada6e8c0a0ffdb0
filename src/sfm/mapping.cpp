#include "mvr/sfm/mapping.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/camera_models.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/correspondence_graph.h"
#include "mvr/sfm/observation_filter.h"
#include "mvr/sfm/triangulator.h"

namespace mvr {

void CameraOptions::Check() const {
  const CameraModelId id = CameraModelIdFromName(model);
  MVR_CHECK_OPTION(id != CameraModelId::kInvalid, "camera.model",
                   "unknown camera model '" + model +
                       "' (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV)");
  if (!params.empty()) {
    const int n = CameraModelNumParams(id);
    MVR_CHECK_OPTION(
        static_cast<int>(params.size()) == n, "camera.params",
        fmt::format("{} takes {} parameters ({}), got {}", model, n,
                    VisitCameraModel(id, [](auto m) { return decltype(m)::kParamsInfo; }),
                    params.size()));
    for (double p : params) {
      MVR_CHECK_OPTION(std::isfinite(p), "camera.params", "parameters must be finite");
    }
  }
  MVR_CHECK_OPTION(principal_point_max_std_deg > 0 && principal_point_max_std_deg < 90,
                   "sparse.principal_point_max_std_deg", "must be in (0, 90)");
}

const char* MapperTypeName(MapperType type) {
  switch (type) {
    case MapperType::kIncremental:
      return "incremental";
    case MapperType::kGlobal:
      return "global";
    case MapperType::kAuto:
      return "auto";
  }
  return "unknown";
}

bool ParseMapperType(const std::string& name, MapperType* type) {
  for (MapperType t : {MapperType::kIncremental, MapperType::kGlobal, MapperType::kAuto}) {
    if (name == MapperTypeName(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

const char* PartitionModeName(PartitionMode mode) {
  switch (mode) {
    case PartitionMode::kOff:
      return "off";
    case PartitionMode::kOn:
      return "on";
    case PartitionMode::kAuto:
      return "auto";
  }
  return "unknown";
}

bool ParsePartitionMode(const std::string& name, PartitionMode* mode) {
  for (PartitionMode m : {PartitionMode::kOff, PartitionMode::kOn, PartitionMode::kAuto}) {
    if (name == PartitionModeName(m)) {
      *mode = m;
      return true;
    }
  }
  return false;
}

void MappingOptions::Check() const {
  camera.Check();
  mapper.Check();
  global.Check();
  calibration.Check();
  MVR_CHECK_OPTION(partition_min_views >= 2, "sparse.partition_min_views", "must be >= 2");
  partitioned.partition.Check();
  partitioned.alignment.Check();
}

Reconstruction MakeMappingInput(const MatchSet& matches, const std::vector<FeatureSet>& features,
                                const CameraOptions& options) {
  options.Check();
  if (features.size() != matches.image_names.size()) {
    throw InputError("features", 0, "count",
                     fmt::format("{} feature sets for {} images in the match file", features.size(),
                                 matches.image_names.size()));
  }
  const CameraModelId model = CameraModelIdFromName(options.model);
  if (!options.params.empty()) {
    std::vector<int> widths, heights;
    for (const FeatureSet& f : features) {
      widths.push_back(f.image_width);
      heights.push_back(f.image_height);
    }
    const std::string why = ImagesOfAnotherSize(Camera(), matches.image_names, widths, heights);
    if (!why.empty()) throw OptionError("camera.params", why);
  }
  Reconstruction rec;
  std::map<std::tuple<int, int, std::string>, camera_t> camera_of_group;
  for (size_t i = 0; i < features.size(); ++i) {
    const FeatureSet& f = features[i];
    const std::string& name = matches.image_names[i];
    if (f.image_width <= 0 || f.image_height <= 0) {
      throw InputError(name, 0, "image_width/image_height",
                       "the feature set does not record the image size");
    }
    camera_t camera_id = kInvalidCameraId;
    const bool known = !options.params.empty();
    const auto group = options.camera_group.find(name);
    const auto key = std::make_tuple(
        f.image_width, f.image_height,
        known || group == options.camera_group.end() ? std::string() : group->second);
    if (options.single_camera) {
      auto it = camera_of_group.find(key);
      if (it != camera_of_group.end()) camera_id = it->second;
    }
    if (camera_id == kInvalidCameraId) {
      camera_id = static_cast<camera_t>(rec.NumCameras() + 1);
      const auto prior = options.prior_focal_px.find(name);
      const bool has_prior = !known && prior != options.prior_focal_px.end() && prior->second > 0;
      Camera camera =
          Camera::Create(camera_id, model,
                         has_prior ? prior->second : 1.2 * std::max(f.image_width, f.image_height),
                         f.image_width, f.image_height);
      camera.has_prior_focal_length = has_prior;
      if (known) {
        camera.params = options.params;
        camera.has_prior_focal_length = true;
      }
      std::string why;
      if (!camera.VerifyParams(&why)) throw OptionError("camera.params", why);
      rec.AddCamera(camera);
      camera_of_group[key] = camera_id;
    }
    Image image;
    image.image_id = static_cast<image_t>(i + 1);
    image.camera_id = camera_id;
    image.name = name;
    image.points2D.resize(f.keypoints.size());
    for (size_t k = 0; k < f.keypoints.size(); ++k) {
      image.points2D[k].xy = Eigen::Vector2d(f.keypoints[k].x, f.keypoints[k].y);
    }
    rec.AddImage(std::move(image));
  }
  return rec;
}

namespace {

IncrementalMapperOptions ResolveMapperOptions(const MappingOptions& options) {
  IncrementalMapperOptions m = options.mapper;
  m.num_threads = options.num_threads;
  m.random_seed = options.random_seed;
  m.loop.enabled = options.loop_closing && m.loop.enabled;
  m.graph.ignore_loop_pairs = m.graph.ignore_loop_pairs || !options.loop_closing;
  const bool refine = options.camera.params.empty() || options.camera.refine_intrinsics;
  for (BundleAdjustmentOptions* ba : {&m.global_ba, &m.final_ba}) {
    ba->refine_focal_length = refine;
    ba->refine_extra_params = refine;
    ba->refine_principal_point = refine && options.camera.refine_principal_point;
  }
  m.local_ba.refine_focal_length = false;
  m.local_ba.refine_extra_params = false;
  m.local_ba.refine_principal_point = false;
  return m;
}

// Keypoints of one image at the same position (a SIFT location with several orientations) are
// one observation: every match to a duplicate is moved to the first keypoint at that position.
// Without it the copies' matches look like conflicts (two keypoints of one image in a track),
// the track builder refuses them, and one scene point is split into several short tracks.
std::vector<ImagePairMatches> MergeDuplicateKeypoints(const Reconstruction& images,
                                                      const std::vector<ImagePairMatches>& pairs,
                                                      size_t* num_moved) {
  std::map<image_t, std::vector<point2D_t>> canonical;
  for (const auto& [id, image] : images.Images()) {
    std::vector<point2D_t> order(image.points2D.size());
    std::iota(order.begin(), order.end(), 0);
    auto key = [&](point2D_t k) {
      return std::make_pair(image.points2D[k].xy.x(), image.points2D[k].xy.y());
    };
    std::stable_sort(order.begin(), order.end(),
                     [&](point2D_t a, point2D_t b) { return key(a) < key(b); });
    std::vector<point2D_t>& c = canonical[id];
    c.resize(order.size());
    for (size_t r = 0; r < order.size(); ++r) {
      c[order[r]] = (r > 0 && key(order[r]) == key(order[r - 1])) ? c[order[r - 1]] : order[r];
    }
  }
  std::vector<ImagePairMatches> out = pairs;
  *num_moved = 0;
  for (ImagePairMatches& p : out) {
    auto c1 = canonical.find(p.image_id1), c2 = canonical.find(p.image_id2);
    if (c1 == canonical.end() || c2 == canonical.end()) continue;
    FeatureMatches& m = p.geometry.inlier_matches;
    std::set<std::pair<point2D_t, point2D_t>> seen;
    FeatureMatches kept;
    kept.reserve(m.size());
    for (FeatureMatch f : m) {
      if (f.idx1 >= c1->second.size() || f.idx2 >= c2->second.size()) {
        kept.push_back(f);  // out of range: the graph reports it
        continue;
      }
      const FeatureMatch g{c1->second[f.idx1], c2->second[f.idx2]};
      *num_moved += g.idx1 != f.idx1 || g.idx2 != f.idx2;
      if (seen.insert({g.idx1, g.idx2}).second) kept.push_back(g);
    }
    m = std::move(kept);
  }
  return out;
}

// The global mapper shares the incremental one's graph, triangulation, filter and BA settings.
GlobalMapperOptions ResolveGlobalOptions(const MappingOptions& options,
                                         const IncrementalMapperOptions& m) {
  GlobalMapperOptions g = options.global;
  g.graph = m.graph;
  g.graph.ignore_loop_pairs = false;  // every pair counts in a global view graph
  g.triangulation = m.triangulation;
  g.filter = m.filter;
  g.ba = m.global_ba;
  g.final_ba = m.final_ba;
  g.final_ba_min_track_length = m.final_ba_min_track_length;
  g.num_threads = options.num_threads;
  g.random_seed = options.random_seed;
  return g;
}

// Images with at least one usable verified pair: what a mapper can hope to register.
size_t NumConnectedImages(const std::vector<ImagePairMatches>& pairs, int min_num_inliers) {
  std::set<image_t> ids;
  for (const ImagePairMatches& p : pairs) {
    if (p.geometry.config == TwoViewConfig::kDegenerate ||
        p.geometry.config == TwoViewConfig::kUndefined ||
        static_cast<int>(p.geometry.inlier_matches.size()) < min_num_inliers) {
      continue;
    }
    ids.insert(p.image_id1);
    ids.insert(p.image_id2);
  }
  return ids.size();
}

// Median angle between the relative rotations of the images two models share (gauge-free: each
// pair of shared images compared, at most kMaxShared of them); -1 with fewer than two.
double MedianRotationDisagreementDeg(const Reconstruction& a, const Reconstruction& b) {
  constexpr size_t kMaxShared = 64;
  std::vector<image_t> shared;
  for (image_t id : a.RegImageIds()) {
    if (b.HasImage(id) && b.GetImage(id).registered) shared.push_back(id);
  }
  if (shared.size() < 2) return -1.0;
  if (shared.size() > kMaxShared) {
    std::vector<image_t> spread;
    for (size_t k = 0; k < kMaxShared; ++k)
      spread.push_back(shared[k * shared.size() / kMaxShared]);
    shared.swap(spread);
  }
  std::vector<double> angles;
  for (size_t i = 0; i < shared.size(); ++i) {
    for (size_t j = i + 1; j < shared.size(); ++j) {
      const Eigen::Quaterniond ra = a.GetImage(shared[j]).cam_from_world.rotation *
                                    a.GetImage(shared[i]).cam_from_world.rotation.inverse();
      const Eigen::Quaterniond rb = b.GetImage(shared[j]).cam_from_world.rotation *
                                    b.GetImage(shared[i]).cam_from_world.rotation.inverse();
      angles.push_back(ra.angularDistance(rb) * 180.0 / M_PI);
    }
  }
  std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
  return angles[angles.size() / 2];
}

MappingModelSummary SummarizeModel(const Reconstruction& model) {
  MappingModelSummary s;
  for (image_t id : model.RegImageIds()) s.registered.push_back(model.GetImage(id).name);
  std::sort(s.registered.begin(), s.registered.end());
  s.num_registered = s.registered.size();
  s.num_points = model.NumPoints3D();
  s.num_observations = model.ComputeNumObservations();
  s.mean_track_length = model.ComputeMeanTrackLength();
  s.mean_reprojection_error = model.ComputeMeanReprojectionError();
  for (const auto& [id, camera] : model.Cameras()) s.cameras.push_back(camera);
  return s;
}

nlohmann::json BAJson(const MapperBAEntry& e) {
  const BundleAdjustmentSummary& s = e.summary;
  return {{"kind", e.kind},
          {"model", e.model},
          {"registered_images", e.num_registered},
          {"success", s.success},
          {"iterations", s.num_iterations},
          {"seconds", s.seconds},
          {"seconds_per_iteration", s.SecondsPerIteration()},
          {"initial_cost", s.initial_cost},
          {"final_cost", s.final_cost},
          {"residuals", s.num_residuals},
          {"variable_images", s.num_variable_images},
          {"constant_images", s.num_constant_images},
          {"points", s.num_points},
          {"linear_solver", s.linear_solver}};
}

}  // namespace

GlobalModelChoice ChooseGlobalModel(const std::vector<Reconstruction>& global,
                                    const std::vector<Reconstruction>& incremental) {
  // Wider than the rotation error of a drifting but usable incremental model, far below that of
  // a mirrored one.
  constexpr double kMaxDisagreementDeg = 3.0;
  const size_t ng = global.empty() ? 0 : global[0].NumRegImages();
  const size_t ni = incremental.empty() ? 0 : incremental[0].NumRegImages();
  if (ng == 0) return {false, "the global mapper gave no model"};
  if (ni == 0) return {true, "the incremental mapper gave no model"};
  size_t shared = 0;
  for (image_t id : incremental[0].RegImageIds()) {
    if (global[0].HasImage(id) && global[0].GetImage(id).registered) ++shared;
  }
  if (2 * shared < ni) {
    return {false, fmt::format("the global model holds only {} of the incremental model's {} views",
                               shared, ni)};
  }
  const double disagreement = MedianRotationDisagreementDeg(global[0], incremental[0]);
  if (disagreement > kMaxDisagreementDeg) {
    return {false,
            fmt::format("the two models' rotations of their {} shared views differ by {:.2f} "
                        "deg (median), more than {:.1f}",
                        shared, disagreement, kMaxDisagreementDeg)};
  }
  const std::string agree =
      disagreement < 0
          ? std::string()
          : fmt::format(", agreeing to {:.2f} deg on {} shared views", disagreement, shared);
  if (ng != ni) {
    return {ng > ni, fmt::format("{} against {} views{}", ng, ni, agree)};
  }
  if (incremental.size() != 1) return {false, fmt::format("{} views each", ng)};
  const double eg = global[0].ComputeMeanReprojectionError();
  const double ei = incremental[0].ComputeMeanReprojectionError();
  return {eg < ei, fmt::format("{} views each{}, mean reprojection error {:.3f} against {:.3f} px",
                               ng, agree, eg, ei)};
}

namespace {

// CameraOptions::principal_point_if_determined on one finished model: a trial adjustment of a
// copy that also refines the principal points, with their covariance; the copy replaces the model
// only when every refined principal point is determined.
PrincipalPointRefinement RefinePrincipalPointIfDetermined(const CameraOptions& camera,
                                                          BundleAdjustmentOptions ba,
                                                          int min_track_length,
                                                          Reconstruction* model) {
  PrincipalPointRefinement r;
  const std::vector<image_t> reg = model->RegImageIds();
  if (reg.size() < 3) {
    r.reason = "fewer than 3 registered views";
    return r;
  }
  r.tried = true;
  Reconstruction trial = *model;
  ba.refine_focal_length = ba.refine_principal_point = ba.refine_extra_params = true;
  ba.compute_intrinsics_std = true;
  BundleAdjustmentConfig config;
  config.images.insert(reg.begin(), reg.end());
  // Gauge: the view with the most points held, the scale by its distance to another view.
  image_t fixed = reg[0];
  for (image_t id : reg) {
    if (trial.GetImage(id).NumPoints3D() > trial.GetImage(fixed).NumPoints3D()) fixed = id;
  }
  config.constant_poses.insert(fixed);
  config.scale_reference_image = fixed;
  config.scale_fixed_image = reg[0] == fixed ? reg[1] : reg[0];
  const BundleAdjustmentSummary s = RunFinalBundleAdjustment(ba, config, min_track_length, &trial);
  r.seconds = s.seconds;
  r.seconds_covariance = s.seconds_covariance;
  if (!s.success) {
    r.reason = "the adjustment failed: " + s.message;
    return r;
  }
  std::set<camera_t> used;
  for (image_t id : reg) used.insert(trial.GetImage(id).camera_id);
  bool determined = true;
  for (camera_t id : used) {
    PrincipalPointRefinement::CameraEntry e;
    e.camera_id = id;
    const Camera& before = model->GetCamera(id);
    const Camera& after = trial.GetCamera(id);
    e.cx_before = before.PrincipalPointX();
    e.cy_before = before.PrincipalPointY();
    e.cx = after.PrincipalPointX();
    e.cy = after.PrincipalPointY();
    const auto it = s.intrinsics_std.find(id);
    if (it != s.intrinsics_std.end()) {
      VisitCameraModel(after.model_id, [&](auto m) {
        using M = decltype(m);
        e.std_cx = it->second[M::kCx];
        e.std_cy = it->second[M::kCy];
      });
    }
    const double max_std_px =
        std::tan(camera.principal_point_max_std_deg * M_PI / 180.0) * after.MeanFocalLength();
    determined = determined && e.std_cx >= 0 && e.std_cy >= 0 && e.std_cx <= max_std_px &&
                 e.std_cy <= max_std_px;
    r.cameras.push_back(e);
  }
  r.kept = determined;
  r.reason = determined ? "every principal point determined"
                        : fmt::format(
                              "a principal point is not determined (standard deviation "
                              "above {} deg at the focal length, or unknown): kept as it "
                              "was",
                              camera.principal_point_max_std_deg);
  for (const auto& e : r.cameras) {
    LogInfo(
        "mapping: camera {} principal point ({:.2f}, {:.2f}) -> ({:.2f}, {:.2f}), std ({:.3f}, "
        "{:.3f}) px: {} ({:.2f} s, covariance {:.2f} s)",
        e.camera_id, e.cx_before, e.cy_before, e.cx, e.cy, e.std_cx, e.std_cy,
        r.kept ? "kept" : "not kept", r.seconds, r.seconds_covariance);
  }
  if (r.kept) *model = std::move(trial);
  return r;
}

}  // namespace

namespace {

// The mapper (or, for kAuto, the mappers) of mapper_type on one set of pairs: the whole input, or
// one cluster of the partitioned mapper.
MapperResult MapViews(const Reconstruction& input, const std::vector<ImagePairMatches>& merged,
                      const MappingOptions& options, const IncrementalMapperOptions& m,
                      bool calibrated, MappingSummary* summary, MappingResult* result) {
  MapperResult mapped;
  if (options.mapper_type == MapperType::kGlobal) {
    mapped = RunGlobalMapper(input, merged, ResolveGlobalOptions(options, m), &summary->global);
    summary->mapper_name = "global";
    summary->ran_global = true;
    summary->mapper_reason = "sparse.mapper is global";
  } else {
    mapped = RunIncrementalMapper(input, merged, m);
    summary->mapper_reason = "sparse.mapper is incremental";
    if (options.mapper_type == MapperType::kAuto) {
      const size_t connected = NumConnectedImages(merged, m.graph.min_num_inliers);
      const size_t registered = mapped.models.empty() ? 0 : mapped.models[0].NumRegImages();
      const bool incomplete = registered < connected || mapped.models.size() > 1;
      if (incomplete && !calibrated) {
        // The view graph's relative rotations come from essential matrices of guessed
        // intrinsics then, and a guess far off the truth turns them (a mirrored model).
        summary->mapper_reason = fmt::format(
            "auto: the incremental mapper registered {} of {} connected views; no global mapper "
            "with focal lengths that neither the input nor the view graph gives (sparse.mapper "
            "global forces it)",
            registered, connected);
      } else if (incomplete) {
        const std::string why =
            mapped.models.size() > 1
                ? fmt::format("the incremental mapper gave {} models", mapped.models.size())
                : fmt::format("the incremental mapper registered {} of {} connected views",
                              registered, connected);
        LogInfo("mapping: {}: running the global mapper too", why);
        MapperResult global =
            RunGlobalMapper(input, merged, ResolveGlobalOptions(options, m), &summary->global);
        summary->ran_global = true;
        const auto [take, because] = ChooseGlobalModel(global.models, mapped.models);
        summary->mapper_reason = fmt::format("auto: {}; kept the {} model ({})", why,
                                             take ? "global" : "incremental", because);
        LogInfo("mapping: {}", summary->mapper_reason);
        if (take) {
          std::swap(mapped, global);
          summary->mapper_name = "global";
          result->alternative_mapper = "incremental";
        } else {
          result->alternative_mapper = "global";
        }
        result->alternative_models = std::move(global.models);
      } else {
        summary->mapper_reason = fmt::format(
            "auto: the incremental mapper registered all {} connected views", connected);
      }
    }
  }
  return mapped;
}

}  // namespace

MappingResult RunMapping(const MatchSet& matches, const std::vector<FeatureSet>& features,
                         const MappingOptions& options, const MappingProcess& process) {
  options.Check();
  Timer timer;
  MappingResult result;
  Reconstruction input = MakeMappingInput(matches, features, options.camera);
  const IncrementalMapperOptions m = ResolveMapperOptions(options);
  MappingSummary& summary = result.summary;
  size_t moved = 0;
  std::vector<ImagePairMatches> merged = MergeDuplicateKeypoints(input, matches.pairs, &moved);
  LogDebug("mapping: {} matches moved to the first keypoint at their position", moved);
  bool calibrated = !options.camera.params.empty();
  if (!calibrated && options.calibrate_from_view_graph) {
    ViewGraphCalibrationOptions co = options.calibration;
    co.random_seed = options.random_seed;
    summary.calibration = CalibrateFromViewGraph(co, &input, &merged);
    calibrated = summary.calibration.all_calibrated;
    LogInfo("mapping: {}", summary.calibration.Brief());
  }
  MapperResult mapped;
  const size_t connected = NumConnectedImages(merged, m.graph.min_num_inliers);
  const bool partition = options.partition == PartitionMode::kOn ||
                         (options.partition == PartitionMode::kAuto &&
                          connected >= static_cast<size_t>(options.partition_min_views));
  if (!partition && !process.merges) {
    // Another process maps the whole view graph.
    return result;
  }
  if (partition) {
    PartitionedMapperOptions po = options.partitioned;
    po.refinement = m;
    po.partition.random_seed = options.random_seed;
    // The threads split between the clusters mapped at once (in a process of a distributed
    // mapping: its clusters one at a time, each with all its threads).
    const int threads = ResolveNumThreads(options.num_threads);
    if (process.clusters) po.num_parallel_clusters = 1;
    if (po.num_parallel_clusters <= 0) po.num_parallel_clusters = threads;
    MappingOptions cluster_options = options;
    cluster_options.num_threads = std::max(1, threads / po.num_parallel_clusters);
    IncrementalMapperOptions cluster_mapper = m;
    cluster_mapper.num_threads = cluster_options.num_threads;
    const ClusterMapper map_cluster = [&](const Reconstruction& images,
                                          const std::vector<ImagePairMatches>& pairs) {
      MappingSummary s;
      MappingResult r;
      return MapViews(images, pairs, cluster_options, cluster_mapper, calibrated, &s, &r);
    };
    mapped =
        RunPartitionedMapper(input, merged, po, map_cluster, &summary.partition, process.clusters);
    summary.partitioned = true;
    if (!process.merges) return result;  // its clusters are mapped; another process merges
    summary.mapper_name = MapperTypeName(options.mapper_type);
    summary.mapper_reason = fmt::format(
        "partitioned ({}; sparse.partition {}, {} connected views): {} clusters of at most {} "
        "views mapped by the {} mapper ({} at a time), {} refused at the merge",
        summary.partition.method, PartitionModeName(options.partition), connected,
        summary.partition.clusters.size(), po.partition.max_cluster_views,
        MapperTypeName(options.mapper_type), po.num_parallel_clusters,
        summary.partition.num_refused);
  } else {
    mapped = MapViews(input, merged, options, m, calibrated, &summary, &result);
  }
  result.models = std::move(mapped.models);
  std::vector<PrincipalPointRefinement> principal_points(result.models.size());
  if (options.camera.params.empty() && !options.camera.refine_principal_point &&
      options.camera.principal_point_if_determined) {
    for (size_t k = 0; k < result.models.size(); ++k) {
      principal_points[k] = RefinePrincipalPointIfDetermined(
          options.camera, m.final_ba, m.final_ba_min_track_length, &result.models[k]);
    }
  }
  summary.mapper = std::move(mapped.report);
  summary.messages = summary.mapper.messages;
  summary.num_images = input.NumImages();
  std::vector<char> registered(input.NumImages() + 1, 0);
  for (size_t k = 0; k < result.models.size(); ++k) {
    for (image_t id : result.models[k].RegImageIds()) registered[id] = 1;
    summary.models.push_back(SummarizeModel(result.models[k]));
    summary.models.back().principal_point = principal_points[k];
  }
  for (const auto& [id, image] : input.Images()) {
    if (!registered[id]) summary.unregistered.push_back(image.name);
  }
  summary.success = !result.models.empty();
  if (!summary.unregistered.empty() && summary.success) {
    summary.messages.push_back(fmt::format("{} of {} images not registered",
                                           summary.unregistered.size(), summary.num_images));
  }
  summary.seconds_mapping = timer.ElapsedSeconds();
  return result;
}

MappingResult TriangulateWithKnownPoses(const MatchSet& matches,
                                        const std::vector<FeatureSet>& features,
                                        const Reconstruction& known,
                                        const MappingOptions& options) {
  options.Check();
  Timer timer;
  MappingResult result;
  Reconstruction rec = MakeMappingInput(matches, features, options.camera);
  MappingSummary& summary = result.summary;
  summary.num_images = rec.NumImages();
  // Cameras and poses of the known model, matched by image name.
  std::map<camera_t, camera_t> camera_of_known;
  std::vector<std::pair<image_t, Rigid3d>> poses;
  for (const auto& [id, image] : rec.Images()) {
    const Image* k = known.FindImageWithName(image.name);
    if (!k || !k->registered) {
      summary.unregistered.push_back(image.name);
      continue;
    }
    Camera camera = known.GetCamera(k->camera_id);
    auto it = camera_of_known.find(k->camera_id);
    if (it == camera_of_known.end()) {
      camera.camera_id = static_cast<camera_t>(1000000 + k->camera_id);
      rec.AddCamera(camera);
      it = camera_of_known.emplace(k->camera_id, camera.camera_id).first;
    }
    rec.GetImage(id).camera_id = it->second;
    poses.emplace_back(id, k->cam_from_world);
  }
  for (const auto& [id, pose] : poses) rec.RegisterImage(id, pose);
  if (poses.size() < 2) {
    summary.messages.push_back("fewer than two images have a known pose");
    return result;
  }
  const IncrementalMapperOptions m = ResolveMapperOptions(options);
  std::vector<uint32_t> num_points2D(matches.image_names.size(), 0);
  for (const auto& [id, image] : rec.Images()) {
    num_points2D[id - 1] = static_cast<uint32_t>(image.points2D.size());
  }
  CorrespondenceGraph graph;
  graph.Build(num_points2D, matches.pairs, m.graph);
  Triangulator triangulator(graph, &rec, m.triangulation);
  for (const auto& [id, pose] : poses) triangulator.TriangulateImage(id);
  triangulator.Retriangulate();
  // Points only: every pose (and the intrinsics) held.
  BundleAdjustmentOptions ba = m.final_ba;
  ba.refine_focal_length = ba.refine_principal_point = ba.refine_extra_params = false;
  BundleAdjustmentConfig config;
  for (const auto& [id, pose] : poses) {
    config.images.insert(id);
    config.constant_poses.insert(id);
  }
  for (int round = 0; round < 2; ++round) {
    const BundleAdjustmentSummary b = RunBundleAdjustment(ba, config, &rec);
    LogInfo("known poses: points-only BA {}", b.Brief());
    FilterObservations(m.filter, {}, &rec);
  }
  // Unused cameras (the feature sizes' guesses) are left in; only registered images matter.
  summary.models.push_back(SummarizeModel(rec));
  result.models.push_back(std::move(rec));
  summary.success = result.models[0].NumPoints3D() > 0;
  summary.seconds_mapping = timer.ElapsedSeconds();
  return result;
}

std::string MappingSummary::Brief() const {
  std::string s;
  if (!success) {
    s = "mapping failed";
    for (const std::string& m : messages) s += ": " + m;
    return s;
  }
  s = fmt::format(
      "{} model(s); model 0: {} of {} images, {} points, mean track length {:.2f}, "
      "mean reprojection error {:.3f} px; mapping {:.2f} s",
      models.size(), models[0].num_registered, num_images, models[0].num_points,
      models[0].mean_track_length, models[0].mean_reprojection_error, seconds_mapping);
  if (!unregistered.empty()) s += fmt::format("; {} image(s) unregistered", unregistered.size());
  return s;
}

std::string MappingSummary::ToJson() const {
  nlohmann::json j;
  j["success"] = success;
  j["num_images"] = num_images;
  j["unregistered"] = unregistered;
  j["messages"] = messages;
  j["mapper"] = {{"kept", mapper_name}, {"reason", mapper_reason}};
  if (!calibration.camera_ids.empty()) {
    nlohmann::json cams = nlohmann::json::array();
    for (size_t i = 0; i < calibration.cameras.size(); ++i) {
      const FocalCameraEstimate& e = calibration.cameras[i];
      cams.push_back({{"camera_id", calibration.camera_ids[i]},
                      {"focal", e.focal},
                      {"reliable", e.reliable},
                      {"pairs", e.num_pairs},
                      {"informative_pairs", e.num_informative_pairs},
                      {"agreeing_pairs", e.num_agreeing_pairs},
                      {"reason", e.reason}});
    }
    j["view_graph_calibration"] = {{"fundamental_matrices", calibration.num_pairs_used},
                                   {"cameras_calibrated", calibration.num_cameras_calibrated},
                                   {"poses_rederived", calibration.num_pairs_reposed},
                                   {"cameras", cams}};
  }
  if (ran_global) {
    j["global_mapper"] = {{"view_graph_pairs", global.num_view_graph_pairs},
                          {"component_images", global.num_component_images},
                          {"rotation_outlier_pairs", global.num_rotation_outliers},
                          {"triplet_rejected_pairs", global.num_triplet_rejected},
                          {"triangles_adjusted", global.num_triangles_adjusted},
                          {"pairs_from_triangles", global.num_pairs_from_triangles},
                          {"pairs_changed_by_triangles", global.num_pairs_changed},
                          {"rotation_residual_deg_median", global.rotation_residual_deg_median},
                          {"positioning_tracks", global.num_positioning_tracks},
                          {"seconds_rotation", global.seconds_rotation},
                          {"seconds_positioning", global.seconds_positioning},
                          {"seconds_refinement", global.seconds_refinement}};
  }
  if (partitioned) {
    nlohmann::json clusters = nlohmann::json::array();
    for (const auto& c : partition.clusters) {
      clusters.push_back({{"views", c.num_images},
                          {"own_views", c.num_own},
                          {"overlap_views", c.num_overlap},
                          {"registered", c.num_registered},
                          {"models", c.num_models},
                          {"seconds", c.seconds}});
    }
    nlohmann::json merges = nlohmann::json::array();
    for (const auto& e : partition.merges) {
      const ModelAlignment& a = e.alignment;
      merges.push_back({{"cluster", e.cluster},
                        {"model", e.model},
                        {"merged_views_before", e.merged_before},
                        {"accepted", a.success},
                        {"reason", a.reason},
                        {"shared_views", a.num_shared},
                        {"inliers", a.num_inliers},
                        {"scale", a.target_from_source.scale},
                        {"rotation_residual_deg_median", a.rotation_error_deg_median},
                        {"center_residual_rel_median", a.center_error_rel_median}});
    }
    j["partition"] = {{"method", partition.method},
                      {"edge_cut_matches", partition.edge_cut},
                      {"refused", partition.num_refused},
                      {"root", partition.root},
                      {"root_agreement", partition.root_agreement},
                      {"clusters", clusters},
                      {"merges", merges},
                      {"seconds_partition", partition.seconds_partition},
                      {"seconds_clusters", partition.seconds_clusters},
                      {"seconds_merge", partition.seconds_merge},
                      {"seconds_refinement", partition.seconds_refinement}};
  }
  nlohmann::json models_json = nlohmann::json::array();
  for (const MappingModelSummary& m : models) {
    nlohmann::json cams = nlohmann::json::array();
    for (const Camera& c : m.cameras) {
      cams.push_back({{"camera_id", c.camera_id},
                      {"model", c.ModelName()},
                      {"width", c.width},
                      {"height", c.height},
                      {"params", c.params}});
    }
    nlohmann::json pp = {{"tried", m.principal_point.tried},
                         {"kept", m.principal_point.kept},
                         {"reason", m.principal_point.reason},
                         {"seconds", m.principal_point.seconds},
                         {"seconds_covariance", m.principal_point.seconds_covariance}};
    for (const auto& e : m.principal_point.cameras) {
      pp["cameras"].push_back({{"camera_id", e.camera_id},
                               {"before", {e.cx_before, e.cy_before}},
                               {"refined", {e.cx, e.cy}},
                               {"std_px", {e.std_cx, e.std_cy}}});
    }
    models_json.push_back({{"num_registered", m.num_registered},
                           {"principal_point", pp},
                           {"registered", m.registered},
                           {"num_points", m.num_points},
                           {"num_observations", m.num_observations},
                           {"mean_track_length", m.mean_track_length},
                           {"mean_reprojection_error_px", m.mean_reprojection_error},
                           {"cameras", cams}});
  }
  j["models"] = models_json;
  if (ground_truth.available) {
    j["ground_truth"] = {{"num_gt_images", ground_truth.num_gt_images},
                         {"num_registered", ground_truth.num_registered},
                         {"rotation_error_deg_median", ground_truth.rotation_error_deg_median},
                         {"center_error_rel_median", ground_truth.center_error_rel_median},
                         {"auc_3deg", ground_truth.auc_3deg},
                         {"final_drift_rel", ground_truth.final_drift_rel},
                         {"final_drift_rotation_deg", ground_truth.final_drift_rotation_deg}};
  }
  const MapperStageTimes& t = mapper.times;
  j["seconds"] = {{"reading", seconds_reading},
                  {"mapping", seconds_mapping},
                  {"writing", seconds_writing},
                  {"graph", t.graph},
                  {"initialization", t.initialization},
                  {"next_view", t.next_view},
                  {"registration", t.registration},
                  {"triangulation", t.triangulation},
                  {"local_ba", t.local_ba},
                  {"global_ba", t.global_ba},
                  {"filtering", t.filtering},
                  {"retriangulation", t.retriangulation},
                  {"loop_closure", t.loop_closure},
                  {"mapper_total", t.total}};
  const CorrespondenceGraphStatistics& g = mapper.graph;
  j["graph"] = {{"input_pairs", g.num_input_pairs},
                {"pairs", g.num_pairs},
                {"weak_pairs", g.num_weak_pairs},
                {"loop_candidates", g.num_loop_candidates},
                {"ignored_loop_pairs", g.num_ignored_loop_pairs},
                {"tracks", g.tracks.num_tracks},
                {"mean_track_length", g.tracks.mean_length},
                {"max_track_length", g.tracks.max_length},
                {"refused_matches", g.tracks.num_refused_matches},
                {"dropped_tracks", g.tracks.num_dropped_tracks}};
  j["registration"] = {{"attempts", mapper.num_registration_attempts},
                       {"failures", mapper.num_registration_failures}};
  j["triangulation"] = {{"continued", mapper.triangulation.num_continued},
                        {"created", mapper.triangulation.num_created},
                        {"completed", mapper.triangulation.num_completed},
                        {"merged", mapper.triangulation.num_merged}};
  j["filtering"] = {{"observations_removed", mapper.filtering.num_observations_removed},
                    {"points_removed", mapper.filtering.num_points_removed}};
  nlohmann::json init = nlohmann::json::array();
  for (const InitialPairReport& r : mapper.initial_pairs) {
    init.push_back({{"image_id1", r.image_id1},
                    {"image_id2", r.image_id2},
                    {"success", r.success},
                    {"reason", r.reason},
                    {"points", r.num_points},
                    {"median_tri_angle_deg", r.median_tri_angle_deg},
                    {"pose_reestimated", r.pose_reestimated}});
  }
  j["initial_pairs"] = init;
  nlohmann::json loops = nlohmann::json::array();
  for (const LoopClosureReport& l : mapper.loop_closures) {
    loops.push_back({{"image_id", l.image_id},
                     {"loop_image_id", l.loop_image_id},
                     {"closed", l.closed},
                     {"corrected", l.corrected},
                     {"reason", l.reason},
                     {"duplicates", l.num_duplicates},
                     {"sim3_inliers", l.num_sim3_inliers},
                     {"reprojection_inliers", l.num_reproj_inliers},
                     {"correction_rotation_deg", l.correction_rotation_deg},
                     {"correction_scale", l.correction_scale},
                     {"correction_translation_rel", l.correction_translation},
                     {"merged", l.num_merged},
                     {"pose_graph_iterations", l.pose_graph.num_iterations},
                     {"seconds", l.seconds}});
  }
  j["loop_closures"] = loops;
  nlohmann::json bas = nlohmann::json::array();
  size_t total_iterations = 0;
  double total_ba_seconds = 0;
  for (const MapperBAEntry& e : mapper.bundle_adjustments) {
    bas.push_back(BAJson(e));
    total_iterations += e.summary.num_iterations;
    total_ba_seconds += e.summary.seconds;
  }
  j["bundle_adjustment"] = {
      {"count", mapper.bundle_adjustments.size()},
      {"iterations", total_iterations},
      {"seconds", total_ba_seconds},
      {"seconds_per_iteration", total_iterations ? total_ba_seconds / total_iterations : 0.0},
      {"runs", bas}};
  return j.dump(2) + "\n";
}

}  // namespace mvr
