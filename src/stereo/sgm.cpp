#include "mvr/stereo/sgm.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "mvr/core/cpu.h"
#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/parallel.h"
#include "mvr/core/timer.h"
#include "mvr/stereo/disparity_filters.h"
#include "stereo/aligned_buffer.h"
#include "stereo/sgm_kernels.h"

namespace mvr {

const char* StereoCostName(StereoCost cost) {
  switch (cost) {
    case StereoCost::kCensus5x5:
      return "census5x5";
    case StereoCost::kCensus9x7:
      return "census9x7";
    case StereoCost::kCensus9x7Sparse:
      return "census9x7-sparse";
    case StereoCost::kAdGradient:
      return "ad-gradient";
    case StereoCost::kCensusAdGradient:
      return "census+ad-gradient";
  }
  return "unknown";
}

bool StereoCostFromName(const char* name, StereoCost* cost) {
  for (StereoCost c : {StereoCost::kCensus5x5, StereoCost::kCensus9x7, StereoCost::kCensus9x7Sparse,
                       StereoCost::kAdGradient, StereoCost::kCensusAdGradient}) {
    if (std::string(name) == StereoCostName(c)) {
      *cost = c;
      return true;
    }
  }
  return false;
}

namespace {
int MaxCost(StereoCost cost) {
  switch (cost) {
    case StereoCost::kCensus5x5:
      return 48;
    case StereoCost::kCensus9x7:
      return 62;
    case StereoCost::kCensus9x7Sparse:
      return 60;
    case StereoCost::kAdGradient:
      return 62;
    case StereoCost::kCensusAdGradient:
      return 93;
  }
  return 255;
}
}  // namespace

void SgmOptions::Check() const {
  MVR_CHECK_OPTION(num_disparities >= 1 && num_disparities <= 4096, "num_disparities",
                   "must be in [1, 4096], got " + std::to_string(num_disparities));
  MVR_CHECK_OPTION(std::abs(min_disparity) <= 65536, "min_disparity", "out of range");
  MVR_CHECK_OPTION(num_paths == 4 || num_paths == 8, "num_paths",
                   "must be 4 or 8, got " + std::to_string(num_paths));
  MVR_CHECK_OPTION(p1 >= 0 && p1 <= 1000, "p1", "must be in [0, 1000]");
  MVR_CHECK_OPTION(p2 > p1 && p2 <= 2000, "p2", "must be in (p1, 2000]");
  MVR_CHECK_OPTION(p2_edge_threshold >= 0, "p2_edge_threshold", "must be >= 0");
  // 4 paths store a path cost (at most max cost + P2) in one byte.
  MVR_CHECK_OPTION(num_paths == 8 || p2 + MaxCost(cost) <= 255, "p2",
                   "with 4 paths p2 + the largest " + std::string(StereoCostName(cost)) +
                       " cost (" + std::to_string(MaxCost(cost)) + ") must be <= 255");
  MVR_CHECK_OPTION(uniqueness_ratio >= 0 && uniqueness_ratio < 100, "uniqueness_ratio",
                   "must be in [0, 100)");
  MVR_CHECK_OPTION(lr_max_diff >= -1, "lr_max_diff", "must be >= 0, or -1 to disable");
  MVR_CHECK_OPTION(speckle_window_size >= 0, "speckle_window_size", "must be >= 0");
  MVR_CHECK_OPTION(speckle_max_diff >= 0, "speckle_max_diff", "must be >= 0");
  MVR_CHECK_OPTION(texture_threshold >= -1 && texture_threshold <= 255, "texture_threshold",
                   "must be in [-1, 255]");
}

BitmapU8 ToGrey(const BitmapU8& image) {
  if (image.channels == 1) return image;
  MVR_CHECK(image.channels == 3 || image.channels == 4);
  BitmapU8 grey(image.width, image.height, 1);
  const size_t n = static_cast<size_t>(image.width) * image.height;
  const uint8_t* p = image.data.data();
  for (size_t i = 0; i < n; ++i, p += image.channels) {
    grey.data[i] = static_cast<uint8_t>((77 * p[0] + 150 * p[1] + 29 * p[2] + 128) >> 8);
  }
  return grey;
}

namespace {

using sgm::AlignedBuffer;
using sgm::CostKind;

struct CostSetup {
  CostKind kind;
  int max_cost;
  int radius_x, radius_y;  // window of the texture check
};

CostSetup SetupFor(StereoCost cost) {
  switch (cost) {
    case StereoCost::kCensus5x5:
      return {CostKind::kCensus5x5, MaxCost(cost), 2, 2};
    case StereoCost::kCensus9x7:
      return {CostKind::kCensus9x7, MaxCost(cost), 4, 3};
    case StereoCost::kCensus9x7Sparse:
      return {CostKind::kCensus9x7Sparse, MaxCost(cost), 4, 3};
    case StereoCost::kAdGradient:
      return {CostKind::kAdGradient, MaxCost(cost), 1, 1};
    case StereoCost::kCensusAdGradient:
      return {CostKind::kCensusAdGradient, MaxCost(cost), 4, 3};
  }
  return {CostKind::kCensus9x7, 62, 4, 3};
}

// Horizontal gradient as an unsigned byte: (I(x+1) - I(x-1) + 256) / 2, borders replicated.
void GradientRow(const uint8_t* g, int w, uint8_t* out) {
  for (int x = 0; x < w; ++x) {
    const int a = g[std::min(x + 1, w - 1)], b = g[std::max(x - 1, 0)];
    out[x] = static_cast<uint8_t>((a - b + 256) >> 1);
  }
}

// The buffers of one sweep (forward or backward): the cost row and the reversed right-image rows
// it is made from, two rows of path costs per row-to-row path, the horizontal scratch, the second
// arriver's row and the winner-take-all scratch.
struct SweepBuffers {
  int w = 0, dp = 0, stride = 0, rev_len = 0;
  AlignedBuffer<uint8_t> cost;
  AlignedBuffer<uint64_t> rev64;
  AlignedBuffer<uint32_t> rev32;
  AlignedBuffer<uint8_t> rev_grey, rev_grad;
  AlignedBuffer<uint16_t> paths[2][3];
  AlignedBuffer<uint16_t> mins[2][3];
  AlignedBuffer<uint16_t> horizontal, zero_block, hrow, total;
  AlignedBuffer<uint16_t> right_min;
  AlignedBuffer<int16_t> right_best, left_best;

