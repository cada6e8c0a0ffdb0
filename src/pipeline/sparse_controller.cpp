#include "mvr/pipeline/sparse_controller.h"

#include <filesystem>
#include <map>

#include <fmt/format.h>

#include "mvr/core/error.h"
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

MappingSummary MapWorkspace(const Workspace& ws, const MapWorkspaceOptions& workspace_options) {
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
  MappingResult result =
      known_poses_dir.empty()
          ? RunMapping(matches, features, mapping_options)
          : TriangulateWithKnownPoses(matches, features, ReadColmapModel(known_poses_dir),
                                      mapping_options);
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

}  // namespace mvr
