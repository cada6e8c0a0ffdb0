#include "mvr/pipeline/feature_evaluation.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/progress.h"
#include "mvr/core/timer.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"

namespace fs = std::filesystem;

namespace mvr {

void FeatureEvaluationOptions::Check() const {
  MVR_CHECK_OPTION(!detectors.empty(), "detectors", "name at least one");
  for (const std::string& d : detectors) {
    MVR_CHECK_OPTION(d == "sift" || d == "harris" || d == "opencv-sift" || d == "colmap",
                     "detectors", "unknown detector '" + d + "'");
  }
  MVR_CHECK_OPTION(pair_step >= 1, "pair_step", "must be >= 1");
  MVR_CHECK_OPTION(colmap_threads >= 1, "colmap_threads", "must be >= 1");
  metrics.Check();
}

namespace {

std::string Stem(const std::string& name) {
  const size_t dot = name.find_last_of('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

// Runs COLMAP's CPU SIFT on `names` with COLMAP's options mapped from ours; returns the features
// by name and the wall time.
std::map<std::string, FeatureSet> RunColmap(const std::string& images_dir,
                                            const std::vector<std::string>& names,
                                            const FeatureOptions& f, int threads, double* seconds) {
  const fs::path tmp =
      fs::temp_directory_path() /
      fmt::format("mvr-colmap-features-{}-{}", ::getpid(), reinterpret_cast<uintptr_t>(&names));
  fs::create_directories(tmp);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{tmp};
  {
    std::ofstream list(tmp / "list.txt");
    for (const std::string& n : names) list << n << "\n";
  }
  const std::string cmd = fmt::format(
      "QT_QPA_PLATFORM=offscreen colmap feature_extractor --database_path {} --image_path {} "
      "--image_list_path {} --ImageReader.single_camera 1 --SiftExtraction.use_gpu 0 "
      "--SiftExtraction.num_threads {} --SiftExtraction.max_num_features {} "
      "--SiftExtraction.first_octave {} --SiftExtraction.num_octaves {} "
      "--SiftExtraction.octave_resolution {} --SiftExtraction.peak_threshold {} "
      "--SiftExtraction.edge_threshold {} --SiftExtraction.max_num_orientations {} "
      "--SiftExtraction.upright {} > {} 2>&1",
      (tmp / "db.db").string(), images_dir, (tmp / "list.txt").string(), threads,
      f.max_features > 0 ? f.max_features : 1000000, f.first_octave,
      f.num_octaves > 0 ? f.num_octaves : 4, f.octave_resolution, f.peak_threshold,
      f.edge_threshold, f.max_orientations, f.upright ? 1 : 0, (tmp / "log.txt").string());
  Timer t;
  const int rc = std::system(cmd.c_str());
  *seconds = t.ElapsedSeconds();
  if (rc != 0) throw Error("colmap feature_extractor failed (exit " + std::to_string(rc) + ")");
  return ReadColmapDatabaseFeatures((tmp / "db.db").string());
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

}  // namespace

FeatureEvaluation EvaluateFeatureDetectors(const std::string& dir,
                                           const FeatureEvaluationOptions& options) {
  options.Check();
  const Reconstruction gt = ReadColmapText(dir + "/gt");
  FeatureEvaluation result;
  result.pairs = options.pairs;
  if (result.pairs.empty()) {
    std::vector<std::string> names;
    for (const auto& [id, image] : gt.Images()) {
      if (image.registered) names.push_back(image.name);
    }
    std::sort(names.begin(), names.end());
    for (size_t i = 0; i + options.pair_step < names.size(); ++i) {
      result.pairs.emplace_back(names[i], names[i + options.pair_step]);
    }
  }
  if (options.max_pairs > 0 && static_cast<int>(result.pairs.size()) > options.max_pairs) {
    result.pairs.resize(options.max_pairs);
  }
  std::set<std::string> needed;
  for (const auto& [a, b] : result.pairs) {
    needed.insert(a);
    needed.insert(b);
  }
  const std::vector<std::string> names(needed.begin(), needed.end());

  // Ground truth per image.
  std::map<std::string, BitmapF> depths;
  std::map<std::string, FeatureEvalView> views;
  for (const std::string& n : names) {
    const Image* image = gt.FindImageWithName(n);
    if (image == nullptr || !image->registered) {
      throw InputError(dir + "/gt/images.txt", 0, "name", "no registered image " + n);
    }
    depths[n] = ReadPfm(dir + "/gt/depth/" + Stem(n) + ".pfm");
  }
  for (const std::string& n : names) {
    const Image* image = gt.FindImageWithName(n);
    FeatureEvalView v;
    v.camera = gt.GetCamera(image->camera_id);
    v.cam_from_world = image->cam_from_world;
    v.depth = &depths.at(n);
    views[n] = v;
  }
  std::map<std::string, BitmapU8> grays;
  for (const std::string& n : names) grays[n] = ReadBitmap(dir + "/images/" + n, 1);

  for (const std::string& detector : options.detectors) {
    DetectorEvaluation de;
    de.detector = detector;
    std::map<std::string, FeatureSet> features;
    double seconds = 0;
    try {
      if (detector == "colmap") {
        features =
            RunColmap(dir + "/images", names, options.features, options.colmap_threads, &seconds);
      } else {
        FeatureOptions fo = options.features;
        fo.detector = detector;
        if (detector == "opencv-sift") SetOpenCvNumThreads(fo.num_threads);
        Progress progress(detector, names.size());
        for (const std::string& n : names) {
          Timer t;
          features[n] = ExtractFeatures(grays.at(n), fo);
          seconds += t.ElapsedSeconds();
          progress.Advance();
        }
      }
    } catch (const std::exception& e) {
      de.error = e.what();
      LogWarning("eval-features: {} failed: {}", detector, e.what());
      result.detectors.push_back(de);
      continue;
    }
    de.num_images = static_cast<int>(names.size());
    de.ms_per_image = names.empty() ? 0.0 : 1e3 * seconds / names.size();
    double kps = 0;
    for (const std::string& n : names) kps += features[n].keypoints.size();
    de.keypoints_per_image = names.empty() ? 0.0 : kps / names.size();
    std::vector<double> rep, ms, cm;
    for (const auto& [a, b] : result.pairs) {
      const FeatureSet& fa = features[a];
      const FeatureSet& fb = features[b];
      const FeaturePairMetrics m =
          EvaluateFeaturePair(fa.keypoints, fa.descriptors, views.at(a), fb.keypoints,
                              fb.descriptors, views.at(b), options.metrics);
      de.pairs.push_back(m);
      rep.push_back(m.repeatability);
      ms.push_back(m.matching_score);
      cm.push_back(m.num_correct_matches);
    }
    de.repeatability = Mean(rep);
    de.matching_score = Mean(ms);
    de.correct_matches = Mean(cm);
    result.detectors.push_back(de);
  }
  return result;
}

std::string FeatureEvaluation::ToTable() const {
  std::ostringstream s;
  s << fmt::format("{} pairs\n", pairs.size());
  s << fmt::format("{:<12} {:>10} {:>10} {:>13} {:>14} {:>15}\n", "detector", "ms/image",
                   "kp/image", "repeatability", "matching score", "correct matches");
  for (const DetectorEvaluation& d : detectors) {
    if (!d.error.empty()) {
      s << fmt::format("{:<12} failed: {}\n", d.detector, d.error);
      continue;
    }
    s << fmt::format("{:<12} {:>10.1f} {:>10.0f} {:>13.3f} {:>14.3f} {:>15.1f}\n", d.detector,
                     d.ms_per_image, d.keypoints_per_image, d.repeatability, d.matching_score,
                     d.correct_matches);
  }
  return s.str();
}

std::string FeatureEvaluation::ToJson() const {
  nlohmann::json j;
  j["pairs"] = nlohmann::json::array();
  for (const auto& [a, b] : pairs) j["pairs"].push_back({a, b});
  j["detectors"] = nlohmann::json::array();
  for (const DetectorEvaluation& d : detectors) {
    nlohmann::json e;
    e["detector"] = d.detector;
    if (!d.error.empty()) e["error"] = d.error;
    e["num_images"] = d.num_images;
    e["ms_per_image"] = d.ms_per_image;
    e["keypoints_per_image"] = d.keypoints_per_image;
    e["repeatability"] = d.repeatability;
    e["matching_score"] = d.matching_score;
    e["correct_matches"] = d.correct_matches;
    e["per_pair"] = nlohmann::json::array();
    for (const FeaturePairMetrics& m : d.pairs) {
      e["per_pair"].push_back({{"keypoints1", m.num_keypoints1},
                               {"keypoints2", m.num_keypoints2},
                               {"covisible1", m.num_covisible1},
                               {"covisible2", m.num_covisible2},
                               {"repeated1", m.num_repeated1},
                               {"repeated2", m.num_repeated2},
                               {"repeatability", m.repeatability},
                               {"matches", m.num_matches},
                               {"correct_matches", m.num_correct_matches},
                               {"matching_score", m.matching_score}});
    }
    j["detectors"].push_back(e);
  }
  return j.dump(2) + "\n";
}

}  // namespace mvr