  // (Re)allocates for a width, padded disparity count and reversed-row length; keeps everything
  // if they are unchanged.
  void Prepare(int width, int dp_, int rev_len_) {
    if (width == w && dp_ == dp && rev_len_ == rev_len) return;
    w = width;
    dp = dp_;
    rev_len = rev_len_;
    stride = sgm::PathStride(dp_);
    cost.Reset(static_cast<size_t>(w) * dp);
    rev64.Reset(rev_len);
    rev64.Fill(0);
    rev32.Reset(rev_len);
    rev32.Fill(0);
    rev_grey.Reset(rev_len);
    rev_grey.Fill(0);
    rev_grad.Reset(rev_len);
    rev_grad.Fill(0);
    const size_t path_size = static_cast<size_t>(w + 1) * stride;
    for (auto& side : paths) {
      for (auto& p : side) {
        p.Reset(path_size);
        p.Fill(sgm::kPathInf);
      }
    }
    for (auto& side : mins) {
      for (auto& m : side) {
        m.Reset(w);
        m.Fill(0);
      }
    }
    horizontal.Reset(2 * stride + stride);
    horizontal.Fill(sgm::kPathInf);
    zero_block.Reset(2 * stride);
    zero_block.Fill(sgm::kPathInf);
    std::fill(zero_block.data() + sgm::kPathGuard, zero_block.data() + sgm::kPathGuard + dp, 0);
    hrow.Reset(static_cast<size_t>(w) * dp);
    total.Reset(dp + 16);
    right_min.Reset(w + dp);
    right_best.Reset(w + dp);
    left_best.Reset(w);
  }
  size_t bytes() const {
    size_t b = cost.bytes() + rev64.bytes() + rev32.bytes() + rev_grey.bytes() + rev_grad.bytes() +
               horizontal.bytes() + zero_block.bytes() + hrow.bytes() + total.bytes() +
               right_min.bytes() + right_best.bytes() + left_best.bytes();
    for (const auto& side : paths)
      for (const auto& p : side) b += p.bytes();
    for (const auto& side : mins)
      for (const auto& m : side) b += m.bytes();
    return b;
  }
};

}  // namespace

struct SgmMatcher::Workspace {
  AlignedBuffer<uint64_t> census64[2];
  AlignedBuffer<uint32_t> census32[2];
  AlignedBuffer<uint8_t> grad[2];
  AlignedBuffer<uint8_t> cost;       // store_cost_volume: the first sweep's cost rows
  AlignedBuffer<uint16_t> stored16;  // 8 paths: the first sweep's path sums
  AlignedBuffer<uint8_t> stored8;    // 4 paths: the first sweep's vertical path
  SweepBuffers sweeps[2];
  size_t bytes() const {
    size_t b =
        cost.bytes() + stored16.bytes() + stored8.bytes() + sweeps[0].bytes() + sweeps[1].bytes();
    for (int i = 0; i < 2; ++i) b += census64[i].bytes() + census32[i].bytes() + grad[i].bytes();
    return b;
  }
};

SgmMatcher::SgmMatcher(SgmOptions options) : options_(options) {
  options_.Check();
  workspace_ = std::make_unique<Workspace>();
}
SgmMatcher::~SgmMatcher() = default;

void SgmMatcher::SetDisparityRange(int min_disparity, int num_disparities) {
  SgmOptions o = options_;
  o.min_disparity = min_disparity;
  o.num_disparities = num_disparities;
  o.Check();
  options_ = o;
}
SgmMatcher::SgmMatcher(SgmMatcher&&) noexcept = default;
SgmMatcher& SgmMatcher::operator=(SgmMatcher&&) noexcept = default;

BitmapF ComputeSgmDisparity(const BitmapU8& left, const BitmapU8& right, const SgmOptions& options,
                            SgmStats* stats) {
  SgmMatcher matcher(options);
  return matcher.Compute(left, right, stats);
}

BitmapF SgmMatcher::Compute(const BitmapU8& left_in, const BitmapU8& right_in,
                            SgmStats* stats_out) {
  const SgmOptions& options = options_;
  Workspace& ws = *workspace_;
  if (left_in.empty() || right_in.empty()) {
    throw InputError("", 0, left_in.empty() ? "left image" : "right image", "image is empty");
  }
  if (left_in.width != right_in.width || left_in.height != right_in.height) {
    throw InputError("", 0, "right image",
                     "size " + std::to_string(right_in.width) + "x" +
                         std::to_string(right_in.height) + " differs from the left image's " +
                         std::to_string(left_in.width) + "x" + std::to_string(left_in.height));
  }
  Timer total_timer;
  SgmStats stats;
  const BitmapU8 left = ToGrey(left_in);
  const BitmapU8 right = ToGrey(right_in);
  const int w = left.width, h = left.height;
  stats.width = w;
  stats.height = h;

  BitmapF disparity(w, h, 1, std::numeric_limits<float>::quiet_NaN());
  // Clip the range to the disparities the width allows: |d| < w.
  const int d_lo = std::max(options.min_disparity, -(w - 1));
  const int d_hi = std::min(options.min_disparity + options.num_disparities - 1, w - 1);
  if (d_lo > d_hi) {
    LogWarning("SGM: disparity range [{}, {}] is outside what a {}-pixel-wide image allows",
               options.min_disparity, options.min_disparity + options.num_disparities - 1, w);
    if (stats_out) *stats_out = stats;
    return disparity;
  }
  const int min_d = d_lo;
  const int num_d = d_hi - d_lo + 1;
  const int dp = (num_d + 15) / 16 * 16;
  stats.min_disparity = min_d;
  stats.num_disparities = num_d;

  const bool avx2 = options.use_simd && CpuHasAvx2();
  const bool avx512 = avx2 && options.use_avx512 && CpuHasAvx512Popcnt();
  const sgm::Kernels& kernels = avx512 ? sgm::Avx512Kernels()
                                : avx2 ? sgm::Avx2Kernels()
                                       : sgm::ScalarKernels();
  stats.simd = avx512 ? "avx512" : avx2 ? "avx2" : "scalar";
  const int threads = ResolveNumThreads(options.num_threads);
  stats.num_threads = threads;
  const CostSetup setup = SetupFor(options.cost);
  const bool need64 =
      setup.kind == CostKind::kCensus9x7 || setup.kind == CostKind::kCensusAdGradient;
  const bool need32 =
      setup.kind == CostKind::kCensus5x5 || setup.kind == CostKind::kCensus9x7Sparse;
  const bool need_ad =
      setup.kind == CostKind::kAdGradient || setup.kind == CostKind::kCensusAdGradient;

  // --- census and gradients --------------------------------------------------------------
  Timer timer;
  const size_t npix = static_cast<size_t>(w) * h;
  auto& census64 = ws.census64;
  auto& census32 = ws.census32;
  auto& grad = ws.grad;
  for (int i = 0; i < 2; ++i) {
    if (need64) census64[i].EnsureSize(npix);
    if (need32) census32[i].EnsureSize(npix);
    if (need_ad) grad[i].EnsureSize(npix);
  }
  ParallelForRange(
      0, 2 * static_cast<int64_t>(h), 32,
      [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
          const int side = static_cast<int>(i / h), y = static_cast<int>(i % h);
          const BitmapU8& img = side == 0 ? left : right;
          if (need64)
            kernels.census9x7_row(img.data.data(), w, h, y,
                                  census64[side].data() + static_cast<size_t>(y) * w);
          uint32_t* c32 = need32 ? census32[side].data() + static_cast<size_t>(y) * w : nullptr;
          if (setup.kind == CostKind::kCensus5x5)
            kernels.census5x5_row(img.data.data(), w, h, y, c32);
          if (setup.kind == CostKind::kCensus9x7Sparse) {
            kernels.census9x7_sparse_row(img.data.data(), w, h, y, c32);
          }
          if (need_ad) GradientRow(img.Row(y), w, grad[side].data() + static_cast<size_t>(y) * w);
        }
      },
      threads);
  stats.census_ms = timer.ElapsedMs();

