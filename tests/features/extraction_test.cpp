#include "mvr/features/extraction.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "feature_test_images.h"
#include "mvr/core/error.h"
#include "mvr/eval/feature_metrics.h"

namespace mvr {
namespace {

const char* kDetectors[] = {"sift", "harris", "opencv-sift"};

FeatureOptions Options(const std::string& detector) {
  FeatureOptions o;
  o.detector = detector;
  return o;
}

// Share of ratio-test matches between the features of an image and of its warp by H that land
// within tol pixels of H * x1; and their number.
double CorrectShare(const FeatureSet& a, const FeatureSet& b, const Eigen::Matrix3d& H, double tol,
                    int* num_correct, double* mean_angle_error = nullptr,
                    double angle_offset = 0.0) {
  const FeatureMatches m = MatchDescriptorsRatioTest(a.descriptors, b.descriptors, 0.8, true);
  int correct = 0;
  double angle_sum = 0;
  for (const FeatureMatch& match : m) {
    const Keypoint& k1 = a.keypoints[match.idx1];
    const Keypoint& k2 = b.keypoints[match.idx2];
    if ((test::ApplyH(H, k1.x, k1.y) - Eigen::Vector2d(k2.x, k2.y)).norm() <= tol) {
      ++correct;
      double d = std::remainder(k2.orientation - k1.orientation - angle_offset, 2 * M_PI);
      angle_sum += std::abs(d);
    }
  }
  *num_correct = correct;
  if (mean_angle_error != nullptr) *mean_angle_error = correct ? angle_sum / correct : 0.0;
  return m.empty() ? 0.0 : static_cast<double>(correct) / m.size();
}

TEST(Features, BlobsAreFoundAtTheirScale) {
  for (double sigma : {2.0, 4.0, 8.0}) {
    BitmapU8 img(160, 160, 1, 60);
    const double cx = 80.3, cy = 79.6;  // COLMAP convention
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) {
        const double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
        img(x, y) =
            static_cast<uint8_t>(std::round(60 + 150 * std::exp(-d2 / (2 * sigma * sigma))));
      }
    }
    for (const char* det : {"sift", "opencv-sift"}) {
      const FeatureSet f = ExtractFeatures(img, Options(det));
      ASSERT_FALSE(f.keypoints.empty()) << det << " sigma " << sigma;
      const Keypoint* best = &f.keypoints[0];
      for (const Keypoint& k : f.keypoints) {
        if (k.response > best->response) best = &k;
      }
      // cv::SIFT's upsampling (cv::resize) shifts its keypoints by +0.25 px; ours is exact.
      const double tol = std::string(det) == "sift" ? 0.15 : 0.4;
      EXPECT_NEAR(best->x, cx, tol) << det << " sigma " << sigma;
      EXPECT_NEAR(best->y, cy, tol) << det << " sigma " << sigma;
      // A Gaussian blob of sigma s is an extremum of the scale-normalised Laplacian at scale s.
      EXPECT_NEAR(best->scale / sigma, 1.0, 0.15) << det << " sigma " << sigma;
    }
  }
}

