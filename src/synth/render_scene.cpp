// RenderScene: every view of a scene with its ground truth into a folder; the render cache.
#include <signal.h>
#include <unistd.h>

#include <cerrno>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/core/string_util.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
#include "mvr/synth/renderer.h"
#include "synth/ground_truth.h"
#include "synth/ray_scene.h"
#include "synth/view_renderer.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string Stem(const std::string& name) {
  return fs::path(name).replace_extension().string();
}

// The files a render wrote into its folder, one relative path a line: the only files of that
// folder the next render there may replace or remove.
constexpr char kRenderFileList[] = ".mvrecon-render-files";

std::vector<std::string> FilesBelow(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files.push_back(e.path().lexically_relative(dir).generic_string());
  }
  files.push_back(kRenderFileList);
  std::sort(files.begin(), files.end());
  return files;
}

// The earlier render's list; only plain relative paths below the folder count (an edited list
// must not reach outside it).
std::set<std::string> ReadRenderFileList(const std::string& dir) {
  std::set<std::string> files;
  std::ifstream in(fs::path(dir) / kRenderFileList);
  for (std::string line; std::getline(in, line);) {
    const fs::path p = fs::path(line).lexically_normal();
    if (line.empty() || p.is_absolute() || p.empty() || *p.begin() == "..") continue;
    files.insert(p.generic_string());
  }
  return files;
}

// Removes the files of the earlier render that this one did not write again (views fewer, no
// masks now), and the folders that leaves empty.
void RemoveEarlierRenderFiles(const std::string& dir, const std::set<std::string>& earlier,
                              const std::vector<std::string>& written) {
  const std::set<std::string> now(written.begin(), written.end());
  for (const std::string& rel : earlier) {
    if (now.count(rel)) continue;
    std::error_code ec;
    fs::path p = fs::path(dir) / rel;
    if (!fs::is_regular_file(fs::symlink_status(p, ec)) || !fs::remove(p, ec)) continue;
    for (p = p.parent_path(); p != fs::path(dir) && fs::is_empty(p, ec); p = p.parent_path()) {
      if (ec || !fs::remove(p, ec)) break;
    }
  }
}

// A fresh temporary folder beside `dir` (unique per process and call).
std::string UniqueTempDir(const std::string& dir) {
  static std::atomic<uint64_t> counter{0};
  fs::path p(dir);
  if (p.filename().empty()) p = p.parent_path();
  const fs::path tmp =
      p.parent_path() / ("." + p.filename().string() + ".tmp-" + std::to_string(getpid()) + "-" +
                         std::to_string(counter++));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec) throw Error(tmp.string() + ": cannot create folder: " + ec.message());
  return tmp.string();
}

// Removes the temporary folders of `dir` left by renders that were killed (their process is
// gone); folders of live processes (a render racing this one) are left alone.
void RemoveAbandonedTempDirs(const std::string& dir) {
  const fs::path p(dir);
  const std::string prefix = "." + p.filename().string() + ".tmp-";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(p.parent_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    int64_t pid = 0;
    if (!ParseInt64(rest.substr(0, rest.find('-')), &pid) || pid <= 0) continue;
    if (kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code rm;
      fs::remove_all(entry.path(), rm);
    }
  }
}

std::string SceneHash(const SceneDescription& scene, uint64_t seed) {
  Hasher h;
  for (const std::string& f : scene.input_files) h.AddFile(f);
  h.Add(static_cast<int64_t>(seed));
  h.Add(static_cast<int64_t>(kRendererVersion));
  return h.HexDigest();
}

