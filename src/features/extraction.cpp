#include "mvr/features/extraction.h"

#include <opencv2/core.hpp>

#include "features/backends.h"
#include "mvr/core/error.h"

namespace mvr {

void FeatureOptions::Check() const {
  MVR_CHECK_OPTION(detector == "sift" || detector == "harris" || detector == "opencv-sift",
                   "detector", "must be sift, harris or opencv-sift, not '" + detector + "'");
  MVR_CHECK_OPTION(max_orientations >= 1 && max_orientations <= 4, "max_orientations",
                   "must be in [1, 4]");
  MVR_CHECK_OPTION(num_threads >= 1, "num_threads", "must be >= 1");
  MVR_CHECK_OPTION(num_octaves <= 16, "num_octaves", "must be <= 16 (<= 0: automatic)");
  MVR_CHECK_OPTION(octave_resolution >= 1 && octave_resolution <= 10, "octave_resolution",
                   "must be in [1, 10]");
  MVR_CHECK_OPTION(first_octave == -1 || first_octave == 0, "first_octave", "must be -1 or 0");
  MVR_CHECK_OPTION(peak_threshold >= 0.0, "peak_threshold", "must be >= 0");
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

FeatureSet ExtractFeatures(const BitmapU8& gray, const FeatureOptions& options) {
  options.Check();
  if (gray.channels != 1 || gray.data.size() != static_cast<size_t>(gray.width) * gray.height) {
    throw InputError("", 0, "image",
                     "feature extraction needs a grey image (1 channel), got " +
                         std::to_string(gray.channels) + " channels");
  }
  if (options.detector == "sift") return features_internal::ExtractSift(gray, options);
  if (options.detector == "harris") return features_internal::ExtractHarris(gray, options);
  return features_internal::ExtractOpenCvSift(gray, options);
}

void SetOpenCvNumThreads(int num_threads) {
  cv::setNumThreads(num_threads);
}

}  // namespace mvr