// An image above max_image_size is extracted at the reduced size and reported at full size: the
// blob is found where it is in the full image, at its full-size scale, and the reduced size
// limits what is found (a blob too small after scaling is lost as it is in COLMAP).
TEST(Features, ImagesAboveMaxImageSizeAreScaledAndReportedAtFullSize) {
  const int w = 480, h = 320;  // scaled to 240 x 160 at max_image_size 240
  BitmapU8 img(w, h, 1, 60);
  const double cx = 301.7, cy = 140.2, sigma = 12.0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
      img(x, y) = static_cast<uint8_t>(std::round(60 + 150 * std::exp(-d2 / (2 * sigma * sigma))));
    }
  }
  for (int max_size : {0, 240}) {
    FeatureOptions o = Options("sift");
    o.max_image_size = max_size;
    const FeatureSet f = ExtractFeatures(img, o);
    ASSERT_FALSE(f.keypoints.empty()) << max_size;
    const Keypoint* best = &f.keypoints[0];
    for (const Keypoint& k : f.keypoints) {
      if (k.response > best->response) best = &k;
    }
    EXPECT_NEAR(best->x, cx, 0.4) << max_size;
    EXPECT_NEAR(best->y, cy, 0.4) << max_size;
    EXPECT_NEAR(best->scale / sigma, 1.0, 0.15) << max_size;
  }
  // Every keypoint of the scaled run lies inside the full image, and beyond the reduced one.
  FeatureOptions o = Options("sift");
  o.max_image_size = 240;
  float max_x = 0;
  for (const Keypoint& k : ExtractFeatures(img, o).keypoints) {
    EXPECT_GE(k.x, 0.f);
    EXPECT_LE(k.x, static_cast<float>(w));
    max_x = std::max(max_x, k.x);
  }
  EXPECT_GT(max_x, 240.f);
  o.max_image_size = 8;
  EXPECT_THROW(ExtractFeatures(img, o), OptionError);
}

TEST(Features, DescriptorsOfRotatedImageMatch) {
  const BitmapU8 img = test::MakeBlobTexture(320, 320, 3);
  for (double angle_deg : {90.0, 30.0}) {
    const double a = angle_deg * M_PI / 180.0;
    // Rotation about the image centre (160, 160) in COLMAP coordinates.
    Eigen::Matrix3d T = Eigen::Matrix3d::Identity(), R = Eigen::Matrix3d::Identity();
    T(0, 2) = -160;
    T(1, 2) = -160;
    R.topLeftCorner<2, 2>() << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    const Eigen::Matrix3d H = T.inverse() * R * T;
    const BitmapU8 rotated = test::WarpHomography(img, H, 320, 320);
    for (const char* det : kDetectors) {
      const FeatureSet f1 = ExtractFeatures(img, Options(det));
      const FeatureSet f2 = ExtractFeatures(rotated, Options(det));
      int correct = 0;
      double angle_error = 0;
      const double share = CorrectShare(f1, f2, H, 2.0, &correct, &angle_error, a);
      EXPECT_GT(share, 0.8) << det << " " << angle_deg;
      EXPECT_GT(correct, 100) << det << " " << angle_deg;
      // Orientation rotates with the image (y down: +a turns +x towards +y).
      EXPECT_LT(angle_error, 0.1) << det << " " << angle_deg;
    }
  }
}

TEST(Features, DescriptorsOfBrightenedImageMatch) {
  const BitmapU8 img = test::MakeBlobTexture(320, 240, 4);
  BitmapU8 bright = img;
  for (uint8_t& v : bright.data) v = static_cast<uint8_t>(std::min(255.0, 0.8 * v + 40));
  for (const char* det : kDetectors) {
    const FeatureSet f1 = ExtractFeatures(img, Options(det));
    const FeatureSet f2 = ExtractFeatures(bright, Options(det));
    int correct = 0;
    EXPECT_GT(CorrectShare(f1, f2, Eigen::Matrix3d::Identity(), 1.0, &correct), 0.9) << det;
    EXPECT_GT(correct, 0.5 * f1.keypoints.size()) << det;
  }
}

TEST(Features, OurSiftDescriptorsMatchOpenCvs) {
  // Same layout, orientation and pixel conventions: our descriptors match cv::SIFT's of the same
  // image at the same places with the same orientations.
  const BitmapU8 img = test::MakeBlobTexture(320, 240, 5);
  FeatureOptions o = Options("sift");
  o.peak_threshold = 0.04 / 3;
  const FeatureSet ours = ExtractFeatures(img, o);
  o.detector = "opencv-sift";
  const FeatureSet cv = ExtractFeatures(img, o);
  int correct = 0;
  double angle_error = 0;
  EXPECT_GT(CorrectShare(ours, cv, Eigen::Matrix3d::Identity(), 1.0, &correct, &angle_error), 0.9);
  EXPECT_GT(correct, 0.6 * std::min(ours.keypoints.size(), cv.keypoints.size()));
  EXPECT_LT(angle_error, 0.05);
  for (size_t i = 0; i < cv.keypoints.size(); ++i) {
    EXPECT_GE(cv.keypoints[i].orientation, 0.f);
    EXPECT_LT(cv.keypoints[i].orientation, 2 * M_PI);
  }
}