nlohmann::json ManifestJson(const SceneDescription& scene, const RenderOptions& options, int spp,
                            const Reconstruction& gt, double min_depth, double max_depth,
                            double max_disparity, bool object_mesh_watertight) {
  nlohmann::json m;
  m["scene"] = scene.name;
  m["description"] = scene.description;
  m["scene_file"] =
      scene.source_path.empty() ? "" : fs::path(scene.source_path).filename().string();
  m["scene_hash"] = scene.input_files.empty() ? "" : SceneHash(scene, options.seed);
  m["renderer_version"] = kRendererVersion;
  m["seed"] = options.seed;
  m["num_images"] = scene.views.size();
  m["width"] = scene.camera.width;
  m["height"] = scene.camera.height;
  m["camera_model"] = scene.camera.ModelName();
  m["camera_params"] = scene.camera.params;
  m["known_intrinsics"] = true;
  m["has_distortion"] = scene.camera.HasDistortion();
  m["has_masks"] = scene.HasMasks();
  m["has_stereo_pairs"] = !scene.stereo_pairs.empty();
  m["num_stereo_pairs"] = scene.stereo_pairs.size();
  m["closed_loop"] = scene.closed_loop;
  m["ordered_sequence"] = scene.ordered_sequence;
  m["has_depth"] = true;
  m["has_mesh"] = true;
  m["has_object_mesh"] = scene.HasMasks();
  m["object_mesh_watertight"] = object_mesh_watertight;
  m["samples_per_pixel"] = spp;
  m["read_noise"] = scene.render.read_noise;
  m["shot_noise"] = scene.render.shot_noise;
  m["num_triangles"] = scene.NumTriangles();
  m["num_points3D"] = gt.NumPoints3D();
  m["num_observations"] = gt.ComputeNumObservations();
  m["min_depth"] = min_depth;
  m["max_depth"] = max_depth;
  if (!scene.stereo_pairs.empty()) m["max_disparity"] = max_disparity;
  nlohmann::json images = nlohmann::json::array();
  for (const SceneView& v : scene.views) images.push_back(v.name);
  m["images"] = images;
  nlohmann::json pairs = nlohmann::json::array();
  for (const StereoPair& p : scene.stereo_pairs) {
    pairs.push_back({{"left", scene.views[p.left_view].name},
                     {"right", scene.views[p.right_view].name},
                     {"baseline", p.baseline}});
  }
  m["stereo_pairs"] = pairs;
  return m;
}

