// The render and features stages.
#include <filesystem>

#include "mvr/core/logging.h"
#include "mvr/core/string_util.h"
#include "mvr/pipeline/features_controller.h"
#include "mvr/synth/renderer.h"
#include "mvr/synth/scene.h"
#include "option_table.h"
#include "stages.h"

namespace fs = std::filesystem;

namespace mvr::internal {

const nlohmann::json& StageContext::Section(const std::string& name) const {
  static const nlohmann::json kNull;
  if (!config.is_object() || !config.contains(name)) return kNull;
  return config.at(name);
}

void StageContext::ReadOptions(const OptionTable& table) const {
  const std::string& name = table.section();
  table.Read(Section(name), config_file);
  // The command line comes last: it overrides the config file.
  const auto it = options->stage_options.find(name);
  if (it != options->stage_options.end()) table.ReadText(it->second);
}

void StageContext::CheckOptions(const OptionTable& table,
                                const std::function<void()>& check) const {
  try {
    check();
  } catch (const OptionError& e) {
    if (!e.file().empty() || config_file.empty()) throw;
    // Check() names a field of the options struct ("max_orientations", "matcher.max_ratio"):
    // its last part is the config key where the two agree.
    const std::string key = e.field().substr(e.field().rfind('.') + 1);
    const std::string& name = table.section();
    const nlohmann::json& section = Section(name);
    const auto flags = options->stage_options.find(name);
    const bool from_flag = flags != options->stage_options.end() && flags->second.count(key) > 0;
    if (!from_flag && section.is_object() && section.contains(key)) {
      throw OptionError(config_file, name + "." + key, e.message());
    }
    throw;
  }
}

void HashImageFolder(const std::string& dir, Hasher* hasher) {
  if (!fs::is_directory(dir)) {
    hasher->Add("no images");
    return;
  }
  for (const std::string& name : ListImageFiles(dir)) {
    hasher->Add(name);
    hasher->AddFile((fs::path(dir) / name).string());
  }
}

namespace {

class RenderStage : public Stage {
 public:
  explicit RenderStage(const StageContext& c) : context_(c) {
    options_.seed = c.options->seed;
    options_.num_threads = c.options->num_threads;
    table_
        .Add("samples_per_pixel", &options_.samples_per_pixel,
             "Rays per pixel (0: the scene's render.spp)")
        .Add("gt_points_per_image", &options_.gt_points_per_image,
             "True 3-D points per image in gt/points3D.txt (-1: the scene's)");
    c.ReadOptions(table_);
    c.CheckOptions(table_, [&] { options_.Check(); });
  }
  std::string Name() const override { return "render"; }
  std::vector<std::string> DependsOn() const override { return {}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.SceneDir(); }
  std::string OptionsKey() const override {
    return table_.Key() + "seed=" + std::to_string(options_.seed) +
           ";renderer=" + std::to_string(kRendererVersion);
  }
  std::vector<OptionInfo> DescribeOptions() const override { return table_.Describe(); }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    h->AddFile(ws.input().source);
    // Files the scene refers to (meshes, textures) sit beside it.
    const fs::path dir = fs::path(ws.input().source).parent_path();
    for (const char* sub : {"meshes", "textures"}) {
      if (!fs::is_directory(dir / sub)) continue;
      std::vector<std::string> files;
      for (const auto& e : fs::recursive_directory_iterator(dir / sub)) {
        if (e.is_regular_file()) files.push_back(e.path().string());
      }
      std::sort(files.begin(), files.end());
      for (const std::string& f : files) h->Add(f).AddFile(f);
    }
  }
  StageDecision Needed(const Workspace& ws) const override {
    if (ws.input().kind != InputKind::kScene) return {false, "input is a folder of images"};
    return {true, ""};
  }
  void Run(const Workspace& ws, StageReport* report) override {
    const SceneDescription scene = LoadScene(ws.input().source);
    const RenderReport r = RenderScene(scene, options_, ws.SceneDir());
    report->result = RenderResult{r.num_images, static_cast<int64_t>(r.num_triangles),
                                  static_cast<int64_t>(r.num_points3D), r.SecondsPerImage()};
  }

