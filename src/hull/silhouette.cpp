#include "mvr/hull/silhouette.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"

namespace mvr {

void SilhouetteOptions::Check() const {
  MVR_CHECK_OPTION(threshold >= 0 && threshold <= 1, "threshold", "must be in [0, 1]");
  MVR_CHECK_OPTION(dilate_px >= 0 && dilate_px <= 1000, "dilate_px", "must be in [0, 1000]");
  MVR_CHECK_OPTION(erode_px >= 0 && erode_px <= 1000, "erode_px", "must be in [0, 1000]");
  MVR_CHECK_OPTION(source != SilhouetteSource::kBackground || !background_path.empty(),
                   "background_path", "background subtraction needs a background image or folder");
}

BitmapU8 ThresholdSilhouette(const BitmapU8& image, double threshold, bool object_is_dark) {
  MVR_CHECK(image.channels == 1 || image.channels == 3);
  BitmapU8 mask(image.width, image.height, 1, 0);
  const size_t n = static_cast<size_t>(image.width) * image.height;
  for (size_t i = 0; i < n; ++i) {
    double grey;
    if (image.channels == 1) {
      grey = image.data[i] / 255.0;
    } else {
      const uint8_t* p = image.data.data() + 3 * i;  // RGB
      grey = (0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]) / 255.0;
    }
    const bool object = object_is_dark ? grey < threshold : grey > threshold;
    mask.data[i] = object ? 255 : 0;
  }
  return mask;
}

BitmapU8 BackgroundSilhouette(const BitmapU8& image, const BitmapU8& background, double threshold) {
  MVR_CHECK(image.width == background.width && image.height == background.height &&
            image.channels == background.channels);
  BitmapU8 mask(image.width, image.height, 1, 0);
  const size_t n = static_cast<size_t>(image.width) * image.height;
  const int c = image.channels;
  for (size_t i = 0; i < n; ++i) {
    int diff = 0;
    for (int k = 0; k < c; ++k)
      diff = std::max(diff, std::abs(int(image.data[c * i + k]) - int(background.data[c * i + k])));
    mask.data[i] = diff / 255.0 > threshold ? 255 : 0;
  }
  return mask;
}

void CleanSilhouette(int dilate_px, int erode_px, BitmapU8* mask) {
  MVR_CHECK(mask->channels == 1);
  cv::Mat m(mask->height, mask->width, CV_8U, mask->data.data());
  cv::threshold(m, m, 0, 255, cv::THRESH_BINARY);
  if (dilate_px > 0) {
    const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                                   cv::Size(2 * dilate_px + 1, 2 * dilate_px + 1));
    cv::dilate(m, m, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  if (erode_px > 0) {
    const cv::Mat disc =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * erode_px + 1, 2 * erode_px + 1));
    // Outside the image counts as object so that an object touching the border is not eaten.
    cv::erode(m, m, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  }
}

}  // namespace mvr
