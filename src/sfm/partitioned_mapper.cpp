#include "mvr/sfm/partitioned_mapper.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "mvr/sfm/bundle_adjustment.h"
#include "mvr/sfm/correspondence_graph.h"
#include "mvr/sfm/observation_filter.h"
#include "mvr/sfm/triangulator.h"

namespace mvr {

void ModelAlignmentOptions::Check() const {
  MVR_CHECK_OPTION(max_rotation_deg > 0, "alignment.max_rotation_deg", "must be > 0");
  MVR_CHECK_OPTION(max_center_rel > 0, "alignment.max_center_rel", "must be > 0");
  MVR_CHECK_OPTION(min_inliers >= 2, "alignment.min_inliers", "must be >= 2");
  MVR_CHECK_OPTION(min_inlier_ratio > 0 && min_inlier_ratio <= 1, "alignment.min_inlier_ratio",
                   "must be in (0, 1]");
}

void PartitionedMapperOptions::Check() const {
  partition.Check();
  alignment.Check();
  refinement.Check();
  MVR_CHECK_OPTION(num_refinements >= 0, "partition.num_refinements", "must be >= 0");
  MVR_CHECK_OPTION(min_image_points >= 0, "partition.min_image_points", "must be >= 0");
  MVR_CHECK_OPTION(num_parallel_clusters >= 0, "sparse.partition_parallel_clusters",
                   "must be >= 0");
}

// --- the alignment estimator ---------------------------------------------------------------

namespace {

// The rotation of target_from_source that one shared image gives: cam_from_source =
// cam_from_target * target_from_source, so R_ts = R_ct^-1 * R_cs.
Eigen::Quaterniond ImageRotation(const Rigid3d& source, const Rigid3d& target) {
  return (target.rotation.conjugate() * source.rotation).normalized();
}

}  // namespace

void SharedPoseSim3Estimator::Estimate(const std::vector<X>& source, const std::vector<Y>& target,
                                       std::vector<M>* models) {
  models->clear();
  const size_t n = source.size();
  if (n < 2 || target.size() != n) return;
  // Rotation: the chordal mean of the per-image rotations (quaternions on one hemisphere).
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond first = ImageRotation(source[0], target[0].cam_from_world);
  for (size_t i = 0; i < n; ++i) {
    Eigen::Quaterniond q = ImageRotation(source[i], target[i].cam_from_world);
    if (q.dot(first) < 0) q.coeffs() = -q.coeffs();
    sum += q.coeffs();
  }
  if (sum.norm() < 1e-12) return;
  Eigen::Quaterniond rotation;
  rotation.coeffs() = sum.normalized();
  // Scale and translation: least squares of the centres given the rotation.
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> src(n), dst(n);
  for (size_t i = 0; i < n; ++i) {
    src[i] = source[i].Center();
    dst[i] = target[i].cam_from_world.Center();
    cs += src[i];
    ct += dst[i];
  }
  cs /= static_cast<double>(n);
  ct /= static_cast<double>(n);
  double num = 0, den = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = rotation * (src[i] - cs);
    num += a.dot(dst[i] - ct);
    den += a.squaredNorm();
  }
  // Coincident source centres (a pure rotation) leave the scale undetermined.
  if (den < 1e-18 || !(num > 0)) return;
  const double scale = num / den;
  models->emplace_back(scale, rotation, ct - scale * (rotation * cs));
}

void SharedPoseSim3Estimator::Residuals(const std::vector<X>& source, const std::vector<Y>& target,
                                        const M& target_from_source,
                                        std::vector<double>* squared_residuals) {
  squared_residuals->resize(source.size());
  for (size_t i = 0; i < source.size(); ++i) {
    const Rigid3d moved = target_from_source.TransformCamFromWorld(source[i]);
    const double rot = RotationDistanceDeg(moved.rotation, target[i].cam_from_world.rotation);
    const double center = (moved.Center() - target[i].cam_from_world.Center()).norm();
    const double r = std::max(rot / target[i].max_rotation_deg,
                              center / std::max(target[i].max_center_error, 1e-300));
    (*squared_residuals)[i] = r * r;
  }
}