 private:
  StageContext context_;
  RenderOptions options_;
  OptionTable table_{"render"};
};

class FeaturesStage : public Stage {
 public:
  explicit FeaturesStage(const StageContext& c) {
    FeatureOptions& f = options_.features;
    options_.num_threads = c.options->num_threads;
    table_.Add("detector", &f.detector, "sift (ours), harris (structure tensor) or opencv-sift")
        .Choices({"sift", "harris", "opencv-sift"})
        .Add("max_features", &f.max_features,
             "Feature budget per image (the strongest, spread over the image); <= 0: all")
        .Add("max_image_size", &f.max_image_size,
             "Longer image side (pixels) above which images are scaled down for extraction "
             "(keypoints in full-size coordinates; COLMAP's default); <= 0: never")
        // RootSIFT, COLMAP's default normalisation, where the library keeps plain SIFT: on the
        // real kermit set it registers every photo, plain SIFT all but one (weak pairs verify).
        .Add("root_sift", &f.root_sift, true,
             "RootSIFT descriptors (L1, square root) instead of L2 with clipping")
        .Add("upright", &f.upright, "No orientation (0 for every keypoint)")
        .Add("max_orientations", &f.max_orientations, "Orientations per detection (1-4)")
        .Add("num_octaves", &f.num_octaves, "SIFT octaves (<= 0: as many as OpenCV)")
        .Add("octave_resolution", &f.octave_resolution, "SIFT DoG levels per octave")
        .Add("first_octave", &f.first_octave, "-1: upsample the image first, 0: do not")
        .Add("peak_threshold", &f.peak_threshold,
             "SIFT peak threshold, COLMAP/VLFeat semantics (OpenCV contrastThreshold / levels)")
        .Add("min_features", &f.min_features,
             "An image with fewer SIFT keypoints is extracted again at half the peak threshold "
             "(<= 0: never)")
        .Add("max_peak_threshold_halvings", &f.max_peak_threshold_halvings,
             "Most halvings of the peak threshold for an image with fewer than min_features")
        .Add("edge_threshold", &f.edge_threshold, "SIFT principal-curvature ratio of edges")
        .Add("harris_response", &f.harris_response,
             "harris: the corner response, det - k tr^2 (harris) or the smaller eigenvalue")
        .Choices({"harris", "shi-tomasi"})
        .Add("harris_threshold", &f.harris_threshold, "harris: response threshold, [0, 1)")
        .Add("export_colmap", &options_.export_colmap_dir,
             "Also write COLMAP text features DIR/NAME.txt (colmap feature_importer); \"\": no")
        .Add("debug_image", &debug_image_,
             "Draw this image's keypoints into features/debug/NAME.png (\"\": the first image)")
        .Add("max_image_pixels", &options_.max_image_pixels,
             "An image whose header claims more pixels is skipped before decoding; <= 0: no "
             "limit");
    c.ReadOptions(table_);
    c.CheckOptions(table_, [&] { f.Check(); });
  }
  const FeatureExtractionOptions& options() const { return options_; }
  std::string Name() const override { return "features"; }
  std::vector<std::string> DependsOn() const override { return {"render"}; }
  std::string OutputDir(const Workspace& ws) const override { return ws.FeaturesDir(); }
  std::string OptionsKey() const override { return table_.Key(); }
  std::vector<OptionInfo> DescribeOptions() const override { return table_.Describe(); }
  void HashInputs(const Workspace& ws, Hasher* h) const override {
    HashImageFolder(ws.ImagesDir(), h);
  }
  StageDecision Needed(const Workspace& ws) const override {
    if (ws.input().kind != InputKind::kScene && !fs::is_directory(ws.ImagesDir())) {
      return {false, "no image folder " + ws.ImagesDir()};
    }
    return {true, ""};
  }
  void Prepare(const StageRunContext& context) override { run_ = context; }
  bool Distributed() const override { return true; }  // by image
  void Run(const Workspace& ws, StageReport* report) override {
    // Feature files of images no longer in the input are removed by the runner once the stage
    // has finished (they are outputs of an earlier run it did not write again), before
    // matching can see them; a file mvrecon did not write is never removed.
    FeatureExtractionOptions o = options_;
    const std::vector<std::string> names = ListImageFiles(ws.ImagesDir());
    o.debug_image = debug_image_;
    if (o.debug_image.empty() && !names.empty()) o.debug_image = names.front();
    // The images a killed run of the same key finished keep their feature files.
    for (const std::string& path : run_.resumable) {
      if (EndsWith(path, ".feat")) o.finished_images.insert(path.substr(0, path.size() - 5));
    }
    if (!o.finished_images.empty() && run_.rank() == 0) {
      LogInfo("features: keeping the feature files of {} images from an unfinished run",
              o.finished_images.size());
    }
    const FeatureExtractionReport r = ExtractWorkspaceFeatures(ws, o, run_.communicator);
    if (run_.rank() != 0) return;  // rank 0 reports every rank's images
    report->result = FeaturesResult{
        r.num_succeeded, r.num_failed, static_cast<int64_t>(r.num_keypoints),
        r.num_succeeded ? static_cast<double>(r.num_keypoints) / r.num_succeeded : 0.0};
    for (const ImageFeatureResult& im : r.images) {
      if (!im.success) report->warnings.push_back(im.name + ": " + im.error);
    }
    if (r.num_succeeded == 0) throw Error("no image could be read in " + ws.ImagesDir());
  }

 private:
  FeatureExtractionOptions options_;
  std::string debug_image_;
  StageRunContext run_;
  OptionTable table_{"features"};
};

}  // namespace

std::unique_ptr<Stage> MakeRenderStage(const StageContext& c) {
  return std::make_unique<RenderStage>(c);
}
std::unique_ptr<Stage> MakeFeaturesStage(const StageContext& c) {
  return std::make_unique<FeaturesStage>(c);
}

FeatureOptions FeaturesStageOptions(const StageContext& c) {
  return FeaturesStage(c).options().features;
}

}  // namespace mvr::internal
