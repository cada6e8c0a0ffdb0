#include "mvr/stereo/stereo_matcher.h"

#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"

namespace mvr {

const char* StereoMethodName(StereoMethod method) {
  switch (method) {
    case StereoMethod::kSgm:
      return "sgm";
    case StereoMethod::kOpenCvSgbm3Way:
      return "opencv-sgbm";
    case StereoMethod::kOpenCvSgbm:
      return "opencv-sgbm-5dir";
    case StereoMethod::kOpenCvSgbmHH:
      return "opencv-sgbm-hh";
    case StereoMethod::kOpenCvBm:
      return "opencv-bm";
  }
  return "unknown";
}

bool StereoMethodFromName(const std::string& name, StereoMethod* method) {
  for (StereoMethod m :
       {StereoMethod::kSgm, StereoMethod::kOpenCvSgbm3Way, StereoMethod::kOpenCvSgbm,
        StereoMethod::kOpenCvSgbmHH, StereoMethod::kOpenCvBm}) {
    if (name == StereoMethodName(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

void OpenCvStereoOptions::Check() const {
  MVR_CHECK_OPTION(sgbm_block_size >= 1 && sgbm_block_size <= 11 && sgbm_block_size % 2 == 1,
                   "sgbm_block_size", "must be odd, in [1, 11]");
  MVR_CHECK_OPTION(bm_block_size >= 5 && bm_block_size <= 255 && bm_block_size % 2 == 1,
                   "bm_block_size", "must be odd, in [5, 255]");
  MVR_CHECK_OPTION(sgbm_p1 >= 0 && sgbm_p2 >= 0 && (sgbm_p2 == 0 || sgbm_p2 > sgbm_p1), "sgbm_p2",
                   "must be 0 (default) or > sgbm_p1");
  MVR_CHECK_OPTION(bm_pre_filter_cap >= 1 && bm_pre_filter_cap <= 63, "bm_pre_filter_cap",
                   "must be in [1, 63]");
  MVR_CHECK_OPTION(speckle_window_size >= 0, "speckle_window_size", "must be >= 0");
  MVR_CHECK_OPTION(speckle_range >= 0, "speckle_range", "must be >= 0");
}

void StereoMatchOptions::Check() const {
  MVR_CHECK_OPTION(num_disparities >= 1 && num_disparities <= 4096, "num_disparities",
                   "must be in [1, 4096], got " + std::to_string(num_disparities));
  SgmOptions s = sgm;
  s.min_disparity = min_disparity;
  s.num_disparities = num_disparities;
  s.Check();
  opencv.Check();
}

struct StereoMatcher::Impl {
  std::unique_ptr<SgmMatcher> sgm;
  cv::Ptr<cv::StereoMatcher> cv_matcher;
  int cv_num_disparities = 0;
};

StereoMatcher::StereoMatcher(const StereoMatchOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  Init();
}

void StereoMatcher::SetDisparityRange(int min_disparity, int num_disparities) {
  StereoMatchOptions o = options_;
  o.min_disparity = min_disparity;
  o.num_disparities = num_disparities;
  o.Check();
  options_ = o;
  if (impl_->sgm) {
    options_.sgm.min_disparity = min_disparity;
    options_.sgm.num_disparities = num_disparities;
    impl_->sgm->SetDisparityRange(min_disparity, num_disparities);
  } else {
    Init();
  }
}

void StereoMatcher::Init() {
  options_.Check();
  options_.sgm.min_disparity = options_.min_disparity;
  options_.sgm.num_disparities = options_.num_disparities;
  options_.sgm.num_threads = options_.num_threads;
  const OpenCvStereoOptions& o = options_.opencv;
  const int num16 = (options_.num_disparities + 15) / 16 * 16;
  impl_->cv_num_disparities = num16;
  const int bs = o.sgbm_block_size;
  const int p1 = o.sgbm_p1 > 0 ? o.sgbm_p1 : 8 * bs * bs;
  const int p2 = o.sgbm_p2 > 0 ? o.sgbm_p2 : 32 * bs * bs;
  switch (options_.method) {
    case StereoMethod::kSgm:
      impl_->sgm = std::make_unique<SgmMatcher>(options_.sgm);
      break;
    case StereoMethod::kOpenCvSgbm3Way:
    case StereoMethod::kOpenCvSgbm:
    case StereoMethod::kOpenCvSgbmHH: {
      const int mode = options_.method == StereoMethod::kOpenCvSgbm3Way
                           ? cv::StereoSGBM::MODE_SGBM_3WAY
                       : options_.method == StereoMethod::kOpenCvSgbm ? cv::StereoSGBM::MODE_SGBM
                                                                      : cv::StereoSGBM::MODE_HH;
      impl_->cv_matcher = cv::StereoSGBM::create(
          options_.min_disparity, num16, bs, p1, std::max(p2, p1 + 1), o.disp12_max_diff,
          o.sgbm_pre_filter_cap, o.sgbm_uniqueness_ratio, o.speckle_window_size,
          static_cast<int>(std::lround(o.speckle_range)), mode);
      break;
    }
    case StereoMethod::kOpenCvBm: {
      cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(num16, o.bm_block_size);
      bm->setMinDisparity(options_.min_disparity);
      bm->setPreFilterCap(o.bm_pre_filter_cap);
      bm->setTextureThreshold(o.bm_texture_threshold);
      bm->setUniquenessRatio(o.bm_uniqueness_ratio);
      bm->setSpeckleWindowSize(o.speckle_window_size);
      bm->setSpeckleRange(static_cast<int>(std::lround(16 * o.speckle_range)));
      bm->setDisp12MaxDiff(o.disp12_max_diff);
      impl_->cv_matcher = bm;
      break;
    }
  }
}

StereoMatcher::~StereoMatcher() = default;
StereoMatcher::StereoMatcher(StereoMatcher&&) noexcept = default;
StereoMatcher& StereoMatcher::operator=(StereoMatcher&&) noexcept = default;

BitmapF StereoMatcher::Compute(const BitmapU8& left, const BitmapU8& right,
                               StereoMatchStats* stats_out) {
  if (left.width != right.width || left.height != right.height) {
    throw InputError("", 0, "right image",
                     "size " + std::to_string(right.width) + "x" + std::to_string(right.height) +
                         " differs from the left image's " + std::to_string(left.width) + "x" +
                         std::to_string(left.height));
  }
  StereoMatchStats stats;
  stats.method = options_.method;
  stats.min_disparity = options_.min_disparity;
  stats.num_threads = ResolveNumThreads(options_.num_threads);
  BitmapF disparity;
  Timer timer;
  if (options_.method == StereoMethod::kSgm) {
    disparity = impl_->sgm->Compute(left, right, &stats.sgm);
    stats.min_disparity = stats.sgm.min_disparity;
    stats.num_disparities = stats.sgm.num_disparities;
  } else {
    stats.num_disparities = impl_->cv_num_disparities;
    const BitmapU8 gl = ToGrey(left), gr = ToGrey(right);
    const cv::Mat l(gl.height, gl.width, CV_8U, const_cast<uint8_t*>(gl.data.data()));
    const cv::Mat r(gr.height, gr.width, CV_8U, const_cast<uint8_t*>(gr.data.data()));
    const int previous_threads = cv::getNumThreads();
    cv::setNumThreads(stats.num_threads);
    cv::Mat d16;
    try {
      impl_->cv_matcher->compute(l, r, d16);
    } catch (const cv::Exception& e) {
      cv::setNumThreads(previous_threads);
      throw InputError("", 0, "images", std::string("OpenCV stereo matcher failed: ") + e.what());
    }
    cv::setNumThreads(previous_threads);
    MVR_CHECK(d16.type() == CV_16S);
    disparity = BitmapF(gl.width, gl.height, 1);
    const int invalid = (options_.min_disparity - 1) * 16;
    for (int y = 0; y < d16.rows; ++y) {
      const int16_t* in = d16.ptr<int16_t>(y);
      float* out = disparity.Row(y);
      for (int x = 0; x < d16.cols; ++x) {
        out[x] = in[x] <= invalid ? std::numeric_limits<float>::quiet_NaN() : in[x] / 16.0f;
      }
    }
  }
  stats.compute_ms = timer.ElapsedMs();
  size_t valid = 0;
  for (float v : disparity.data) valid += std::isfinite(v) ? 1 : 0;
  stats.valid_fraction =
      disparity.data.empty() ? 0.0 : static_cast<double>(valid) / disparity.data.size();
  if (stats_out) *stats_out = stats;
  return disparity;
}

}  // namespace mvr