ModelAlignment AlignModelsOnSharedImages(const Reconstruction& target, const Reconstruction& source,
                                         const ModelAlignmentOptions& options) {
  options.Check();
  ModelAlignment a;
  std::vector<image_t> shared;
  for (image_t id : source.RegImageIds()) {
    if (target.HasImage(id) && target.GetImage(id).registered) shared.push_back(id);
  }
  a.num_shared = shared.size();
  if (static_cast<int>(shared.size()) < options.min_inliers) {
    a.reason = fmt::format("{} shared views, fewer than {}", shared.size(), options.min_inliers);
    return a;
  }
  // The spread of the shared centres in the target: the unit of the centre threshold.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (image_t id : shared) centroid += target.GetImage(id).cam_from_world.Center();
  centroid /= static_cast<double>(shared.size());
  std::vector<double> dist;
  for (image_t id : shared) {
    dist.push_back((target.GetImage(id).cam_from_world.Center() - centroid).norm());
  }
  std::nth_element(dist.begin(), dist.begin() + dist.size() / 2, dist.end());
  const double spread = dist[dist.size() / 2];
  if (!(spread > 0)) {
    a.reason = "the shared views' centres coincide in the target model";
    return a;
  }
  std::vector<Rigid3d> x;
  std::vector<SharedPoseTarget> y;
  for (image_t id : shared) {
    x.push_back(source.GetImage(id).cam_from_world);
    y.push_back({target.GetImage(id).cam_from_world, options.max_rotation_deg,
                 options.max_center_rel * spread});
  }
  RansacOptions ro;
  ro.max_error = 1.0;  // the residuals are relative to the thresholds
  ro.max_num_trials = 2000;
  ro.min_inlier_ratio = 0.1;
  ro.random_seed = options.random_seed;
  const RansacReport<Sim3d> r = Ransac<SharedPoseSim3Estimator>(ro).Estimate(x, y);
  if (!r.success) {
    a.reason = "no similarity fits two of the shared views";
    return a;
  }
  a.target_from_source = r.model;
  a.num_inliers = r.num_inliers;
  std::vector<double> rot, center;
  for (size_t i = 0; i < shared.size(); ++i) {
    if (!r.inlier_mask[i]) continue;
    const Rigid3d moved = r.model.TransformCamFromWorld(x[i]);
    rot.push_back(RotationDistanceDeg(moved.rotation, y[i].cam_from_world.rotation));
    center.push_back((moved.Center() - y[i].cam_from_world.Center()).norm() / spread);
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  a.rotation_error_deg_median = median(rot);
  a.center_error_rel_median = median(center);
  const size_t needed = std::max<size_t>(
      options.min_inliers, static_cast<size_t>(std::ceil(options.min_inlier_ratio *
                                                         static_cast<double>(shared.size()))));
  if (a.num_inliers < needed) {
    a.reason = fmt::format("{} of {} shared views fit the similarity, fewer than {}", a.num_inliers,
                           shared.size(), needed);
    return a;
  }
  a.success = true;
  a.reason = fmt::format("{} of {} shared views fit", a.num_inliers, shared.size());
  return a;
}

// --- the partitioned mapper ----------------------------------------------------------------

namespace {

std::vector<ImagePairMatches> PairsWithin(const std::vector<ImagePairMatches>& pairs,
                                          const std::vector<image_t>& images) {
  const std::set<image_t> in(images.begin(), images.end());
  std::vector<ImagePairMatches> out;
  for (const ImagePairMatches& p : pairs) {
    if (in.count(p.image_id1) && in.count(p.image_id2)) out.push_back(p);
  }
  return out;
}

// The images and cameras of the input that a cluster model lacks (one read back from a COLMAP
// model holds its registered images only), added unregistered and without keypoints: the merge
// looks images up by id in every model.
void CompleteWithInputImages(const Reconstruction& images, Reconstruction* model) {
  for (const auto& [id, camera] : images.Cameras()) {
    if (!model->HasCamera(id)) model->AddCamera(camera);
  }
  for (const auto& [id, image] : images.Images()) {
    if (model->HasImage(id)) continue;
    Image copy;
    copy.image_id = image.image_id;
    copy.camera_id = image.camera_id;
    copy.name = image.name;
    model->AddImage(std::move(copy));
  }
}

size_t NumShared(const Reconstruction& a, const Reconstruction& b) {
  size_t n = 0;
  for (image_t id : b.RegImageIds()) n += a.HasImage(id) && a.GetImage(id).registered;
  return n;
}

// The root of the merge: the cluster model whose shared views the other models confirm most.
// Each pair of models sharing views is aligned (as in the merge); a model scores the share of
// the shared views that fit, summed over its pairs (a refused alignment scores 0). A wrong
// cluster model (e.g. a mirrored arc of a ring) fits its neighbours on few views, while they fit
// each other: starting from the largest model instead merged the others into a wrong one.
// Ties: more registered views, then the lower index. `agreement`: the root's score.
size_t MostAgreedCluster(const std::vector<Reconstruction>& models,
                         const ModelAlignmentOptions& alignment, uint64_t seed, double* agreement) {
  const size_t n = models.size();
  std::vector<double> score(n, 0.0);
  for (size_t a = 0; a < n; ++a) {
    for (size_t b = a + 1; b < n; ++b) {
      if (models[a].NumRegImages() == 0 || models[b].NumRegImages() == 0) continue;
      if (NumShared(models[a], models[b]) < static_cast<size_t>(alignment.min_inliers)) continue;
      ModelAlignmentOptions ao = alignment;
      ao.random_seed = seed + 7919 * a + b;
      const ModelAlignment m = AlignModelsOnSharedImages(models[a], models[b], ao);
      if (!m.success || m.num_shared == 0) continue;
      const double fit = static_cast<double>(m.num_inliers) / static_cast<double>(m.num_shared);
      score[a] += fit;
      score[b] += fit;
    }
  }
  size_t root = 0;
  for (size_t c = 1; c < n; ++c) {
    const bool better =
        score[c] > score[root] + 1e-9 || (std::abs(score[c] - score[root]) <= 1e-9 &&
                                          models[c].NumRegImages() > models[root].NumRegImages());
    if (better) root = c;
  }
  *agreement = n > 0 ? score[root] : 0.0;
  return root;
}

// The merged model's adjustments, filtering and re-triangulation.
class MergedModelRefiner {
 public:
  MergedModelRefiner(const CorrespondenceGraph& graph, const PartitionedMapperOptions& options,
                     Reconstruction* rec, MapperReport* report)
      : graph_(graph), o_(options), rec_(*rec), report_(*report) {}

  void Run() {
    // Rounds of adjustment, filtering and re-triangulation before the final adjustment, as after
    // the incremental mapper's global adjustments: one final adjustment alone does not absorb
    // a cluster whose views were merged a little off (a cluster model that broke apart).
    const IncrementalMapperOptions& m = o_.refinement;
    Triangulator triangulator(graph_, &rec_, m.triangulation);
    Timer timer;
    for (image_t id : rec_.RegImageIds())
      report_.triangulation += triangulator.TriangulateImage(id);
    report_.triangulation += triangulator.Retriangulate();
    report_.times.triangulation += timer.ElapsedSeconds();
    RunBA("global", m.global_ba);
    for (int round = 0; round < o_.num_refinements; ++round) {
      const size_t before = rec_.ComputeNumObservations();
      const size_t removed = Filter();
      timer.Restart();
      report_.triangulation += triangulator.Retriangulate();
      report_.times.retriangulation += timer.ElapsedSeconds();
      const size_t after = rec_.ComputeNumObservations();
      RunBA("global", m.global_ba);
      const size_t changed = removed + (after > before ? after - before : before - after);
      if (changed < m.final_ba_repeat_change * std::max<size_t>(before, 1)) break;
    }
    Filter();
    RunBA("final", m.final_ba);
    Filter();
  }

 private:
  size_t Filter() {
    Timer timer;
    const ObservationFilterReport f = FilterObservations(o_.refinement.filter, {}, &rec_);
    report_.filtering.num_observations_removed += f.num_observations_removed;
    report_.filtering.num_points_removed += f.num_points_removed;
    for (image_t id : rec_.RegImageIds()) {
      if (rec_.GetImage(id).NumPoints3D() < static_cast<size_t>(o_.min_image_points)) {
        report_.messages.push_back(fmt::format(
            "partitioned mapper: {} deregistered from the merged model (too few points)",
            rec_.GetImage(id).name));
        rec_.DeRegisterImage(id);
      }
    }
    report_.times.filtering += timer.ElapsedSeconds();
    return f.num_observations_removed;
  }

  void RunBA(const char* kind, BundleAdjustmentOptions options) {
    Timer timer;
    options.num_threads = o_.refinement.num_threads;
    const std::vector<image_t> reg = rec_.RegImageIds();
    if (reg.size() < 2) return;
    BundleAdjustmentConfig config;
    config.images.insert(reg.begin(), reg.end());
    // Gauge: the image with the most points held, the scale to its best-covisible neighbour.
    image_t fixed = reg[0];
    for (image_t id : reg) {
      if (rec_.GetImage(id).NumPoints3D() > rec_.GetImage(fixed).NumPoints3D()) fixed = id;
    }
    image_t scale = kInvalidImageId;
    size_t best = 0;
    for (const auto& [nb, pair] : graph_.Neighbors(fixed)) {
      const size_t n = graph_.pairs()[pair].inlier_matches.size();
      if (rec_.GetImage(nb).registered && (scale == kInvalidImageId || n > best)) {
        scale = nb;
        best = n;
      }
    }
    if (scale == kInvalidImageId) scale = reg[0] == fixed ? reg[1] : reg[0];
    config.constant_poses.insert(fixed);
    config.scale_reference_image = fixed;
    config.scale_fixed_image = scale;
    const BundleAdjustmentSummary s =
        std::string(kind) == "final"
            ? RunFinalBundleAdjustment(options, config, o_.refinement.final_ba_min_track_length,
                                       &rec_)
            : RunBundleAdjustment(options, config, &rec_);
    report_.bundle_adjustments.push_back({kind, 0, rec_.NumRegImages(), s});
    report_.times.global_ba += timer.ElapsedSeconds();
  }

  const CorrespondenceGraph& graph_;
  const PartitionedMapperOptions& o_;
  Reconstruction& rec_;
  MapperReport& report_;
};

}  // namespace

MapperResult RunPartitionedMapper(const Reconstruction& images,
                                  const std::vector<ImagePairMatches>& pairs,
                                  const PartitionedMapperOptions& options,
                                  const ClusterMapper& map_cluster, PartitionedMapperReport* report,
                                  const ClusterScheduler& schedule) {
  options.Check();
  MVR_CHECK(report != nullptr);
  MapperResult result;
  MapperReport& mr = result.report;
  Timer total;
  Timer timer;
  std::vector<image_t> ids;
  for (const auto& [id, image] : images.Images()) ids.push_back(id);
  ViewGraphPartitionOptions po = options.partition;
  po.min_num_inliers = options.refinement.graph.min_num_inliers;
  const ViewGraphPartition partition = PartitionViewGraph(ids, pairs, po);
  report->method = partition.method;
  report->edge_cut = partition.edge_cut;
  report->seconds_partition = timer.ElapsedSeconds();
  LogInfo("partitioned mapper: {} clusters ({}), {} inlier matches cut", partition.clusters.size(),
          partition.method, partition.edge_cut);

  // Each cluster on its own: the clusters are independent units of work, num_parallel_clusters
  // of them at a time (or as `schedule` spreads them). Each keeps its models (the mapper's,
  // largest first) without the keypoints of the images they do not register (every cluster's
  // input holds every image).
  timer.Restart();
  const size_t num_clusters = partition.clusters.size();
  const std::function<ClusterOutcome(size_t)> map_one = [&](size_t c) {
    const ViewGraphPartition::Cluster& cluster = partition.clusters[c];
    Timer cluster_timer;
    const std::vector<image_t> members = cluster.Images();
    MapperResult mapped = map_cluster(images, PairsWithin(pairs, members));
    ClusterOutcome out;
    PartitionedMapperReport::ClusterEntry& e = out.entry;
    e.num_images = members.size();
    e.num_own = cluster.own.size();
    e.num_overlap = cluster.overlap.size();
    e.num_models = mapped.models.size();
    for (size_t k = 0; k < mapped.models.size(); ++k) {
      Reconstruction& model = mapped.models[k];
      if (k == 0) e.num_registered = model.NumRegImages();
      for (const auto& [id, image] : model.Images()) {
        if (!image.registered) model.GetImage(id).points2D = {};
      }
      if (k == 0) {
        out.model = std::move(model);
      } else {
        out.other_models.push_back(std::move(model));
      }
    }
    out.messages = std::move(mapped.report.messages);
    out.num_registration_attempts = mapped.report.num_registration_attempts;
    out.num_registration_failures = mapped.report.num_registration_failures;
    e.seconds = cluster_timer.ElapsedSeconds();
    LogInfo("partitioned mapper: cluster {} of {}: {} of {} views registered ({:.1f} s)", c + 1,
            num_clusters, e.num_registered, e.num_images, e.seconds);
    return out;
  };
  std::vector<ClusterOutcome> outcomes;
  if (schedule) {
    std::optional<std::vector<ClusterOutcome>> gathered = schedule(num_clusters, map_one);
    if (!gathered) {  // another process merges
      mr.times.total = total.ElapsedSeconds();
      return result;
    }
    MVR_CHECK_MSG(gathered->size() == num_clusters,
                  "partitioned mapper: the scheduler returned " + std::to_string(gathered->size()) +
                      " outcomes for " + std::to_string(num_clusters) + " clusters");
    outcomes = std::move(*gathered);
  } else {
    outcomes.resize(num_clusters);
    ParallelFor(
        0, static_cast<int64_t>(num_clusters), [&](int64_t c) { outcomes[c] = map_one(c); },
        std::max(1, options.num_parallel_clusters));
  }
  // The pieces of the merge: every model of every cluster (a cluster whose mapper split it
  // gives several, each merged on its own shared views).
  std::vector<Reconstruction> cluster_models;
  std::vector<std::pair<size_t, size_t>> piece_of;  // (cluster, model) of each piece
  report->clusters.assign(num_clusters, {});
  for (size_t c = 0; c < num_clusters; ++c) {
    ClusterOutcome& o = outcomes[c];
    report->clusters[c] = o.entry;
    for (const std::string& m : o.messages) {
      mr.messages.push_back(fmt::format("cluster {}: {}", c, m));
    }
    mr.num_registration_attempts += o.num_registration_attempts;
    mr.num_registration_failures += o.num_registration_failures;
    std::vector<Reconstruction> models;
    models.push_back(std::move(o.model));
    for (Reconstruction& m : o.other_models) models.push_back(std::move(m));
    for (size_t k = 0; k < models.size(); ++k) {
      if (models[k].NumRegImages() == 0) continue;
      CompleteWithInputImages(images, &models[k]);
      cluster_models.push_back(std::move(models[k]));
      piece_of.emplace_back(c, k);
    }
  }
  outcomes.clear();
  const size_t num_pieces = cluster_models.size();
  if (num_pieces == 0) {
    mr.messages.push_back("partitioned mapper: no cluster gave a model");
    report->seconds_clusters = timer.ElapsedSeconds();
    mr.times.total = total.ElapsedSeconds();
    return result;
  }
  auto piece_name = [&](size_t p) {
    return piece_of[p].second == 0
               ? fmt::format("cluster {}", piece_of[p].first)
               : fmt::format("cluster {} (model {})", piece_of[p].first, piece_of[p].second);
  };
  report->seconds_clusters = timer.ElapsedSeconds();

  // Merge: start from the cluster model the others agree with most; then, repeatedly, the
  // unmerged model sharing the most views with the merged one (a maximum spanning tree of the
  // overlap graph grown from the merged set), aligned against all the views merged so far.
  timer.Restart();
  std::vector<char> done(num_pieces, 0);  // merged or refused
  const size_t root = MostAgreedCluster(cluster_models, options.alignment,
                                        options.refinement.random_seed, &report->root_agreement);
  Reconstruction merged = cluster_models[root];
  report->root = static_cast<int>(piece_of[root].first);
  LogInfo(
      "partitioned mapper: merging from {} ({} views; shared views confirmed by the "
      "others: {:.2f})",
      piece_name(root), merged.NumRegImages(), report->root_agreement);
  done[root] = 1;
  // Each camera as refined by the first merged cluster that uses it.
  std::map<camera_t, Camera> cameras;
  auto take_cameras = [&cameras](const Reconstruction& model) {
    for (image_t id : model.RegImageIds()) {
      const camera_t camera_id = model.GetImage(id).camera_id;
      if (!cameras.count(camera_id)) cameras.emplace(camera_id, model.GetCamera(camera_id));
    }
  };
  take_cameras(merged);
  std::vector<size_t> refused;
  for (;;) {
    // Of the unmerged models, the one that fits the merged views best (the largest share of its
    // shared views inside the similarity; ties: more shared views); when none fits, the one
    // sharing the most views, refused.
    size_t next = num_pieces, most_shared = num_pieces, best_shared = 0;
    double best_fit = -1;
    ModelAlignment best_alignment;
    for (size_t c = 0; c < num_pieces; ++c) {
      if (done[c] || cluster_models[c].NumRegImages() == 0) continue;
      const size_t shared = NumShared(merged, cluster_models[c]);
      if (most_shared == num_pieces || shared > best_shared) {
        most_shared = c;
        best_shared = shared;
      }
      ModelAlignmentOptions ao = options.alignment;
      ao.random_seed = options.refinement.random_seed + c;
      ModelAlignment a = AlignModelsOnSharedImages(merged, cluster_models[c], ao);
      if (!a.success || a.num_shared == 0) continue;
      const double fit = static_cast<double>(a.num_inliers) / static_cast<double>(a.num_shared);
      if (fit > best_fit + 1e-9 ||
          (std::abs(fit - best_fit) <= 1e-9 && a.num_shared > best_alignment.num_shared)) {
        next = c;
        best_fit = fit;
        best_alignment = std::move(a);
      }
    }
    if (most_shared == num_pieces) break;
    if (next == num_pieces) {
      next = most_shared;
      ModelAlignmentOptions ao = options.alignment;
      ao.random_seed = options.refinement.random_seed + next;
      best_alignment = AlignModelsOnSharedImages(merged, cluster_models[next], ao);
    }
    done[next] = 1;
    const Reconstruction& model = cluster_models[next];
    PartitionedMapperReport::MergeEntry entry;
    entry.cluster = static_cast<int>(piece_of[next].first);
    entry.model = static_cast<int>(piece_of[next].second);
    entry.merged_before = merged.NumRegImages();
    entry.alignment = std::move(best_alignment);
    const ModelAlignment& a = entry.alignment;
    LogInfo(
        "partitioned mapper: {} {} ({}; median residuals {:.3f} deg, {:.4f} of the "
        "shared views' spread)",
        piece_name(next), a.success ? "merged" : "refused", a.reason, a.rotation_error_deg_median,
        a.center_error_rel_median);
    if (a.success) {
      take_cameras(model);
      for (image_t id : model.RegImageIds()) {
        if (merged.GetImage(id).registered) continue;
        merged.RegisterImage(
            id, a.target_from_source.TransformCamFromWorld(model.GetImage(id).cam_from_world));
      }
    } else {
      ++report->num_refused;
      refused.push_back(next);
      mr.messages.push_back(
          fmt::format("partitioned mapper: {} not merged: {}", piece_name(next), a.reason));
    }
    report->merges.push_back(entry);
  }
  // The merged poses start a new model of the whole input, every track triangulated anew.
  Reconstruction rec = images;
  for (const auto& [id, camera] : cameras) {
    if (rec.HasCamera(id)) rec.GetCamera(id) = camera;
  }
  for (image_t id : merged.RegImageIds()) rec.RegisterImage(id, merged.GetImage(id).cam_from_world);
  // Only the refused cluster models are needed from here on.
  merged = Reconstruction();
  for (size_t c = 0; c < num_pieces; ++c) {
    if (std::find(refused.begin(), refused.end(), c) == refused.end()) {
      cluster_models[c] = Reconstruction();
    }
  }
  report->seconds_merge = timer.ElapsedSeconds();

  timer.Restart();
  const CorrespondenceGraph graph = BuildMapperGraph(images, pairs, options.refinement.graph);
  mr.graph = graph.statistics();
  if (rec.NumRegImages() >= 2) {
    MergedModelRefiner(graph, options, &rec, &mr).Run();
  }
  report->seconds_refinement = timer.ElapsedSeconds();
  if (rec.NumRegImages() >= static_cast<size_t>(options.refinement.min_model_size)) {
    result.models.push_back(std::move(rec));
  }
  // Refused clusters stay models of their own, without the views the merged model holds.
  for (size_t c : refused) {
    Reconstruction model = std::move(cluster_models[c]);
    for (image_t id : model.RegImageIds()) {
      if (!result.models.empty() && result.models[0].HasImage(id) &&
          result.models[0].GetImage(id).registered) {
        model.DeRegisterImage(id);
      }
    }
    if (model.NumRegImages() >= static_cast<size_t>(options.refinement.min_model_size)) {
      result.models.push_back(std::move(model));
    }
  }
  std::stable_sort(result.models.begin(), result.models.end(),
                   [](const Reconstruction& a, const Reconstruction& b) {
                     return a.NumRegImages() > b.NumRegImages();
                   });
  mr.times.total = total.ElapsedSeconds();
  return result;
}

}  // namespace mvr
