#include "mvr/pipeline/sparse_controller.h"

#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/exif.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/io/ply.h"
#include "mvr/pipeline/stage.h"
#include "truth_scoring.h"

namespace fs = std::filesystem;

namespace mvr {

size_t ColorPointsFromImages(const std::string& images_dir, Reconstruction* rec, int num_threads) {
  const std::vector<image_t> ids = rec->RegImageIds();
  std::vector<BitmapU8> bitmaps(ids.size());
  std::vector<char> ok(ids.size(), 0);
  ParallelFor(
      0, static_cast<int64_t>(ids.size()),
      [&](int64_t k) {
        const std::string path = (fs::path(images_dir) / rec->GetImage(ids[k]).name).string();
        try {
          bitmaps[k] = ReadBitmap(path, 3);
          ok[k] = 1;
        } catch (const Error& e) {
          LogWarning("point colours: {}", e.what());
        }
      },
      num_threads);
  std::map<image_t, size_t> index;
  for (size_t k = 0; k < ids.size(); ++k) index[ids[k]] = k;
  size_t num_read = 0;
  for (char c : ok) num_read += c;
  if (num_read == 0) return 0;
  std::vector<point3D_t> pids;
  for (const auto& [pid, p] : rec->Points3D()) pids.push_back(pid);
  for (point3D_t pid : pids) {
    Point3D& point = rec->GetPoint3D(pid);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (const TrackElement& el : point.track) {
      const auto it = index.find(el.image_id);
      if (it == index.end() || !ok[it->second]) continue;
      const BitmapU8& bmp = bitmaps[it->second];
      const Eigen::Vector2d& xy = rec->GetImage(el.image_id).points2D[el.point2D_idx].xy;
      const int x = static_cast<int>(std::floor(xy.x())), y = static_cast<int>(std::floor(xy.y()));
      if (x < 0 || y < 0 || x >= bmp.width || y >= bmp.height) continue;
      for (int c = 0; c < 3; ++c) sum[c] += bmp(x, y, c);
      ++n;
    }
    if (n > 0) point.color = (sum / n).array().round().cast<uint8_t>();
  }
  return num_read;
}

namespace {

PlyData PointsToPly(const Reconstruction& rec) {
  PlyData ply;
  ply.vertices.reserve(rec.NumPoints3D());
  ply.colors.reserve(rec.NumPoints3D());
  for (const auto& [id, p] : rec.Points3D()) {
    ply.vertices.push_back(p.xyz.cast<float>());
    ply.colors.push_back(p.color);
  }
  return ply;
}

}  // namespace

void WriteSparseModels(const std::string& sparse_dir, std::vector<Reconstruction>* models,
                       const MappingSummary& summary, const std::string& images_dir) {
  const bool have_images = !images_dir.empty() && fs::is_directory(images_dir);
  // File by file: a user's file in sparse/ stays; models of an earlier run that this one
  // does not make again are removed by the runner (it knows which files were mvrecon's).
  WriteDirMerged(sparse_dir, [&](const std::string& temp) {
    for (size_t k = 0; k < models->size(); ++k) {
      Reconstruction& model = (*models)[k];
      if (have_images) ColorPointsFromImages(images_dir, &model);
      // COLMAP's ERROR column is each point's mean reprojection error; readers such as pycolmap
      // average it into the model's mean reprojection error, so -1 ("not computed") must not
      // reach the file.
      model.UpdatePointErrors();
      const std::string dir = (fs::path(temp) / std::to_string(k)).string();
      WriteColmapText(dir, model);
      const PlyData ply = PointsToPly(model);
      WritePly((fs::path(dir) / "points.ply").string(), ply);
      if (k == 0) WritePly((fs::path(temp) / "points.ply").string(), ply);
    }
    WriteStringAtomic((fs::path(temp) / "summary.json").string(), summary.ToJson());
  });
}

namespace {

// kAuto when both mappers ran: the models of the mapper not kept, as DIR/NAME/0, ...
void WriteAlternativeModels(const std::string& sparse_dir, const std::string& name,
                            const std::vector<Reconstruction>& models) {
  for (size_t k = 0; k < models.size(); ++k) {
    const std::string dir = (fs::path(sparse_dir) / name / std::to_string(k)).string();
    Reconstruction model = models[k];
    model.UpdatePointErrors();  // the ERROR column, as for the kept models
    WriteDirMerged(dir, [&](const std::string& temp) { WriteColmapText(temp, model); });
  }
}

}  // namespace

namespace {

// The cluster models of a distributed partitioned mapping: WS/sparse/clusters/C/ holds cluster
// C's model (COLMAP binary: exact doubles) and cluster.json (its outcome and the key it was
// made for), the folder renamed into place whole.
constexpr const char* kClustersDir = "clusters";

std::string ClusterKey(const DistributedRun& d, size_t c, size_t num_clusters) {
  Hasher h;
  h.Add(d.key).Add(static_cast<int64_t>(c)).Add(static_cast<int64_t>(num_clusters));
  return h.HexDigest();
}

void WriteCluster(const std::string& dir, const std::string& key, const ClusterOutcome& o) {
  nlohmann::json j;
  j["key"] = key;
  const PartitionedMapperReport::ClusterEntry& e = o.entry;
  j["num_images"] = e.num_images;
  j["num_own"] = e.num_own;
  j["num_overlap"] = e.num_overlap;
  j["num_registered"] = e.num_registered;
  j["num_models"] = e.num_models;
  j["seconds"] = e.seconds;
  j["messages"] = o.messages;
  j["num_registration_attempts"] = o.num_registration_attempts;
  j["num_registration_failures"] = o.num_registration_failures;
  j["has_model"] = o.model.NumRegImages() > 0;
  j["other_models"] = o.other_models.size();  // in the subfolders 1, 2, ...
  const std::string temp = TempDirFor(dir);
  std::error_code ec;
  fs::remove_all(temp, ec);
  fs::create_directories(temp);
  if (o.model.NumRegImages() > 0) WriteColmapBinary(temp, o.model);
  for (size_t k = 0; k < o.other_models.size(); ++k) {
    WriteColmapBinary((fs::path(temp) / std::to_string(k + 1)).string(), o.other_models[k]);
  }
  WriteStringAtomic((fs::path(temp) / "cluster.json").string(), j.dump(1));
  CommitDir(temp, dir);
}

// Cluster C's outcome from its folder, if it was made for `key`; else false and why.
bool ReadCluster(const std::string& dir, const std::string& key, ClusterOutcome* o,
                 std::string* why) {
  try {
    const nlohmann::json j =
        nlohmann::json::parse(ReadFileToString((fs::path(dir) / "cluster.json").string()));
    if (j.at("key").get<std::string>() != key) {
      *why = "made for other inputs or options";
      return false;
    }
    PartitionedMapperReport::ClusterEntry& e = o->entry;
    e.num_images = j.at("num_images").get<size_t>();
    e.num_own = j.at("num_own").get<size_t>();
    e.num_overlap = j.at("num_overlap").get<size_t>();
    e.num_registered = j.at("num_registered").get<size_t>();
    e.num_models = j.at("num_models").get<size_t>();
    e.seconds = j.at("seconds").get<double>();
    o->messages = j.at("messages").get<std::vector<std::string>>();
    o->num_registration_attempts = j.at("num_registration_attempts").get<size_t>();
    o->num_registration_failures = j.at("num_registration_failures").get<size_t>();
    o->model = j.at("has_model").get<bool>() ? ReadColmapBinary(dir) : Reconstruction();
    o->other_models.clear();
    for (size_t k = 1; k <= j.at("other_models").get<size_t>(); ++k) {
      o->other_models.push_back(ReadColmapBinary((fs::path(dir) / std::to_string(k)).string()));
    }
    if (o->model.NumRegImages() != e.num_registered) {
      *why = fmt::format("its model holds {} registered images, cluster.json says {}",
                         o->model.NumRegImages(), e.num_registered);
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
}

// The cluster scheduler of a distributed run: cluster c on rank c mod size, each written to its
// folder; rank 0 gathers them all (one collective call on every rank).
ClusterScheduler ClusterRunner(const Workspace& ws, const DistributedRun& d) {
  return [&ws, &d](size_t num_clusters, const std::function<ClusterOutcome(size_t)>& map_one)
             -> std::optional<std::vector<ClusterOutcome>> {
    const Communicator& comm = *d.communicator;
    const fs::path dir = fs::path(ws.SparseDir()) / kClustersDir;
    auto rel_json = [](size_t c) {
      return std::string(kClustersDir) + "/" + std::to_string(c) + "/cluster.json";
    };
    std::vector<ClusterOutcome> outcomes(num_clusters);
    std::vector<char> have(num_clusters, 0);
    std::string problem;
    size_t kept = 0;
    for (size_t c = comm.rank(); c < num_clusters && problem.empty(); c += comm.size()) {
      try {
        const std::string cdir = (dir / std::to_string(c)).string();
        const std::string key = ClusterKey(d, c, num_clusters);
        std::string why;
        if (d.IsResumable(rel_json(c)) && ReadCluster(cdir, key, &outcomes[c], &why)) {
          for (const auto& e : fs::directory_iterator(cdir)) TouchFile(e.path().string());
          ++kept;
        } else {
          outcomes[c] = map_one(c);
          WriteCluster(cdir, key, outcomes[c]);
        }
        have[c] = 1;
      } catch (const std::exception& e) {
        problem = fmt::format("cluster {}: {}", c, e.what());
      }
    }
    if (kept > 0) {
      LogInfo("partitioned mapper: kept {} cluster models from an unfinished run", kept);
    }
    if (!comm.AllTrue(problem.empty())) {
      throw Error(problem.empty() ? "sparse: another rank could not map its clusters" : problem);
    }
    if (!comm.is_root()) return std::nullopt;
    for (size_t c = 0; c < num_clusters; ++c) {
      if (have[c]) continue;
      const std::string cdir = (dir / std::to_string(c)).string();
      std::string why;
      if (!ReadCluster(cdir, ClusterKey(d, c, num_clusters), &outcomes[c], &why)) {
        throw Error(fmt::format("{}: cluster {} of rank {} unusable: {}", cdir, c,
                                c % static_cast<size_t>(comm.size()), why));
      }
    }
    return outcomes;
  };
}

MappingSummary MapAndWrite(const Workspace& ws, const MapWorkspaceOptions& workspace_options,
                           const DistributedRun* distributed) {
  const bool root = !distributed || distributed->communicator->is_root();
  const MappingOptions& options = workspace_options.mapping;
  options.Check();
  Timer read_timer;
  const std::string match_path = ws.MatchFilePath();
  if (!fs::exists(match_path)) {
    throw InputError(match_path, "no match file: run the matching stage first");
  }
  MatchSet matches = ReadMatchFile(match_path);
  std::vector<FeatureSet> features(matches.image_names.size());
  std::vector<std::string> errors(features.size());
  ParallelFor(
      0, static_cast<int64_t>(features.size()),
      [&](int64_t i) {
        const std::string path = ws.FeaturePath(matches.image_names[i]);
        try {
          features[i] = ReadFeatureFile(path);
          features[i].descriptors.resize(0, 0);  // not needed here
        } catch (const Error& e) {
          errors[i] = e.what();
        }
      },
      options.num_threads);
  std::vector<std::string> messages;
  // An image whose features cannot be read is left out of every pair (it stays unregistered),
  // with the size of another image so that it still has a camera.
  std::vector<char> bad(features.size() + 1, 0);
  int ref = -1;
  for (size_t i = 0; i < features.size(); ++i) {
    if (errors[i].empty() && features[i].image_width > 0) {
      ref = static_cast<int>(i);
      break;
    }
  }
  for (size_t i = 0; i < features.size(); ++i) {
    const bool size_missing = features[i].image_width <= 0 || features[i].image_height <= 0;
    if (errors[i].empty() && !size_missing) continue;
    const std::string why =
        errors[i].empty() ? "the feature file records no image size" : errors[i];
    messages.push_back(
        fmt::format("{}: features unusable, image left out: {}", matches.image_names[i], why));
    LogWarning("{}", messages.back());
    bad[i + 1] = 1;
    features[i] = FeatureSet();
    if (ref >= 0) {
      features[i].image_width = features[ref].image_width;
      features[i].image_height = features[ref].image_height;
    }
  }
  if (ref < 0) {
    throw InputError(ws.FeaturesDir(), "no readable feature file");
  }
  for (ImagePairMatches& p : matches.pairs) {
    if (p.image_id1 < bad.size() && p.image_id2 < bad.size() &&
        (bad[p.image_id1] || bad[p.image_id2])) {
      p.geometry.config = TwoViewConfig::kDegenerate;
      p.geometry.inlier_matches.clear();
    }
  }
  // Intrinsics as the user's photos state them: EXIF focal lengths as priors, cameras grouped.
  MappingOptions mapping_options = options;
  const std::string images_dir = ws.ImagesDir();
  if (options.camera.params.empty() && options.camera.use_exif && !images_dir.empty() &&
      fs::is_directory(images_dir)) {
    size_t with_prior = 0;
    for (size_t i = 0; i < features.size(); ++i) {
      if (bad[i + 1]) continue;
      const std::string& name = matches.image_names[i];
      const std::string path = (fs::path(images_dir) / name).string();
      const ExifCamera exif = ReadExifCamera(path);
      std::string warning;
      const double f =
          ExifFocalLengthPixels(exif, features[i].image_width, features[i].image_height, &warning);
      if (!warning.empty()) {
        messages.push_back(path + ": " + warning);
        LogWarning("{}", messages.back());
      }
      if (f <= 0) continue;
      ++with_prior;
      mapping_options.camera.prior_focal_px[name] = f;
      mapping_options.camera.camera_group[name] =
          fmt::format("{}|{}|{:.0f}", exif.make, exif.model, f);
    }
    if (with_prior > 0) {
      LogInfo("mapping: EXIF focal lengths for {} of {} images (the rest guessed)", with_prior,
              features.size());
    }
  }
  const double seconds_reading = read_timer.ElapsedSeconds();

  const std::string& known_poses_dir = workspace_options.known_poses_dir;
  if (!root && !known_poses_dir.empty()) return {};  // rank 0 triangulates
  MappingProcess process;
  if (distributed) {
    process.clusters = ClusterRunner(ws, *distributed);
    process.merges = root;
  }
  MappingResult result =
      known_poses_dir.empty()
          ? RunMapping(matches, features, mapping_options, process)
          : TriangulateWithKnownPoses(matches, features, ReadColmapModel(known_poses_dir),
                                      mapping_options);
  if (!root) return {};  // its clusters are written; rank 0 merges and writes
  MappingSummary& summary = result.summary;
  summary.seconds_reading = seconds_reading;
  summary.messages.insert(summary.messages.begin(), messages.begin(), messages.end());

  // Ground truth, when the workspace has it (rendered scenes): scored before writing, so that the
  // summary carries it.
  const std::string gt_dir = ws.GtDir();
  if (summary.success && fs::exists(gt_dir + "/images.txt")) {
    try {
      summary.ground_truth =
          internal::ScoreSparseModel(ReadColmapTextPoses(gt_dir), result.models[0]);
    } catch (const Error& e) {
      LogWarning("ground truth in {} not used: {}", gt_dir, e.what());
    }
  }

  Timer write_timer;
  const std::string colour_dir = workspace_options.color_points ? images_dir : std::string();
  // Written twice: the summary's write time is only known afterwards (the second write is cheap).
  WriteSparseModels(ws.SparseDir(), &result.models, summary, colour_dir);
  if (!result.alternative_mapper.empty()) {
    WriteAlternativeModels(ws.SparseDir(), result.alternative_mapper, result.alternative_models);
  }
  summary.seconds_writing = write_timer.ElapsedSeconds();
  WriteStringAtomic(ws.SparseSummaryPath(), summary.ToJson());
  if (summary.success) {
    LogInfo("{}", summary.Brief());
  } else {
    LogWarning("{}", summary.Brief());
  }
  for (const std::string& u : summary.unregistered) LogInfo("not registered: {}", u);
  return summary;
}

}  // namespace

MappingSummary MapWorkspace(const Workspace& ws, const MapWorkspaceOptions& options) {
  return MapAndWrite(ws, options, nullptr);
}

MappingSummary MapWorkspace(const Workspace& ws, const MapWorkspaceOptions& options,
                            const DistributedRun& distributed) {
  if (!distributed.distributed()) return MapAndWrite(ws, options, nullptr);
  MappingSummary summary;
  // The cluster models go once rank 0 has written the merged one; a failed run keeps them for
  // the next one.
  RunOnEveryRank(distributed, "sparse: mapping", (fs::path(ws.SparseDir()) / kClustersDir).string(),
                 [&] { summary = MapAndWrite(ws, options, &distributed); });
  return summary;
}

}  // namespace mvr
