// One interface over the project's semi-global matcher and the OpenCV references (StereoSGBM in
// its three modes, StereoBM), so that a comparison is one option. All return the disparity of the
// left view in the project's convention (left x matches right x - d, invalid = NaN, top row first).
#pragma once

#include <memory>
#include <string>

#include "mvr/core/bitmap.h"
#include "mvr/stereo/sgm.h"

namespace mvr {

enum class StereoMethod {
  kSgm,             // "sgm": this module's census + SGM (sgm.h)
  kOpenCvSgbm3Way,  // "opencv-sgbm": cv::StereoSGBM MODE_SGBM_3WAY (3 paths, the speed reference)
  kOpenCvSgbm,      // "opencv-sgbm-5dir": cv::StereoSGBM MODE_SGBM (5 paths, one pass)
  kOpenCvSgbmHH,    // "opencv-sgbm-hh": cv::StereoSGBM MODE_HH (8 paths, full volume)
  kOpenCvBm,        // "opencv-bm": cv::StereoBM (block matching)
};
const char* StereoMethodName(StereoMethod method);
bool StereoMethodFromName(const std::string& name, StereoMethod* method);

// Parameters of the OpenCV matchers; the defaults follow OpenCV's documentation and its
// stereo_match sample (P1 = 8 * block^2, P2 = 32 * block^2 for grey images).
struct OpenCvStereoOptions {
  int sgbm_block_size = 5;  // odd, 1..11
  int sgbm_p1 = 0;          // 0: 8 * block^2
  int sgbm_p2 = 0;          // 0: 32 * block^2
  int sgbm_pre_filter_cap = 63;
  int sgbm_uniqueness_ratio = 10;
  int bm_block_size = 15;  // odd, 5..255
  int bm_pre_filter_cap = 31;
  int bm_texture_threshold = 10;
  int bm_uniqueness_ratio = 15;
  int disp12_max_diff = 1;  // left-right check, pixels (-1 disables)
  int speckle_window_size = 100;
  double speckle_range = 2.0;  // pixels
  void Check() const;
};

struct StereoMatchOptions {
  StereoMethod method = StereoMethod::kSgm;
  // Disparities min_disparity .. min_disparity + num_disparities - 1 (the OpenCV matchers round
  // num_disparities up to a multiple of 16).
  int min_disparity = 0;
  int num_disparities = 128;
  int num_threads = -1;  // OpenCV: cv::setNumThreads for the duration of Compute
  SgmOptions sgm;        // its disparity range and thread count are taken from the fields above
  OpenCvStereoOptions opencv;
  void Check() const;
};

struct StereoMatchStats {
  StereoMethod method = StereoMethod::kSgm;
  int min_disparity = 0;
  int num_disparities = 0;  // as searched (OpenCV: rounded up to 16)
  int num_threads = 1;
  double compute_ms = 0;  // matching only (grey conversion included, image loading not)
  double valid_fraction = 0;
  SgmStats sgm;  // kSgm only
};

class StereoMatcher {
 public:
  explicit StereoMatcher(const StereoMatchOptions& options);  // throws OptionError
  ~StereoMatcher();
  StereoMatcher(StereoMatcher&&) noexcept;
  StereoMatcher& operator=(StereoMatcher&&) noexcept;
  const StereoMatchOptions& options() const { return options_; }
  // A new disparity range for the next pairs, keeping what can be kept (the SGM buffers).
  void SetDisparityRange(int min_disparity, int num_disparities);
  // Throws InputError if the images differ in size.
  BitmapF Compute(const BitmapU8& left, const BitmapU8& right, StereoMatchStats* stats = nullptr);

 private:
  void Init();
  struct Impl;
  StereoMatchOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvr
