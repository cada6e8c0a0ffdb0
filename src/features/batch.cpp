#include "mvr/features/batch.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/progress.h"
#include "mvr/core/string_util.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/feature_file.h"

namespace fs = std::filesystem;

namespace mvr {

void FeatureExtractionOptions::Check() const {
  features.Check();
  MVR_CHECK_OPTION(!images_dir.empty(), "images_dir", "must be set");
  MVR_CHECK_OPTION(!workspace.empty(), "workspace", "must be set");
}

std::string FeatureExtractionReport::Summary() const {
  std::ostringstream s;
  s << num_succeeded << " images, " << num_keypoints << " keypoints";
  if (num_succeeded > 0) s << " (" << num_keypoints / num_succeeded << " per image)";
  s << ", " << num_failed << " failed, " << seconds << " s";
  return s.str();
}

std::vector<std::string> ListImageFiles(const std::string& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir, "not a folder of images");
  static const char* kExt[] = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"};
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = ToLower(e.path().extension().string());
    if (std::find(std::begin(kExt), std::end(kExt), ext) == std::end(kExt)) continue;
    names.push_back(e.path().lexically_relative(dir).generic_string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

FeatureExtractionReport ExtractFeaturesFromFolder(const FeatureExtractionOptions& options) {
  options.Check();
  Timer timer;
  const std::vector<std::string> names = ListImageFiles(options.images_dir);
  // The workspace layout of pipeline/workspace.h (features sits below pipeline, so the paths are
  // spelled out here): WORKSPACE/features/NAME.feat.
  const std::string features_dir = options.workspace + "/features";
  fs::create_directories(features_dir);
  FeatureOptions per_image = options.features;
  per_image.num_threads = 1;
  FeatureExtractionReport report;
  report.images.resize(names.size());
  Progress progress("features", names.size());
  ParallelFor(
      0, static_cast<int64_t>(names.size()),
      [&](int64_t i) {
        ImageFeatureResult& r = report.images[i];
        r.name = names[i];
        try {
          const BitmapU8 gray = ReadBitmap(options.images_dir + "/" + r.name, 1);
          Timer t;
          const FeatureSet f = ExtractFeatures(gray, per_image);
          r.seconds = t.ElapsedSeconds();
          r.num_keypoints = static_cast<int>(f.keypoints.size());
          WriteFeatureFile(features_dir + "/" + r.name + ".feat", f);
          if (!options.export_colmap_dir.empty()) {
            WriteColmapFeatureText(options.export_colmap_dir + "/" + r.name + ".txt", f);
          }
          if (r.name == options.debug_image) {
            const BitmapU8 rgb = ReadBitmap(options.images_dir + "/" + r.name, 3);
            WriteBitmap(features_dir + "/debug/" + r.name + ".png",
                        DrawKeypoints(rgb, f.keypoints));
          }
          r.success = true;
        } catch (const std::exception& e) {
          r.success = false;
          r.error = e.what();
          LogWarning("features: skipping image {}: {}", r.name, e.what());
        }
        progress.Advance();
      },
      options.num_threads);
  progress.Done();
  for (const ImageFeatureResult& r : report.images) {
    if (r.success) {
      ++report.num_succeeded;
      report.num_keypoints += r.num_keypoints;
    } else {
      ++report.num_failed;
    }
  }
  if (!options.debug_image.empty() &&
      std::find(names.begin(), names.end(), options.debug_image) == names.end()) {
    LogWarning("features: --debug-image {} is not an image of {}", options.debug_image,
               options.images_dir);
  }
  report.seconds = timer.ElapsedSeconds();
  return report;
}

void WriteColmapFeatureText(const std::string& path, const FeatureSet& f) {
  MVR_CHECK(static_cast<size_t>(f.descriptors.rows()) == f.keypoints.size());
  MVR_CHECK(f.keypoints.empty() || f.descriptors.cols() == 128);
  std::string out;
  out.reserve(64 + f.keypoints.size() * 560);
  out += std::to_string(f.keypoints.size()) + " 128\n";
  char buf[128];
  for (size_t i = 0; i < f.keypoints.size(); ++i) {
    const Keypoint& k = f.keypoints[i];
    std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g %.9g", k.x, k.y, k.scale, k.orientation);
    out += buf;
    for (int j = 0; j < 128; ++j) {
      out += ' ';
      out += std::to_string(static_cast<int>(f.descriptors(static_cast<Eigen::Index>(i), j)));
    }
    out += '\n';
  }
  WriteStringAtomic(path, out);
}

FeatureSet ReadColmapFeatureText(const std::string& path) {
  std::istringstream in(ReadFileToString(path));
  FeatureSet f;
  f.detector = "colmap-text";
  std::string line;
  int line_no = 1;
  if (!std::getline(in, line)) throw InputError(path, 1, "header", "empty file");
  const std::vector<std::string> head = Split(line, " \t\r");
  int64_t n = 0, dim = 0;
  if (head.size() != 2 || !ParseInt64(head[0], &n) || !ParseInt64(head[1], &dim) || n < 0 ||
      dim != 128) {
    throw InputError(path, 1, "header", "expected 'N 128', got '" + line + "'");
  }
  f.keypoints.resize(n);
  f.descriptors.resize(n, 128);
  for (int64_t i = 0; i < n; ++i) {
    ++line_no;
    if (!std::getline(in, line)) throw InputError(path, line_no, "keypoint", "missing line");
    const std::vector<std::string> t = Split(line, " \t\r");
    if (t.size() != 132) {
      throw InputError(path, line_no, "keypoint",
                       "expected 132 values, got " + std::to_string(t.size()));
    }
    double v[4];
    for (int j = 0; j < 4; ++j) {
      if (!ParseDouble(t[j], &v[j])) throw InputError(path, line_no, "keypoint", "bad number");
    }
    f.keypoints[i] = {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]),
                      static_cast<float>(v[3]), 0.f};
    for (int j = 0; j < 128; ++j) {
      int64_t d = 0;
      if (!ParseInt64(t[4 + j], &d) || d < 0 || d > 255) {
        throw InputError(path, line_no, "descriptor", "values must be integers in [0, 255]");
      }
      f.descriptors(i, j) = static_cast<uint8_t>(d);
    }
  }
  return f;
}

