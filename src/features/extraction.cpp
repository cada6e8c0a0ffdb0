#include "mvr/features/extraction.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "features/backends.h"
#include "mvr/core/error.h"

namespace mvr {

void FeatureOptions::Check() const {
  MVR_CHECK_OPTION(detector == "sift" || detector == "harris" || detector == "opencv-sift",
                   "detector", "must be sift, harris or opencv-sift, not '" + detector + "'");
  MVR_CHECK_OPTION(max_orientations >= 1 && max_orientations <= 4, "max_orientations",
                   "must be in [1, 4]");
  MVR_CHECK_OPTION(num_threads >= 1, "num_threads", "must be >= 1");
  MVR_CHECK_OPTION(max_image_size <= 0 || max_image_size >= 16, "max_image_size",
                   "must be >= 16 (or <= 0: never scale)");
  MVR_CHECK_OPTION(num_octaves <= 16, "num_octaves", "must be <= 16 (<= 0: automatic)");
  MVR_CHECK_OPTION(octave_resolution >= 1 && octave_resolution <= 10, "octave_resolution",
                   "must be in [1, 10]");
  MVR_CHECK_OPTION(first_octave == -1 || first_octave == 0, "first_octave", "must be -1 or 0");
  MVR_CHECK_OPTION(peak_threshold >= 0.0, "peak_threshold", "must be >= 0");
  MVR_CHECK_OPTION(max_peak_threshold_halvings >= 0 && max_peak_threshold_halvings <= 10,
                   "max_peak_threshold_halvings", "must be in [0, 10]");
  MVR_CHECK_OPTION(edge_threshold >= 1.0, "edge_threshold", "must be >= 1");
  MVR_CHECK_OPTION(sigma > 0.5 && sigma < 10.0, "sigma", "must be in (0.5, 10)");
  MVR_CHECK_OPTION(input_sigma >= 0.0 && input_sigma < sigma, "input_sigma",
                   "must be in [0, sigma)");
  MVR_CHECK_OPTION(harris_response == "harris" || harris_response == "shi-tomasi",
                   "harris_response", "must be harris or shi-tomasi");
  MVR_CHECK_OPTION(harris_k > 0.0 && harris_k < 0.25, "harris_k", "must be in (0, 0.25)");
  MVR_CHECK_OPTION(harris_integration_sigma > 0.3 && harris_integration_sigma < 10.0,
                   "harris_integration_sigma", "must be in (0.3, 10)");
  MVR_CHECK_OPTION(harris_derivative_sigma >= 0.0 && harris_derivative_sigma < 10.0,
                   "harris_derivative_sigma", "must be in [0, 10)");
  MVR_CHECK_OPTION(harris_num_levels >= 1 && harris_num_levels <= 10, "harris_num_levels",
                   "must be in [1, 10]");
  MVR_CHECK_OPTION(harris_threshold >= 0.0 && harris_threshold < 1.0, "harris_threshold",
                   "must be in [0, 1)");
  MVR_CHECK_OPTION(harris_descriptor_scale > 0.5 && harris_descriptor_scale < 10.0,
                   "harris_descriptor_scale", "must be in (0.5, 10)");
}

namespace {

FeatureSet ExtractAtSize(const BitmapU8& gray, const FeatureOptions& options) {
  if (options.detector == "sift") return features_internal::ExtractSift(gray, options);
  if (options.detector == "harris") return features_internal::ExtractHarris(gray, options);
  return features_internal::ExtractOpenCvSift(gray, options);
}

// ExtractFeatures at the options' peak threshold, without the retry for too few keypoints.
FeatureSet ExtractScaled(const BitmapU8& gray, const FeatureOptions& options) {
  if (gray.channels != 1 || gray.data.size() != static_cast<size_t>(gray.width) * gray.height) {
    throw InputError("", 0, "image",
                     "feature extraction needs a grey image (1 channel), got " +
                         std::to_string(gray.channels) + " channels");
  }
  const int longer = std::max(gray.width, gray.height);
  if (options.max_image_size > 0 && longer > options.max_image_size) {
    // COLMAP's rule: the longer side becomes max_image_size, the other one keeps the aspect
    // ratio; coordinates scale back per axis (x, y in the corner-origin convention scale as they
    // are) and the scale by the mean of the two factors.
    const double s = static_cast<double>(options.max_image_size) / longer;
    const int w = std::max(1, static_cast<int>(std::lround(gray.width * s)));
    const int h = std::max(1, static_cast<int>(std::lround(gray.height * s)));
    BitmapU8 small(w, h, 1);
    const cv::Mat src(gray.height, gray.width, CV_8UC1, const_cast<uint8_t*>(gray.data.data()));
    cv::Mat dst(h, w, CV_8UC1, small.data.data());
    cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
    FeatureSet f = ExtractAtSize(small, options);
    const float sx = static_cast<float>(gray.width) / w, sy = static_cast<float>(gray.height) / h;
    const float ss = 0.5f * (sx + sy);
    for (Keypoint& k : f.keypoints) {
      k.x *= sx;
      k.y *= sy;
      k.scale *= ss;
    }
    return f;
  }
  return ExtractAtSize(gray, options);
}

}  // namespace

FeatureSet ExtractFeatures(const BitmapU8& gray, const FeatureOptions& options) {
  options.Check();
  FeatureSet f = ExtractScaled(gray, options);
  // A nearly textureless image (a plaster object on black) gives a few hundred keypoints at the
  // usual threshold, too few for enough pairs to verify; its faint extrema are still repeatable.
  // Our sift lowers the threshold inside ExtractSift, from the one scale space it builds (the same
  // result as extracting again); harris has no peak threshold. opencv-sift extracts again:
  // cv::SIFT builds its scale space inside detectAndCompute and offers no way to reuse it.
  if (options.detector != "opencv-sift") return f;
  FeatureOptions lower = options;
  for (int k = 0; k < options.max_peak_threshold_halvings &&
                  static_cast<int>(f.keypoints.size()) < options.min_features;
       ++k) {
    lower.peak_threshold *= 0.5;
    f = ExtractScaled(gray, lower);
  }
  return f;
}

void SetOpenCvNumThreads(int num_threads) {
  cv::setNumThreads(num_threads);
}

}  // namespace mvr
