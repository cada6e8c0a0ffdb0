#include "mvr/eval/stereo_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/io/pfm.h"
#include "test_support.h"

namespace mvr {
namespace {

// A row: background at disparity 2, a foreground step at disparity 6 from x = 10 on. The right
// pixels 8..13 of the background's left pixels 10..15 are hidden, so the background left pixels
// whose match lands under the foreground are occluded.
BitmapF StepTruth() {
  BitmapF gt(30, 1, 1, 2.0f);
  for (int x = 10; x < 20; ++x) gt(x, 0) = 6.0f;
  return gt;
}

TEST(StereoMetrics, OcclusionFromTheTrueDisparity) {
  const BitmapF gt = StepTruth();
  const BitmapU8 occ = ComputeOcclusionMask(gt);
  // Foreground left pixels 10..19 land on right pixels 4..13; background pixels x land on x - 2:
  // those with x - 2 in [4, 13], i.e. x in [6, 15], are hidden - except the foreground itself.
  for (int x = 0; x < 30; ++x) {
    const bool hidden_background = x >= 6 && x < 10;
    const bool outside = x < 2;  // x + 0.5 - 2 < 0
    EXPECT_EQ(occ(x, 0) != 0, hidden_background || outside) << x;
  }
  OcclusionOptions o;
  o.outside_is_occluded = false;
  EXPECT_EQ(ComputeOcclusionMask(gt, o)(0, 0), 0);
}

TEST(StereoMetrics, BadPixelsCountMissingValuesAsWrong) {
  BitmapF gt(10, 1, 1, 5.0f);
  gt(9, 0) = std::nanf("");  // no truth: not scored
  BitmapF est(10, 1, 1, 5.0f);
  est(0, 0) = 6.5f;           // off by 1.5: bad-1, not bad-2
  est(1, 0) = 2.0f;           // off by 3: bad-1 and bad-2
  est(2, 0) = std::nanf("");  // missing: bad-1 and bad-2
  est(3, 0) = 5.5f;           // off by 0.5
  OcclusionOptions o;
  o.outside_is_occluded = false;
  DisparityEvaluationOptions eo;
  eo.occlusion = o;
  const DisparityMetrics m = EvaluateDisparity(est, gt, eo);
  EXPECT_EQ(m.num_pixels, 9u);
  EXPECT_EQ(m.num_valid, 8u);
  EXPECT_DOUBLE_EQ(m.bad1, 3.0 / 9);
  EXPECT_DOUBLE_EQ(m.bad2, 2.0 / 9);
  EXPECT_DOUBLE_EQ(m.coverage, 8.0 / 9);
  EXPECT_NEAR(m.epe, (1.5 + 3 + 0.5) / 8, 1e-6);
  EXPECT_DOUBLE_EQ(m.epe_median, 0.0);
}

TEST(StereoMetrics, OccludedPixelsAreNotScored) {
  const BitmapF gt = StepTruth();
  BitmapF est = gt;
  for (int x = 6; x < 10; ++x) est(x, 0) = std::nanf("");  // the occluded ones: no penalty
  const DisparityMetrics m = EvaluateDisparity(est, gt);
  EXPECT_EQ(m.bad2, 0.0);
  EXPECT_EQ(m.coverage, 1.0);
  EXPECT_GT(m.bad2_all, 0.0);  // but counted over all pixels
}

TEST(StereoMetrics, SizeMismatchIsAnInputError) {
  EXPECT_THROW(EvaluateDisparity(BitmapF(4, 4, 1), BitmapF(5, 4, 1)), InputError);
}

TEST(StereoMetrics, TruthWithoutAFiniteDisparityIsRefusedByName) {
  test::TempDir dir;
  BitmapF gt(8, 4, 1, std::numeric_limits<float>::quiet_NaN());
  gt(3, 1) = std::numeric_limits<float>::infinity();
  WritePfm(dir.File("nan.pfm"), gt);
  try {
    ReadTrueDisparity(dir.File("nan.pfm"));
    ADD_FAILURE() << "an all-NaN truth was accepted (it scores every estimate bad-2 0 %)";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nan.pfm"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no finite disparity"), std::string::npos) << e.what();
  }
  // One finite pixel is a truth to score against.
  gt(5, 2) = 3.0f;
  WritePfm(dir.File("one.pfm"), gt);
  EXPECT_EQ(ReadTrueDisparity(dir.File("one.pfm"))(5, 2), 3.0f);
}

}  // namespace
}  // namespace mvr