BitmapU8 DrawKeypoints(const BitmapU8& image, const std::vector<Keypoint>& keypoints) {
  MVR_CHECK(image.channels == 1 || image.channels == 3);
  cv::Mat src(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
              const_cast<uint8_t*>(image.data.data()));
  BitmapU8 out(image.width, image.height, 3);
  cv::Mat dst(out.height, out.width, CV_8UC3, out.data.data());
  if (image.channels == 1) {
    cv::cvtColor(src, dst, cv::COLOR_GRAY2RGB);
  } else {
    src.copyTo(dst);
  }
  constexpr int kShift = 4;  // sub-pixel drawing (coordinates * 16)
  for (const Keypoint& k : keypoints) {
    // COLMAP convention -> OpenCV pixel centres: subtract 0.5.
    const double cx = k.x - 0.5, cy = k.y - 0.5, r = std::max(1.0, 3.0 * k.scale);
    const cv::Point c(cvRound(cx * 16), cvRound(cy * 16));
    const cv::Point e(cvRound((cx + r * std::cos(k.orientation)) * 16),
                      cvRound((cy + r * std::sin(k.orientation)) * 16));
    const cv::Scalar colour(255, 220, 0);
    cv::circle(dst, c, cvRound(r * 16), colour, 1, cv::LINE_AA, kShift);
    cv::line(dst, c, e, cv::Scalar(255, 40, 40), 1, cv::LINE_AA, kShift);
  }
  return out;
}

}  // namespace mvr