TEST(Features, ScalarAndSimdKernelsAgree) {
  const BitmapU8 img = test::MakeBlobTexture(200, 150, 6);
  for (const char* det : {"sift", "harris"}) {
    FeatureOptions o = Options(det);
    const FeatureSet a = ExtractFeatures(img, o);
    o.use_simd = false;
    const FeatureSet b = ExtractFeatures(img, o);
    ASSERT_GT(a.keypoints.size(), 50u) << det;
    // Float rounding may flip a threshold decision here and there; the sets are nearly equal.
    EXPECT_NEAR(static_cast<double>(a.keypoints.size()), static_cast<double>(b.keypoints.size()),
                0.02 * a.keypoints.size() + 1)
        << det;
    int correct = 0;
    EXPECT_GT(CorrectShare(a, b, Eigen::Matrix3d::Identity(), 0.05, &correct), 0.97) << det;
    // The AVX-512 convolutions do per output what the AVX2 vector loops do (only the AVX2
    // scalar tail of a row may round differently): nearly all features bit-identical.
    o.use_simd = true;
    o.use_avx512 = false;
    const FeatureSet c = ExtractFeatures(img, o);
    EXPECT_NEAR(static_cast<double>(a.keypoints.size()), static_cast<double>(c.keypoints.size()),
                0.01 * a.keypoints.size() + 1)
        << det;
    size_t same = 0;
    for (size_t i = 0; i < std::min(a.keypoints.size(), c.keypoints.size()); ++i) {
      same += a.keypoints[i].x == c.keypoints[i].x && a.keypoints[i].y == c.keypoints[i].y &&
              a.descriptors.row(i) == c.descriptors.row(i);
    }
    EXPECT_GE(same, 0.97 * a.keypoints.size()) << det;
  }
}

TEST(Features, BudgetIsRespectedAndSpread) {
  const BitmapU8 img = test::MakeBlobTexture(400, 300, 7, 3000);
  for (const char* det : kDetectors) {
    FeatureOptions o = Options(det);
    o.max_features = 150;
    const FeatureSet f = ExtractFeatures(img, o);
    EXPECT_LE(f.keypoints.size(), 150u) << det;
    EXPECT_GE(f.keypoints.size(), 140u) << det;
    EXPECT_EQ(static_cast<size_t>(f.descriptors.rows()), f.keypoints.size());
    if (std::string(det) == "opencv-sift") continue;  // cv::SIFT keeps the strongest only
    int quadrant[4] = {0, 0, 0, 0};
    for (const Keypoint& k : f.keypoints) quadrant[(k.x > 200) + 2 * (k.y > 150)]++;
    for (int q : quadrant) EXPECT_GT(q, 20) << det;
  }
}