void RenderSceneInto(const SceneDescription& scene, const RenderOptions& options,
                     const std::string& dir, RenderReport* report) {
  Timer total;
  options.Check();
  scene.Check();
  const int spp =
      options.samples_per_pixel > 0 ? options.samples_per_pixel : scene.render.samples_per_pixel;
  const int gt_points = options.gt_points_per_image >= 0 ? options.gt_points_per_image
                                                         : scene.render.gt_points_per_image;
  report->scene = scene.name;
  report->num_images = static_cast<int>(scene.views.size());
  report->width = scene.camera.width;
  report->height = scene.camera.height;
  report->samples_per_pixel = spp;
  report->num_triangles = scene.NumTriangles();

  const synth::RayScene rays(scene);
  const synth::ViewRenderer renderer(scene, rays);
  report->bvh_seconds = rays.build_seconds();

  const std::string images_dir = dir + "/images", masks_dir = dir + "/masks", gt_dir = dir + "/gt";
  std::vector<BitmapU8> images(scene.views.size());
  std::vector<BitmapF> left_depths(scene.views.size());
  std::vector<bool> is_left(scene.views.size(), false);
  for (const StereoPair& p : scene.stereo_pairs) is_left[p.left_view] = true;
  double min_depth = std::numeric_limits<double>::infinity(), max_depth = 0.0;
  {
    std::unique_ptr<Progress> progress;
    if (options.show_progress)
      progress = std::make_unique<Progress>("render " + scene.name, scene.views.size());
    for (size_t i = 0; i < scene.views.size(); ++i) {
      const SceneView& view = scene.views[i];
      Timer t;
      RenderedView rv =
          renderer.Render(view.cam_from_world, view.world_from_lights, static_cast<int>(i),
                          options.seed, spp, options.num_threads);
      report->render_seconds += t.ElapsedSeconds();
      t.Restart();
      WriteBitmap(images_dir + "/" + view.name, rv.image);
      if (!rv.mask.empty()) WriteBitmap(masks_dir + "/" + view.name, rv.mask);
      WritePfm(gt_dir + "/depth/" + Stem(view.name) + ".pfm", rv.depth);
      report->write_seconds += t.ElapsedSeconds();
      for (float z : rv.depth.data) {
        if (!std::isfinite(z)) continue;
        min_depth = std::min(min_depth, static_cast<double>(z));
        max_depth = std::max(max_depth, static_cast<double>(z));
      }
      images[i] = std::move(rv.image);
      if (is_left[i]) left_depths[i] = std::move(rv.depth);
      if (progress) progress->Advance();
    }
  }
  if (!std::isfinite(min_depth)) min_depth = 0.0;

  Timer gt_timer;
  const Reconstruction gt = synth::BuildGroundTruthModel(scene, rays, renderer, images, gt_points,
                                                         options.seed, options.num_threads);
  report->num_points3D = gt.NumPoints3D();
  report->num_observations = gt.ComputeNumObservations();
  double max_disparity = 0.0;
  std::vector<BitmapF> disparities;
  std::vector<BitmapU8> nonocc;
  for (const StereoPair& p : scene.stereo_pairs) {
    disparities.push_back(synth::DisparityFromDepth(left_depths[p.left_view],
                                                    scene.camera.FocalLengthX(), p.baseline));
    for (float d : disparities.back().data)
      if (std::isfinite(d)) max_disparity = std::max(max_disparity, static_cast<double>(d));
    nonocc.push_back(synth::NonOccludedMask(scene, rays, renderer, p, left_depths[p.left_view],
                                            options.num_threads));
  }
  report->ground_truth_seconds = gt_timer.ElapsedSeconds();

  Timer write_timer;
  WriteColmapText(gt_dir, gt);
  TriangleMesh all, masked;
  for (const SceneObject& o : scene.objects) {
    all.Append(o.mesh);
    if (o.mask) masked.Append(o.mesh);
  }
  WritePly(gt_dir + "/mesh.ply", MeshToPly(all));
  bool watertight = false;
  if (scene.HasMasks()) {
    watertight = true;
    for (const SceneObject& o : scene.objects)
      if (o.mask) watertight = watertight && o.mesh.IsWatertight();
    WritePly(gt_dir + "/object_mesh.ply", MeshToPly(masked));
  }
  if (!scene.stereo_pairs.empty()) {
    std::string pairs;
    for (size_t k = 0; k < scene.stereo_pairs.size(); ++k) {
      const StereoPair& p = scene.stereo_pairs[k];
      const std::string& left = scene.views[p.left_view].name;
      pairs += left + " " + scene.views[p.right_view].name + " " + FormatDouble(p.baseline) + "\n";
      WritePfm(gt_dir + "/disparity/" + Stem(left) + ".pfm", disparities[k]);
      WriteBitmap(gt_dir + "/nonocc/" + Stem(left) + ".png", nonocc[k]);
    }
    WriteStringAtomic(dir + "/stereo_pairs.txt", pairs);
  }
  const nlohmann::json manifest =
      ManifestJson(scene, options, spp, gt, min_depth, max_depth, max_disparity, watertight);
  WriteStringAtomic(dir + "/manifest.json", manifest.dump(2) + "\n");
  report->write_seconds += write_timer.ElapsedSeconds();
  report->total_seconds = total.ElapsedSeconds();
}

}  // namespace

void RenderOptions::Check() const {
  MVR_CHECK_OPTION(samples_per_pixel >= 0 && samples_per_pixel <= 1024, "samples_per_pixel",
                   "must be in 0..1024 (0 = the scene's value)");
  MVR_CHECK_OPTION(gt_points_per_image >= -1, "gt_points_per_image",
                   "must be >= 0 (or -1 = the scene's value)");
}

std::string RenderReport::ToJson() const {
  nlohmann::json j;
  j["scene"] = scene;
  j["out_dir"] = out_dir;
  j["num_images"] = num_images;
  j["width"] = width;
  j["height"] = height;
  j["samples_per_pixel"] = samples_per_pixel;
  j["num_triangles"] = num_triangles;
  j["num_points3D"] = num_points3D;
  j["num_observations"] = num_observations;
  j["bvh_seconds"] = bvh_seconds;
  j["render_seconds"] = render_seconds;
  j["seconds_per_image"] = SecondsPerImage();
  j["ground_truth_seconds"] = ground_truth_seconds;
  j["write_seconds"] = write_seconds;
  j["total_seconds"] = total_seconds;
  return j.dump(2);
}

struct SceneRenderer::Impl {
  const SceneDescription& scene;
  synth::RayScene rays;
  synth::ViewRenderer renderer;
  explicit Impl(const SceneDescription& s) : scene(s), rays(s), renderer(s, rays) {}
};

