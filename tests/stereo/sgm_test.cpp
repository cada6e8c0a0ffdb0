#include "mvr/stereo/sgm.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/stereo/synthetic_pair.h"

namespace mvr {
namespace {

SyntheticStereoPair Plane(int w, int h, double d0, double dx = 0, double dy = 0, double noise = 0) {
  SyntheticStereoOptions o;
  o.width = w;
  o.height = h;
  SyntheticLayer l;
  l.d0 = d0;
  l.dx = dx;
  l.dy = dy;
  o.layers.push_back(l);
  o.noise_sigma = noise;
  return MakeSyntheticStereoPair(o);
}

struct ErrorStats {
  size_t n = 0, valid = 0;
  double mean_abs = 0, p95 = 0, max_abs = 0;
};

// Errors over pixels whose match lies inside the right image with a margin of `border` pixels.
ErrorStats Errors(const BitmapF& est, const BitmapF& gt, int border) {
  ErrorStats s;
  std::vector<double> e;
  for (int y = border; y < gt.height - border; ++y) {
    for (int x = border; x < gt.width - border; ++x) {
      if (x - gt(x, y) < border) continue;
      ++s.n;
      if (!std::isfinite(est(x, y))) continue;
      ++s.valid;
      e.push_back(std::abs(est(x, y) - gt(x, y)));
    }
  }
  if (e.empty()) return s;
  for (double v : e) s.mean_abs += v;
  s.mean_abs /= e.size();
  std::sort(e.begin(), e.end());
  s.p95 = e[e.size() * 95 / 100];
  s.max_abs = e.back();
  return s;
}

TEST(Sgm, FrontoParallelIntegerDisparityIsExact) {
  const SyntheticStereoPair p = Plane(160, 120, 17);
  for (int paths : {8, 4}) {
    SgmOptions o;
    o.num_disparities = 48;
    o.num_paths = paths;
    o.subpixel = SubpixelFit::kNone;
    const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
    const ErrorStats s = Errors(d, p.disparity, 4);
    EXPECT_GT(s.valid, 0.97 * s.n) << paths;
    EXPECT_EQ(s.max_abs, 0.0) << paths;
  }
}

// Sub-pixel shifts: the fit must beat rounding clearly (SGM's P1 pulls a fit towards integers;
// the correction removes most of that).
TEST(Sgm, FrontoParallelSubpixelDisparity) {
  for (SubpixelFit fit : {SubpixelFit::kParabola, SubpixelFit::kEquiangular}) {
    for (double d0 : {12.5, 20.25, 31.8}) {
      const SyntheticStereoPair p = Plane(160, 120, d0);
      SgmOptions o;
      o.num_disparities = 48;
      o.subpixel = fit;
      const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
      const ErrorStats s = Errors(d, p.disparity, 4);
      const double rounding = std::abs(d0 - std::round(d0));
      EXPECT_GT(s.valid, 0.95 * s.n) << d0;
      EXPECT_LT(s.mean_abs, 0.15) << d0;
      EXPECT_LT(s.mean_abs, 0.6 * rounding) << d0;
      EXPECT_LT(s.p95, 0.3) << d0;
    }
  }
}

TEST(Sgm, SlantedPlaneToSubpixelAccuracy) {
  const SyntheticStereoPair p = Plane(200, 150, 8, 0.06, 0.04, 1.0);
  SgmOptions o;
  o.num_disparities = 48;
  const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
  const ErrorStats s = Errors(d, p.disparity, 4);
  EXPECT_GT(s.valid, 0.9 * s.n);
  EXPECT_LT(s.mean_abs, 0.2);
  EXPECT_LT(s.p95, 0.5);
}

TEST(Sgm, TexturelessRegionIsInvalidNotGarbage) {
  SyntheticStereoOptions so;
  so.width = 160;
  so.height = 120;
  SyntheticLayer bg;
  bg.d0 = 12;
  so.layers.push_back(bg);
  SyntheticLayer flat;  // a textureless patch on a nearer plane
  flat.d0 = 20;
  flat.x0 = 60;
  flat.x1 = 120;
  flat.y0 = 30;
  flat.y1 = 90;
  flat.textured = false;
  flat.grey = 128;
  so.layers.push_back(flat);
  const SyntheticStereoPair p = MakeSyntheticStereoPair(so);
  SgmOptions o;
  o.num_disparities = 32;
  const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
  size_t inside = 0, inside_invalid = 0, outside = 0, outside_good = 0;
  for (int y = 0; y < so.height; ++y) {
    for (int x = 0; x < so.width; ++x) {
      const bool core = x >= 60 + 5 && x < 120 - 5 && y >= 30 + 4 && y < 90 - 4;
      const bool far = x < 60 - 24 || x >= 120 + 6 || y < 30 - 6 || y >= 90 + 6;
      if (core) {
        ++inside;
        inside_invalid += std::isfinite(d(x, y)) ? 0 : 1;
      } else if (far && x >= 16) {
        ++outside;
        outside_good += std::abs(d(x, y) - p.disparity(x, y)) < 0.5 ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(inside_invalid, inside);
  EXPECT_GT(outside_good, 0.95 * outside);
}

TEST(Sgm, DifferentSizesAreAnInputError) {
  const SyntheticStereoPair a = Plane(64, 48, 5);
  const SyntheticStereoPair b = Plane(60, 48, 5);
  EXPECT_THROW(ComputeSgmDisparity(a.left, b.right, SgmOptions{}), InputError);
}

TEST(Sgm, BadOptionsAreOptionErrors) {
  const SyntheticStereoPair a = Plane(64, 48, 5);
  SgmOptions o;
  o.num_paths = 5;
  EXPECT_THROW(ComputeSgmDisparity(a.left, a.right, o), OptionError);
  o = SgmOptions{};
  o.p2 = o.p1;
  EXPECT_THROW(ComputeSgmDisparity(a.left, a.right, o), OptionError);
}

TEST(Sgm, DisparityRangeLargerThanTheImage) {
  const SyntheticStereoPair p = Plane(40, 30, 6);
  for (int range : {64, 300}) {
    SgmOptions o;
    o.num_disparities = range;
    SgmStats stats;
    const BitmapF d = ComputeSgmDisparity(p.left, p.right, o, &stats);
    EXPECT_LE(stats.num_disparities, 40);
    size_t good = 0, valid = 0;
    for (int y = 0; y < 30; ++y) {
      for (int x = 0; x < 40; ++x) {
        if (!std::isfinite(d(x, y))) continue;
        ++valid;
        EXPECT_LE(d(x, y), x + 0.5f);  // the match lies inside the right image
        good += std::abs(d(x, y) - 6) < 0.5 ? 1 : 0;
      }
    }
    EXPECT_GT(valid, 0.5 * 30 * 30) << range;
    EXPECT_GT(good, 0.95 * valid) << range;
  }
  // A range entirely outside the image gives an all-invalid map, not a crash.
  SgmOptions o;
  o.min_disparity = 50;
  o.num_disparities = 16;
  const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
  EXPECT_EQ(d.width, 40);
  for (float v : d.data) EXPECT_FALSE(std::isfinite(v));
}

TEST(Sgm, NegativeMinimumDisparity) {
  const SyntheticStereoPair p = Plane(120, 80, -6.5);
  SgmOptions o;
  o.min_disparity = -16;
  o.num_disparities = 32;
  const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
  size_t n = 0, good = 0;
  for (int y = 4; y < 76; ++y) {
    for (int x = 4; x < 108; ++x) {
      ++n;
      good += std::abs(d(x, y) + 6.5f) < 0.25 ? 1 : 0;
    }
  }
  EXPECT_GT(good, 0.95 * n);
}

// A range far below zero and narrower than its offset (the right image's reversed rows are padded
// by -min_disparity, which here exceeds the disparity count): every kernel stays inside its
// buffers (the sanitizer build checks) and finds the plane.
TEST(Sgm, RangeFarBelowZeroAndNarrowerThanItsOffset) {
  const SyntheticStereoPair p = Plane(120, 80, -40.5);
  for (bool simd : {false, true}) {
    SgmOptions o;
    o.min_disparity = -48;
    o.num_disparities = 16;
    o.use_simd = simd;
    const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
    size_t n = 0, good = 0;
    for (int y = 4; y < 76; ++y) {
      for (int x = 4; x < 72; ++x) {
        ++n;
        good += std::abs(d(x, y) + 40.5f) < 0.25 ? 1 : 0;
      }
    }
    EXPECT_GT(good, 0.9 * n) << (simd ? "simd" : "scalar");
  }
}

TEST(Sgm, OcclusionsAreCaughtByTheLeftRightCheckAndFilled) {
  SyntheticStereoOptions so;
  so.width = 200;
  so.height = 100;
  SyntheticLayer bg;
  bg.d0 = 8;
  so.layers.push_back(bg);
  SyntheticLayer box;
  box.d0 = 30;
  box.x0 = 90;
  box.x1 = 150;
  box.y0 = 20;
  box.y1 = 80;
  box.texture_seed = 9;
  so.layers.push_back(box);
  const SyntheticStereoPair p = MakeSyntheticStereoPair(so);
  SgmOptions o;
  o.num_disparities = 48;
  const BitmapF d = ComputeSgmDisparity(p.left, p.right, o);
  // Left of the box, background pixels x in [90 - 22 + 2, 90 - 2) are hidden in the right view.
  size_t occluded = 0, occluded_invalid = 0;
  for (int y = 25; y < 75; ++y) {
    for (int x = 70; x < 88; ++x) {
      ++occluded;
      occluded_invalid += std::isfinite(d(x, y)) ? 0 : 1;
    }
  }
  EXPECT_GT(occluded_invalid, 0.8 * occluded);
  o.fill_holes = true;
  const BitmapF f = ComputeSgmDisparity(p.left, p.right, o);
  size_t filled_background = 0;
  for (int y = 25; y < 75; ++y) {
    for (int x = 70; x < 88; ++x) filled_background += std::abs(f(x, y) - 8) < 2 ? 1 : 0;
  }
  EXPECT_GT(filled_background, 0.9 * occluded);
}

bool SameMaps(const BitmapF& a, const BitmapF& b, std::string* why) {
  for (size_t i = 0; i < a.data.size(); ++i) {
    const float u = a.data[i], v = b.data[i];
    const bool same = (std::isnan(u) && std::isnan(v)) || u == v;
    if (!same) {
      *why = "pixel " + std::to_string(i % a.width) + "," + std::to_string(i / a.width) + ": " +
             std::to_string(u) + " vs " + std::to_string(v);
      return false;
    }
  }
  return true;
}

TEST(Sgm, SimdScalarAndThreadCountsGiveIdenticalResults) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "no AVX2 on this CPU";
  SyntheticStereoOptions so = ClutteredStereoScene(157, 93, 40, 3);
  so.noise_sigma = 3;
  const SyntheticStereoPair p = MakeSyntheticStereoPair(so);
  for (StereoCost cost :
       {StereoCost::kCensus9x7, StereoCost::kCensus5x5, StereoCost::kCensus9x7Sparse,
        StereoCost::kAdGradient, StereoCost::kCensusAdGradient}) {
    for (int paths : {8, 4}) {
      for (int min_d : {0, -5}) {
        SgmOptions o;
        o.cost = cost;
        o.num_paths = paths;
        o.min_disparity = min_d;
        o.num_disparities = 37;
        o.uniqueness_ratio = min_d != 0 ? 10 : 0;  // with and without the uniqueness check
        o.speckle_window_size = 0;
        o.median_filter = false;
        o.num_threads = 1;
        o.use_simd = false;
        const BitmapF scalar = ComputeSgmDisparity(p.left, p.right, o);
        o.use_simd = true;
        o.use_avx512 = false;
        const BitmapF avx2 = ComputeSgmDisparity(p.left, p.right, o);
        o.use_avx512 = true;  // where the CPU has it
        const BitmapF simd = ComputeSgmDisparity(p.left, p.right, o);
        o.num_threads = 2;
        o.store_cost_volume = min_d != 0;  // both ways of getting the second sweep's costs
        const BitmapF simd2 = ComputeSgmDisparity(p.left, p.right, o);
        std::string why;
        EXPECT_TRUE(SameMaps(scalar, avx2, &why))
            << StereoCostName(cost) << " " << paths << " " << min_d << ": " << why;
        EXPECT_TRUE(SameMaps(scalar, simd, &why))
            << StereoCostName(cost) << " " << paths << " " << min_d << " avx512: " << why;
        EXPECT_TRUE(SameMaps(simd, simd2, &why))
            << StereoCostName(cost) << " " << paths << ": " << why;
        size_t valid = 0;
        for (float v : simd.data) valid += std::isfinite(v);
        EXPECT_GT(valid, simd.data.size() / 2);
      }
    }
  }
}

// The SIMD kernels run the 4 paths in uint8, relying on a path cost never exceeding the largest
// matching cost + P2 <= 255: at the largest P2 the options allow (no lowering across edges, so
// every jump costs it in full) and on a noisy pair, where path costs reach that bound, every
// kernel path still gives the scalar result, with whole blocks of 32 disparities (64) and a last
// block of 16 (80).
TEST(Sgm, FourPathsAtTheLargestP2GiveIdenticalResultsOnEveryKernelPath) {
  if (!CpuHasAvx2()) GTEST_SKIP() << "no AVX2 on this CPU";
  SyntheticStereoOptions so = ClutteredStereoScene(190, 70, 60, 5);
  so.noise_sigma = 12;
  const SyntheticStereoPair p = MakeSyntheticStereoPair(so);
  for (StereoCost cost :
       {StereoCost::kCensus9x7Sparse, StereoCost::kCensus5x5, StereoCost::kCensusAdGradient}) {
    for (int num_d : {64, 80}) {
      SgmOptions o;
      o.cost = cost;
      o.num_paths = 4;
      o.num_disparities = num_d;
      o.p1 = 20;
      o.p2 = 255 - (cost == StereoCost::kCensus9x7Sparse ? 60
                    : cost == StereoCost::kCensus5x5     ? 48
                                                         : 93);
      o.p2_edge_threshold = 0;
      o.speckle_window_size = 0;
      o.median_filter = false;
      o.num_threads = 1;
      o.use_simd = false;
      const BitmapF scalar = ComputeSgmDisparity(p.left, p.right, o);
      o.use_simd = true;
      o.use_avx512 = false;
      const BitmapF avx2 = ComputeSgmDisparity(p.left, p.right, o);
      o.use_avx512 = true;  // where the CPU has it
      const BitmapF simd = ComputeSgmDisparity(p.left, p.right, o);
      std::string why;
      EXPECT_TRUE(SameMaps(scalar, avx2, &why))
          << StereoCostName(cost) << " " << num_d << ": " << why;
      EXPECT_TRUE(SameMaps(scalar, simd, &why))
          << StereoCostName(cost) << " " << num_d << " avx512: " << why;
      size_t valid = 0;
      for (float v : simd.data) valid += std::isfinite(v);
      EXPECT_GT(valid, simd.data.size() / 3);
    }
  }
}

}  // namespace
}  // namespace mvr
