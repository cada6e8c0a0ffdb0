#include "mvr/features/batch.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {

BitmapU8 DrawKeypoints(const BitmapU8& image, const std::vector<Keypoint>& keypoints, int max_drawn,
                       uint64_t seed) {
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
  // Sizes a pixel per thousand pixels of the image, so that the marks survive its downscaling to a
  // page's width.
  const double unit = std::max(1.0, std::max(image.width, image.height) / 1000.0);
  const int thickness = static_cast<int>(std::lround(unit));
  for (const int i : SortedSample(static_cast<int>(keypoints.size()), max_drawn, seed)) {
    const Keypoint& k = keypoints[i];
    // COLMAP convention -> OpenCV pixel centres: subtract 0.5.
    const double cx = k.x - 0.5, cy = k.y - 0.5;
    const double r = std::clamp(2.0 * k.scale, 2.0 * unit, 8.0 * unit);
    const cv::Point c(cvRound(cx * 16), cvRound(cy * 16));
    const cv::Point e(cvRound((cx + r * std::cos(k.orientation)) * 16),
                      cvRound((cy + r * std::sin(k.orientation)) * 16));
    const cv::Scalar colour(255, 220, 0);
    cv::circle(dst, c, cvRound(r * 16), colour, thickness, cv::LINE_AA, kShift);
    cv::line(dst, c, e, cv::Scalar(255, 40, 40), thickness, cv::LINE_AA, kShift);
  }
  return out;
}

}  // namespace mvr