TEST(Features, AnImageWithTooFewKeypointsIsExtractedAgainAtALowerPeakThreshold) {
  // Low contrast: faint blobs on grey, as a plaster object under soft light.
  BitmapU8 img = test::MakeBlobTexture(320, 240, 11, 600);
  for (uint8_t& v : img.data) v = static_cast<uint8_t>(110 + (v - 128) / 12);
  for (const char* det : {"sift", "opencv-sift"}) {
    FeatureOptions o = Options(det);
    const size_t plain = ExtractFeatures(img, o).keypoints.size();
    FeatureOptions quarter = o;
    quarter.peak_threshold /= 4;
    const size_t at_quarter = ExtractFeatures(img, quarter).keypoints.size();
    ASSERT_GT(at_quarter, plain + 20) << det;  // the image has faint extrema to find
    // Too few keypoints: two halvings at most, then the result of a quarter of the threshold.
    o.min_features = 1000000;
    o.max_peak_threshold_halvings = 2;
    EXPECT_EQ(ExtractFeatures(img, o).keypoints.size(), at_quarter) << det;
    // Enough keypoints at the first try: nothing changes.
    o.min_features = static_cast<int>(plain);
    EXPECT_EQ(ExtractFeatures(img, o).keypoints.size(), plain) << det;
    // One halving is enough when it reaches min_features.
    FeatureOptions half = Options(det);
    half.peak_threshold /= 2;
    const size_t at_half = ExtractFeatures(img, half).keypoints.size();
    o.min_features = static_cast<int>(std::min(at_half, plain + 1));
    EXPECT_EQ(ExtractFeatures(img, o).keypoints.size(), at_half) << det;
  }
  FeatureOptions bad = Options("sift");
  bad.max_peak_threshold_halvings = -1;
  EXPECT_THROW(ExtractFeatures(img, bad), OptionError);
}

// Exactly equal keypoints (same order) and descriptors.
void ExpectSameFeatures(const FeatureSet& a, const FeatureSet& b, const std::string& what) {
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size()) << what;
  for (size_t i = 0; i < a.keypoints.size(); ++i) {
    const Keypoint &p = a.keypoints[i], &q = b.keypoints[i];
    ASSERT_TRUE(p.x == q.x && p.y == q.y && p.scale == q.scale && p.orientation == q.orientation &&
                p.response == q.response)
        << what << ": keypoint " << i << " of " << a.keypoints.size();
  }
  ASSERT_EQ(a.descriptors.rows(), b.descriptors.rows()) << what;
  ASSERT_EQ(a.descriptors.cols(), b.descriptors.cols()) << what;
  EXPECT_TRUE(a.descriptors == b.descriptors) << what;
}

// Our sift derives every lower threshold's keypoints from one scale space; the reference is the
// retry as ExtractFeatures did it before: extract again at half the threshold (a full
// extraction, min_features 0) while there are fewer than min_features keypoints.
TEST(Features, SiftRetryFromOneScaleSpaceEqualsExtractingAgain) {
  BitmapU8 faint = test::MakeBlobTexture(320, 240, 11, 600);
  for (uint8_t& v : faint.data) v = static_cast<uint8_t>(110 + (v - 128) / 12);
  const BitmapU8 textured = test::MakeBlobTexture(320, 240, 5);
  struct Case {
    std::string name;
    const BitmapU8* image;
    FeatureOptions options;
  };
  std::vector<Case> cases;
  auto add = [&](const std::string& name, const BitmapU8& image, auto change) {
    FeatureOptions o = Options("sift");
    change(o);
    cases.push_back({name, &image, o});
  };
  add("faint", faint, [](FeatureOptions&) {});
  add("faint, budget 450", faint, [](FeatureOptions& o) { o.max_features = 450; });
  add("faint, budget 150", faint, [](FeatureOptions& o) { o.max_features = 150; });
  add("faint, upright", faint, [](FeatureOptions& o) { o.upright = true; });
  add("faint, 4 orientations, 2 threads", faint, [](FeatureOptions& o) {
    o.max_orientations = 4;
    o.num_threads = 2;
  });
  add("faint, first octave 0, scalar", faint, [](FeatureOptions& o) {
    o.first_octave = 0;
    o.use_simd = false;
  });
  add("faint, scaled to 200", faint, [](FeatureOptions& o) { o.max_image_size = 200; });
  add("faint, 1 halving", faint, [](FeatureOptions& o) { o.max_peak_threshold_halvings = 1; });
  add("textured", textured, [](FeatureOptions&) {});
  const BitmapU8 flat(64, 48, 1, 128);
  add("flat", flat, [](FeatureOptions&) {});

  int num_halved = 0, num_exhausted = 0, num_capped = 0;
  for (const Case& c : cases) {
    const int halvings = c.options.max_peak_threshold_halvings;
    // The full extraction at each threshold the old loop could reach.
    std::vector<FeatureSet> at;
    FeatureOptions plain = c.options;
    for (int k = 0; k <= halvings; ++k) {
      at.push_back(ExtractFeatures(*c.image, plain));
      plain.peak_threshold *= 0.5;
    }
    std::vector<int> mins = {1, 1000000};
    for (const FeatureSet& f : at) {
      const int n = static_cast<int>(f.keypoints.size());
      for (int m : {n - 1, n, n + 1}) {
        if (m > 0) mins.push_back(m);
      }
    }
    for (int m : mins) {
      int k = 0;  // the old loop
      while (k < halvings && static_cast<int>(at[k].keypoints.size()) < m) ++k;
      FeatureOptions o = c.options;
      o.min_features = m;
      const FeatureSet f = ExtractFeatures(*c.image, o);
      ExpectSameFeatures(f, at[k], c.name + ", min_features " + std::to_string(m));
      num_halved += k > 0;
      num_exhausted += k == halvings && static_cast<int>(at[k].keypoints.size()) < m;
      num_capped += k > 0 && static_cast<int>(at[k].keypoints.size()) == o.max_features;
    }
  }
  // The cases cover one and more halvings, exhausting them, and a budget that binds.
  EXPECT_GT(num_halved, 10);
  EXPECT_GT(num_exhausted, 5);
  EXPECT_GT(num_capped, 2);
}

