#include "mvr/pipeline/stereo_dataset.h"

#include <filesystem>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/pfm.h"
#include "mvr/io/stereo_pairs.h"
#include "mvr/stereo/stereo_output.h"

namespace fs = std::filesystem;

namespace mvr {

StereoEvaluation EvaluateStereoDataset(const std::string& dataset_dir,
                                       const StereoEvaluationOptions& options,
                                       const std::string& output_dir) {
  options.Check();
  const fs::path root(dataset_dir);
  const std::vector<StereoPairEntry> entries =
      ReadStereoPairs((root / "stereo_pairs.txt").string());
  const std::vector<StereoVariant> variants = StereoVariantsToRun(options);
  StereoEvaluation ev;
  ev.num_threads = ResolveNumThreads(options.match.num_threads);
  for (const StereoVariant& v : variants) ev.labels.push_back(v.label);
  for (const StereoPairEntry& e : entries) {
    const std::string stem = fs::path(e.left).stem().string();
    const std::string lpath = (root / "images" / e.left).string();
    const std::string rpath = (root / "images" / e.right).string();
    const std::string gpath = (root / "gt" / "disparity" / (stem + ".pfm")).string();
    const BitmapU8 left = ReadBitmap(lpath), right = ReadBitmap(rpath);
    const BitmapF truth = ReadTrueDisparity(gpath);
    if (truth.width != left.width || truth.height != left.height || truth.channels != 1) {
      throw InputError(gpath, 0, "size", "the true disparity does not match " + lpath + " in size");
    }
    std::vector<BitmapF> disparities;
    StereoPairEvaluation pe =
        EvaluateStereoPair(left, right, truth, lpath, rpath, variants, options, &disparities);
    pe.left = e.left;
    pe.right = e.right;
    if (!output_dir.empty()) {
      const fs::path dir = fs::path(output_dir) / stem;
      fs::create_directories(dir);
      const double lo = pe.min_disparity, hi = pe.min_disparity + pe.num_disparities - 1;
      for (size_t i = 0; i < variants.size(); ++i) {
        WritePfm((dir / (variants[i].label + ".pfm")).string(), disparities[i]);
        WriteBitmap((dir / (variants[i].label + ".png")).string(),
                    ColorizeMap(disparities[i], lo, hi));
      }
    }
    ev.pairs.push_back(std::move(pe));
  }
  AddStereoEvaluationMeans(&ev);
  return ev;
}

}  // namespace mvr