  // --- aggregation: two sweeps meeting in the middle, winner-take-all by the second ---------
  // Each sweep makes the cost row it needs from the census rows (so the cost volume never exists
  // as a whole), runs its paths over it and either stores the sum (first sweep to reach the row)
  // or adds it to the stored one and picks the disparities (second sweep).
  timer.Restart();
  const int rev_pad = std::max(0, -min_d);
  const int rev_len = w - 1 + min_d + rev_pad + dp + 1;
  uint16_t p2_lut[256];
  for (int i = 0; i < 256; ++i) {
    const int t = options.p2_edge_threshold;
    const int v = t > 0 ? options.p2 * t / (t + i) : options.p2;
    p2_lut[i] = static_cast<uint16_t>(std::max(v, options.p1 + 1));
  }
  const bool diagonals = options.num_paths == 8;
  if (diagonals) {
    ws.stored16.EnsureSize(npix * dp);
  } else {
    ws.stored8.EnsureSize(npix * dp);
  }
  std::vector<std::atomic<int>> row_state(h);
  for (auto& s : row_state) s.store(0, std::memory_order_relaxed);
  const int subpixel = options.subpixel == SubpixelFit::kParabola      ? 1
                       : options.subpixel == SubpixelFit::kEquiangular ? 2
                                                                       : 0;
  std::atomic<int64_t> cost_us{0};
  if (options.store_cost_volume) ws.cost.EnsureSize(npix * dp);
  auto sweep = [&](bool forward) {
    SweepBuffers& buf = ws.sweeps[forward ? 0 : 1];
    buf.Prepare(w, dp, rev_len);
    int prev_side = 0;
    int64_t sweep_cost_us = 0;
    for (int i = 0; i < h; ++i) {
      const int y = forward ? i : h - 1 - i;
      const int y_prev = forward ? y - 1 : y + 1;
      const size_t row = static_cast<size_t>(y) * w;
      int expected = 0;
      const bool first = row_state[y].compare_exchange_strong(expected, 1);
      // With a stored cost volume the second sweep reads the first one's cost row.
      const bool reuse_cost = options.store_cost_volume && !first;
      Timer cost_timer;
      // Cost row of y: rev[W - 1 - r + rev_pad] = right[r].
      for (int r = 0; !reuse_cost && r < w; ++r) {
        const int j = w - 1 - r + rev_pad;
        if (need64) buf.rev64[j] = census64[1][row + r];
        if (need32) buf.rev32[j] = census32[1][row + r];
        if (need_ad) {
          buf.rev_grey[j] = right.data[row + r];
          buf.rev_grad[j] = grad[1][row + r];
        }
      }
      sgm::CostRowArgs c;
      c.kind = setup.kind;
      c.width = w;
      c.min_disparity = min_d;
      c.num_disparities = num_d;
      c.dp = dp;
      c.rev_pad = rev_pad;
      c.invalid_cost = static_cast<uint8_t>(setup.max_cost / 2);
      c.census32_left = need32 ? census32[0].data() + row : nullptr;
      c.census32_right_rev = need32 ? buf.rev32.data() : nullptr;
      c.census64_left = need64 ? census64[0].data() + row : nullptr;
      c.census64_right_rev = need64 ? buf.rev64.data() : nullptr;
      c.grey_left = need_ad ? left.data.data() + row : nullptr;
      c.grey_right_rev = need_ad ? buf.rev_grey.data() : nullptr;
      c.grad_left = need_ad ? grad[0].data() + row : nullptr;
      c.grad_right_rev = need_ad ? buf.rev_grad.data() : nullptr;
      c.out = buf.cost.data();
      if (!reuse_cost) kernels.cost_row(c);
      if (options.store_cost_volume && first) {
        kernels.stream_copy(buf.cost.data(), static_cast<size_t>(w) * dp,
                            ws.cost.data() + row * dp);
      }
      sweep_cost_us += static_cast<int64_t>(cost_timer.ElapsedSeconds() * 1e6);
      const int cur_side = 1 - prev_side;
      sgm::SweepRowArgs a;
      a.width = w;
      a.dp = dp;
      a.step = forward ? 1 : -1;
      a.diagonals = diagonals;
      a.p1 = static_cast<uint16_t>(options.p1);
      a.p2_lut = p2_lut;
      a.cost = reuse_cost ? ws.cost.data() + row * dp : buf.cost.data();
      a.grey = left.Row(y);
      a.grey_prev = i == 0 ? nullptr : left.Row(y_prev);
      for (int p = 0; p < 3; ++p) {
        a.prev[p] = buf.paths[prev_side][p].data();
        a.prev_min[p] = buf.mins[prev_side][p].data();
        a.cur[p] = buf.paths[cur_side][p].data();
        a.cur_min[p] = buf.mins[cur_side][p].data();
      }
      a.horizontal = buf.horizontal.data();
      a.zero_block = buf.zero_block.data();
      a.hrow = buf.hrow.data();
      a.stored16 = diagonals ? ws.stored16.data() + row * dp : nullptr;
      a.stored8 = diagonals ? nullptr : ws.stored8.data() + row * dp;
      a.num_disparities = num_d;
      a.min_disparity = min_d;
      a.uniqueness_ratio = options.uniqueness_ratio;
      a.lr_max_diff = options.lr_max_diff;
      a.subpixel = subpixel;
      a.subpixel_bias = options.subpixel_correction ? options.num_paths * options.p1 : 0;
      a.total = buf.total.data();
      a.right_min = buf.right_min.data();
      a.right_best = buf.right_best.data();
      a.left_best = buf.left_best.data();
      a.disparity = disparity.Row(y);
      prev_side = cur_side;
      if (first) {
        kernels.first_row(a);
        row_state[y].store(2, std::memory_order_release);
        continue;
      }
      // The stored part must be complete (the other sweep may still be on this row).
      while (row_state[y].load(std::memory_order_acquire) != 2) std::this_thread::yield();
      kernels.second_row(a);
    }
    cost_us += sweep_cost_us;
  };
  if (threads >= 2) {
    // The two sweeps must really run at the same time: mvr::ParallelFor with two items often ran
    // both on the calling thread, one after the other (its per-call TBB arena had no worker
    // yet), so the backward sweep gets a thread of its own.
    std::exception_ptr error;
    std::thread backward([&] {
      try {
        sweep(false);
      } catch (...) {
        error = std::current_exception();
      }
    });
    try {
      sweep(true);
    } catch (...) {
      backward.join();
      throw;
    }
    backward.join();
    if (error) std::rethrow_exception(error);
  } else {
    sweep(true);
    sweep(false);
  }
  stats.aggregation_ms = timer.ElapsedMs();
  stats.cost_ms = cost_us.load() * 1e-3;

