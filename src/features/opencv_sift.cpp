// The reference backend: cv::SIFT of OpenCV 4.6, converted to our conventions.
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "features/backends.h"
#include "features/sift_descriptor.h"

namespace mvr::features_internal {

FeatureSet ExtractOpenCvSift(const BitmapU8& gray, const FeatureOptions& opt) {
  FeatureSet result;
  result.detector = "opencv-sift";
  result.image_width = gray.width;
  result.image_height = gray.height;
  result.descriptors.resize(0, 128);
  if (gray.width < 4 || gray.height < 4) return result;
  // OpenCV 4.6 always upsamples the first octave and picks the number of octaves itself;
  // nfeatures keeps the strongest by |DoG| (no spread). contrastThreshold = peak * layers.
  cv::Ptr<cv::SIFT> sift =
      cv::SIFT::create(opt.max_features > 0 ? opt.max_features : 0, opt.octave_resolution,
                       opt.peak_threshold * opt.octave_resolution, opt.edge_threshold, opt.sigma);
  const cv::Mat image(gray.height, gray.width, CV_8UC1, const_cast<uint8_t*>(gray.data.data()));
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  sift->detectAndCompute(image, cv::noArray(), kps, desc);
  const int n = static_cast<int>(kps.size());
  result.keypoints.resize(n);
  result.descriptors.resize(n, 128);
  constexpr double kTwoPi = 6.283185307179586;
  for (int i = 0; i < n; ++i) {
    Keypoint& kp = result.keypoints[i];
    kp.x = kps[i].pt.x + 0.5f;
    kp.y = kps[i].pt.y + 0.5f;
    kp.scale = 0.5f * kps[i].size;
    double a = (opt.upright ? 0.0 : kps[i].angle) * kTwoPi / 360.0;
    a = std::fmod(a, kTwoPi);
    if (a < 0) a += kTwoPi;
    kp.orientation = static_cast<float>(a);
    kp.response = kps[i].response;
    const float* d = desc.ptr<float>(i);
    if (opt.root_sift) {
      FinalizeDescriptor(d, true, result.descriptors.data() + static_cast<size_t>(i) * 128);
    } else {
      for (int j = 0; j < 128; ++j) {
        result.descriptors(i, j) = static_cast<uint8_t>(std::min(255.f, std::round(d[j])));
      }
    }
  }
  ApplyBudget(opt.max_features, &result);
  return result;
}

}  // namespace mvr::features_internal