TEST(Features, UniformImageGivesNoFeatures) {
  for (const char* det : kDetectors) {
    for (uint8_t v : {0, 128, 255}) {
      const FeatureSet f = ExtractFeatures(BitmapU8(200, 100, 1, v), Options(det));
      EXPECT_TRUE(f.keypoints.empty()) << det;
      EXPECT_EQ(f.descriptors.rows(), 0);
      EXPECT_EQ(f.image_width, 200);
    }
  }
}

TEST(Features, ImagesSmallerThanADescriptorWindowWork) {
  for (const char* det : kDetectors) {
    for (int size : {0, 1, 3, 8, 17, 30}) {
      BitmapU8 img = size > 0 ? test::MakeBlobTexture(size, size, 8, 20) : BitmapU8(0, 0, 1);
      FeatureSet f;
      ASSERT_NO_THROW(f = ExtractFeatures(img, Options(det))) << det << " " << size;
      EXPECT_EQ(static_cast<size_t>(f.descriptors.rows()), f.keypoints.size());
      for (const Keypoint& k : f.keypoints) {
        EXPECT_GE(k.x, 0.f);
        EXPECT_LE(k.x, size);
      }
    }
  }
}

TEST(Features, BadOptionsAndImagesAreRejected) {
  FeatureOptions o;
  o.detector = "surf";
  EXPECT_THROW(ExtractFeatures(BitmapU8(10, 10, 1), o), OptionError);
  o = FeatureOptions();
  o.octave_resolution = 0;
  EXPECT_THROW(o.Check(), OptionError);
  EXPECT_THROW(ExtractFeatures(BitmapU8(10, 10, 3), FeatureOptions()), InputError);
}

TEST(Features, RootSiftDescriptorsHaveUnitNorm) {
  const BitmapU8 img = test::MakeBlobTexture(200, 150, 9);
  FeatureOptions o;
  o.root_sift = true;
  const FeatureSet f = ExtractFeatures(img, o);
  ASSERT_GT(f.keypoints.size(), 10u);
  for (Eigen::Index i = 0; i < f.descriptors.rows(); ++i) {
    const double n = f.descriptors.row(i).cast<double>().norm() / 512.0;
    EXPECT_NEAR(n, 1.0, 0.05);
  }
}

}  // namespace
}  // namespace mvr