  // --- post-filters ------------------------------------------------------------------------
  timer.Restart();
  BitmapU8 flat;
  if (options.texture_threshold >= 0) {
    flat = FlatRegionMask(left, setup.radius_x, setup.radius_y, options.texture_threshold, threads);
    for (size_t i = 0; i < npix; ++i) {
      if (flat.data[i]) disparity.data[i] = std::numeric_limits<float>::quiet_NaN();
    }
  }
  if (options.median_filter) MedianFilterDisparity(&disparity, threads);
  if (options.speckle_window_size > 0) {
    RemoveSpeckles(&disparity, options.speckle_window_size, options.speckle_max_diff);
  }
  if (options.fill_holes) FillDisparityHoles(&disparity, flat.empty() ? nullptr : &flat);
  // The filters may move a value next to the border past it: keep only matches inside the right
  // image (the centre x + 0.5 - d of the match in [0, w]).
  for (int y = 0; y < h; ++y) {
    float* row = disparity.Row(y);
    for (int x = 0; x < w; ++x) {
      const float xr = static_cast<float>(x) + 0.5f - row[x];
      if (!(xr >= 0.0f && xr <= static_cast<float>(w))) {
        row[x] = std::numeric_limits<float>::quiet_NaN();
      }
    }
  }
  stats.postprocess_ms = timer.ElapsedMs();

  size_t valid = 0;
  for (float v : disparity.data) valid += std::isfinite(v) ? 1 : 0;
  stats.valid_fraction = static_cast<double>(valid) / npix;
  stats.buffer_bytes = ws.bytes();
  stats.total_ms = total_timer.ElapsedMs();
  if (stats_out) *stats_out = stats;
  return disparity;
}

}  // namespace mvr