SceneRenderer::SceneRenderer(const SceneDescription& scene) {
  scene.Check();
  impl_ = std::make_unique<Impl>(scene);
}
SceneRenderer::~SceneRenderer() = default;

RenderedView SceneRenderer::RenderView(int view_index, const RenderOptions& options) const {
  MVR_CHECK(view_index >= 0 && view_index < static_cast<int>(impl_->scene.views.size()));
  const SceneView& v = impl_->scene.views[view_index];
  return Render(v.cam_from_world, v.world_from_lights, view_index, options);
}

RenderedView SceneRenderer::Render(const Rigid3d& cam_from_world, const Rigid3d& world_from_lights,
                                   int view_index, const RenderOptions& options) const {
  options.Check();
  return impl_->renderer.Render(cam_from_world, world_from_lights, view_index, options.seed,
                                options.samples_per_pixel, options.num_threads);
}

double SceneRenderer::bvh_seconds() const {
  return impl_->rays.build_seconds();
}

RenderReport RenderScene(const SceneDescription& scene, const RenderOptions& options,
                         const std::string& out_dir) {
  RenderReport report;
  report.out_dir = out_dir;
  const std::string tmp = UniqueTempDir(out_dir);
  try {
    RenderSceneInto(scene, options, tmp, &report);
    const std::vector<std::string> written = FilesBelow(tmp);
    std::string list;
    for (const std::string& rel : written) list += rel + "\n";
    WriteStringAtomic((fs::path(tmp) / kRenderFileList).string(), list);
    const std::set<std::string> earlier = ReadRenderFileList(out_dir);
    // File by file, never the folder as a whole: out_dir may hold files that are not the
    // render's (a workspace's scene/ folder, a user's folder given as --out).
    MergeDirInto(tmp, out_dir);
    RemoveEarlierRenderFiles(out_dir, earlier, written);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  return report;
}

std::string EnsureSceneRendered(const std::string& scene_file, uint64_t seed,
                                const std::string& cache_root) {
  const SceneDescription scene = LoadScene(scene_file);
  const std::string dir =
      (fs::path(cache_root) / (scene.name + "-" + SceneHash(scene, seed))).string();
  if (fs::exists(dir + "/manifest.json")) return dir;
  std::error_code ec;
  fs::create_directories(cache_root, ec);
  RemoveAbandonedTempDirs(dir);
  RenderOptions options;
  options.seed = seed;
  options.show_progress = false;
  const std::string tmp = UniqueTempDir(dir);
  RenderReport report;
  try {
    LogInfo("rendering scene {} into {}", scene.name, dir);
    RenderSceneInto(scene, options, tmp, &report);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  fs::rename(tmp, dir, ec);
  if (ec) {
    // Another process finished first: use its folder.
    fs::remove_all(tmp, ec);
    if (!fs::exists(dir + "/manifest.json"))
      throw Error(dir + ": cannot move the rendered scene into place");
  }
  return dir;
}

std::string ResolveSceneFile(const std::string& name_or_path) {
  if (fs::is_regular_file(name_or_path)) return name_or_path;
  std::vector<fs::path> tried;
  const std::string file = EndsWith(name_or_path, ".json") ? name_or_path : name_or_path + ".json";
  const bool bare = name_or_path.find('/') == std::string::npos;
  if (bare) {
    tried.push_back(fs::current_path() / "datasets-synthetic" / file);
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      fs::path d = exe.parent_path();
      for (int up = 0; up < 4 && !d.empty(); ++up) {
        tried.push_back(d / "datasets-synthetic" / file);
        // An installed mvrecon (PREFIX/bin/mvrecon) finds the scenes in PREFIX/share/mvrecon/.
        if (up == 1) tried.push_back(d / "share" / "mvrecon" / "datasets-synthetic" / file);
        if (d == d.parent_path()) break;
        d = d.parent_path();
      }
    }
    for (const fs::path& p : tried)
      if (fs::is_regular_file(p)) return p.string();
  }
  std::string where;
  for (const fs::path& p : tried) where += "\n  " + p.string();
  throw InputError(name_or_path,
                   bare ? "no such scene file; looked for:" + where : "no such scene file");
}

}  // namespace mvr
