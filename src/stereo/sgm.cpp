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
  AlignedBuffer<uint8_t> paths8[2], horizontal8, zero_block8, hrow8;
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
    const size_t path8_size = static_cast<size_t>(w + 1) * sgm::PathStride8(dp);
    for (auto& p : paths8) {
      p.Reset(path8_size);
      p.Fill(sgm::kPathInf8);
    }
    horizontal8.Reset(2 * static_cast<size_t>(dp));
    zero_block8.Reset(dp + 2 * sgm::kPathGuard8);
    zero_block8.Fill(sgm::kPathInf8);
    std::fill(zero_block8.data() + sgm::kPathGuard8, zero_block8.data() + sgm::kPathGuard8 + dp, 0);
    hrow8.Reset(static_cast<size_t>(w) * dp);
    total.Reset(dp + 16);
    right_min.Reset(w + dp);
    right_best.Reset(w + dp);
    left_best.Reset(w);
  }
  size_t bytes() const {
    size_t b = cost.bytes() + rev64.bytes() + rev32.bytes() + rev_grey.bytes() + rev_grad.bytes() +
               horizontal.bytes() + zero_block.bytes() + hrow.bytes() + total.bytes() +
               right_min.bytes() + right_best.bytes() + left_best.bytes() + horizontal8.bytes() +
               zero_block8.bytes() + hrow8.bytes();
    for (const auto& p : paths8) b += p.bytes();
    for (const auto& side : paths)
      for (const auto& p : side) b += p.bytes();
    for (const auto& side : mins)
      for (const auto& m : side) b += m.bytes();
    return b;
  }
};

// The disparities searched, clipped to what the width allows (|d| < w) and padded to a multiple
// of 16 (dp). False when nothing is left.
struct DisparityRange {
  int min_d = 0, num_d = 0, dp = 0;
};
bool ClipDisparityRange(const SgmOptions& options, int w, DisparityRange* range) {
  const int d_lo = std::max(options.min_disparity, -(w - 1));
  const int d_hi = std::min(options.min_disparity + options.num_disparities - 1, w - 1);
  if (d_lo > d_hi) return false;
  range->min_d = d_lo;
  range->num_d = d_hi - d_lo + 1;
  range->dp = (range->num_d + 15) / 16 * 16;
  return true;
}

const sgm::Kernels& SelectKernels(const SgmOptions& options, const char** name) {
  const bool avx2 = options.use_simd && CpuHasAvx2();
  const bool avx512 = avx2 && options.use_avx512 && CpuHasAvx512Popcnt();
  *name = avx512 ? "avx512" : avx2 ? "avx2" : "scalar";
  return avx512 ? sgm::Avx512Kernels() : avx2 ? sgm::Avx2Kernels() : sgm::ScalarKernels();
}

// Which per-pixel inputs a cost is made from.
struct CostInputs {
  bool census64, census32, ad;
  explicit CostInputs(CostKind kind)
      : census64(kind == CostKind::kCensus9x7 || kind == CostKind::kCensusAdGradient),
        census32(kind == CostKind::kCensus5x5 || kind == CostKind::kCensus9x7Sparse),
        ad(kind == CostKind::kAdGradient || kind == CostKind::kCensusAdGradient) {}
};

// The census images and gradients of both images ([0] left, [1] right).
struct PixelFeatures {
  AlignedBuffer<uint64_t>* census64;
  AlignedBuffer<uint32_t>* census32;
  AlignedBuffer<uint8_t>* grad;
};

void ComputePixelFeatures(const sgm::Kernels& kernels, const CostSetup& setup, const BitmapU8& left,
                          const BitmapU8& right, int threads, const PixelFeatures& out) {
  const CostInputs need(setup.kind);
  const int w = left.width, h = left.height;
  const size_t npix = static_cast<size_t>(w) * h;
  for (int i = 0; i < 2; ++i) {
    if (need.census64) out.census64[i].EnsureSize(npix);
    if (need.census32) out.census32[i].EnsureSize(npix);
    if (need.ad) out.grad[i].EnsureSize(npix);
  }
  ParallelForRange(
      0, 2 * static_cast<int64_t>(h), 32,
      [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
          const int side = static_cast<int>(i / h), y = static_cast<int>(i % h);
          const BitmapU8& img = side == 0 ? left : right;
          if (need.census64)
            kernels.census9x7_row(img.data.data(), w, h, y,
                                  out.census64[side].data() + static_cast<size_t>(y) * w);
          uint32_t* c32 =
              need.census32 ? out.census32[side].data() + static_cast<size_t>(y) * w : nullptr;
          if (setup.kind == CostKind::kCensus5x5)
            kernels.census5x5_row(img.data.data(), w, h, y, c32);
          if (setup.kind == CostKind::kCensus9x7Sparse) {
            kernels.census9x7_sparse_row(img.data.data(), w, h, y, c32);
          }
          if (need.ad) {
            GradientRow(img.Row(y), w, out.grad[side].data() + static_cast<size_t>(y) * w);
          }
        }
      },
      threads);
}

// P2 by the intensity change |dI| along a path: max(P1 + 1, P2 * T / (T + |dI|)).
void MakeP2Table(const SgmOptions& options, uint16_t* p2_lut) {
  for (int i = 0; i < 256; ++i) {
    const int t = options.p2_edge_threshold;
    const int v = t > 0 ? options.p2 * t / (t + i) : options.p2;
    p2_lut[i] = static_cast<uint16_t>(std::max(v, options.p1 + 1));
  }
}

// The aggregation: two sweeps (forward and backward) meeting in the middle, winner-take-all by
// the second. Each sweep makes the cost row it needs from the census rows (so the cost volume
// never exists as a whole), runs its paths over it and either stores the sum (first sweep to
// reach the row) or adds it to the stored one and picks the disparities (second sweep).
class Aggregation {
 public:
  struct Buffers {
    PixelFeatures features;
    AlignedBuffer<uint8_t>* cost;       // store_cost_volume: the first sweep's cost rows
    AlignedBuffer<uint16_t>* stored16;  // 8 paths: the first sweep's path sums
    AlignedBuffer<uint8_t>* stored8;    // 4 paths: the first sweep's vertical path
    SweepBuffers* sweeps;               // [0] forward, [1] backward
  };

  Aggregation(const SgmOptions& options, const sgm::Kernels& kernels, const CostSetup& setup,
              const DisparityRange& range, const BitmapU8& left, const BitmapU8& right,
              const Buffers& buffers, BitmapF* disparity)
      : o_(options),
        kernels_(kernels),
        setup_(setup),
        need_(setup.kind),
        range_(range),
        left_(left),
        right_(right),
        w_(left.width),
        h_(left.height),
        rev_pad_(std::max(0, -range.min_d)),
        // Long enough for the kernels' reads (up to w - 1 + min_d + pad + dp) and for the
        // reversed row itself (written up to pad + w - 1, beyond the reads when -min_d > dp).
        rev_len_(std::max(w_ - 1 + range.min_d + rev_pad_ + range.dp + 1, rev_pad_ + w_)),
        diagonals_(options.num_paths == 8),
        subpixel_(options.subpixel == SubpixelFit::kParabola      ? 1
                  : options.subpixel == SubpixelFit::kEquiangular ? 2
                                                                  : 0),
        buffers_(buffers),
        disparity_(*disparity),
        row_state_(h_) {
    MakeP2Table(options, p2_lut_);
    const size_t npix = static_cast<size_t>(w_) * h_;
    if (diagonals_) {
      buffers_.stored16->EnsureSize(npix * range.dp);
    } else {
      buffers_.stored8->EnsureSize(npix * range.dp);
    }
    for (auto& s : row_state_) s.store(0, std::memory_order_relaxed);
    if (options.store_cost_volume) buffers_.cost->EnsureSize(npix * range.dp);
  }

  // Runs both sweeps; returns the time spent making cost rows, summed over the sweeps (ms).
  double Run(int threads) {
    if (threads >= 2) {
      // The two sweeps must really run at the same time: mvr::ParallelFor with two items often
      // ran both on the calling thread, one after the other (its per-call TBB arena had no worker
      // yet), so the backward sweep gets a thread of its own.
      std::exception_ptr error;
      std::thread backward([&] {
        try {
          Sweep(false);
        } catch (...) {
          error = std::current_exception();
        }
      });
      try {
        Sweep(true);
      } catch (...) {
        backward.join();
        throw;
      }
      backward.join();
      if (error) std::rethrow_exception(error);
    } else {
      Sweep(true);
      Sweep(false);
    }
    return cost_us_.load() * 1e-3;
  }

 private:
  void Sweep(bool forward) {
    SweepBuffers& buf = buffers_.sweeps[forward ? 0 : 1];
    buf.Prepare(w_, range_.dp, rev_len_);
    int prev_side = 0;
    int64_t sweep_cost_us = 0;
    for (int i = 0; i < h_; ++i) {
      const int y = forward ? i : h_ - 1 - i;
      int expected = 0;
      const bool first = row_state_[y].compare_exchange_strong(expected, 1);
      Timer cost_timer;
      MakeCostRow(y, first, &buf);
      sweep_cost_us += static_cast<int64_t>(cost_timer.ElapsedSeconds() * 1e6);
      const int cur_side = 1 - prev_side;
      const sgm::SweepRowArgs a = SweepArgs(forward, i, y, first, prev_side, cur_side, &buf);
      prev_side = cur_side;
      if (first) {
        kernels_.first_row(a);
        row_state_[y].store(2, std::memory_order_release);
        continue;
      }
      // The stored part must be complete (the other sweep may still be on this row).
      while (row_state_[y].load(std::memory_order_acquire) != 2) std::this_thread::yield();
      kernels_.second_row(a);
    }
    cost_us_ += sweep_cost_us;
  }

  // With a stored cost volume the second sweep reads the first one's cost row.
  bool ReusesCost(bool first) const { return o_.store_cost_volume && !first; }

  // The cost row of y into buf->cost (and the stored volume), unless it can be reused.
  void MakeCostRow(int y, bool first, SweepBuffers* buf) {
    const size_t row = static_cast<size_t>(y) * w_;
    const int dp = range_.dp;
    const PixelFeatures& f = buffers_.features;
    if (ReusesCost(first)) return;
    // rev[W - 1 - r + rev_pad] = right[r]. (Local pointers: the byte stores below may alias any
    // member, which would reload every pointer per pixel.)
    const bool need64 = need_.census64, need32 = need_.census32, need_ad = need_.ad;
    const uint64_t* census64_right = need64 ? f.census64[1].data() + row : nullptr;
    const uint32_t* census32_right = need32 ? f.census32[1].data() + row : nullptr;
    const uint8_t* grey_right = need_ad ? right_.data.data() + row : nullptr;
    const uint8_t* grad_right = need_ad ? f.grad[1].data() + row : nullptr;
    uint64_t* rev64 = buf->rev64.data() + rev_pad_ + w_ - 1;
    uint32_t* rev32 = buf->rev32.data() + rev_pad_ + w_ - 1;
    uint8_t* rev_grey = buf->rev_grey.data() + rev_pad_ + w_ - 1;
    uint8_t* rev_grad = buf->rev_grad.data() + rev_pad_ + w_ - 1;
    for (int r = 0; r < w_; ++r) {
      if (need64) rev64[-r] = census64_right[r];
      if (need32) rev32[-r] = census32_right[r];
      if (need_ad) {
        rev_grey[-r] = grey_right[r];
        rev_grad[-r] = grad_right[r];
      }
    }
    sgm::CostRowArgs c;
    c.kind = setup_.kind;
    c.width = w_;
    c.min_disparity = range_.min_d;
    c.num_disparities = range_.num_d;
    c.dp = dp;
    c.rev_pad = rev_pad_;
    c.invalid_cost = static_cast<uint8_t>(setup_.max_cost / 2);
    c.census32_left = need_.census32 ? f.census32[0].data() + row : nullptr;
    c.census32_right_rev = need_.census32 ? buf->rev32.data() : nullptr;
    c.census64_left = need_.census64 ? f.census64[0].data() + row : nullptr;
    c.census64_right_rev = need_.census64 ? buf->rev64.data() : nullptr;
    c.grey_left = need_.ad ? left_.data.data() + row : nullptr;
    c.grey_right_rev = need_.ad ? buf->rev_grey.data() : nullptr;
    c.grad_left = need_.ad ? f.grad[0].data() + row : nullptr;
    c.grad_right_rev = need_.ad ? buf->rev_grad.data() : nullptr;
    c.out = buf->cost.data();
    kernels_.cost_row(c);
    if (o_.store_cost_volume && first) {
      kernels_.stream_copy(buf->cost.data(), static_cast<size_t>(w_) * dp,
                           buffers_.cost->data() + row * dp);
    }
  }

  // The arguments of the path kernels for row y (the i-th row of the sweep).
  sgm::SweepRowArgs SweepArgs(bool forward, int i, int y, bool first, int prev_side, int cur_side,
                              SweepBuffers* buf) {
    const size_t row = static_cast<size_t>(y) * w_;
    const int dp = range_.dp;
    const int y_prev = forward ? y - 1 : y + 1;
    sgm::SweepRowArgs a;
    a.width = w_;
    a.dp = dp;
    a.step = forward ? 1 : -1;
    a.diagonals = diagonals_;
    a.p1 = static_cast<uint16_t>(o_.p1);
    a.p2_lut = p2_lut_;
    a.cost = ReusesCost(first) ? buffers_.cost->data() + row * dp : buf->cost.data();
    a.grey = left_.Row(y);
    a.grey_prev = i == 0 ? nullptr : left_.Row(y_prev);
    for (int p = 0; p < 3; ++p) {
      a.prev[p] = buf->paths[prev_side][p].data();
      a.prev_min[p] = buf->mins[prev_side][p].data();
      a.cur[p] = buf->paths[cur_side][p].data();
      a.cur_min[p] = buf->mins[cur_side][p].data();
    }
    a.horizontal = buf->horizontal.data();
    a.zero_block = buf->zero_block.data();
    a.hrow = buf->hrow.data();
    a.prev8 = buf->paths8[prev_side].data();
    a.cur8 = buf->paths8[cur_side].data();
    a.horizontal8 = buf->horizontal8.data();
    a.zero_block8 = buf->zero_block8.data();
    a.hrow8 = buf->hrow8.data();
    a.stored16 = diagonals_ ? buffers_.stored16->data() + row * dp : nullptr;
    a.stored8 = diagonals_ ? nullptr : buffers_.stored8->data() + row * dp;
    a.num_disparities = range_.num_d;
    a.min_disparity = range_.min_d;
    a.uniqueness_ratio = o_.uniqueness_ratio;
    a.lr_max_diff = o_.lr_max_diff;
    a.subpixel = subpixel_;
    a.subpixel_bias = o_.subpixel_correction ? o_.num_paths * o_.p1 : 0;
    a.total = buf->total.data();
    a.right_min = buf->right_min.data();
    a.right_best = buf->right_best.data();
    a.left_best = buf->left_best.data();
    a.disparity = disparity_.Row(y);
    return a;
  }

  const SgmOptions& o_;
  const sgm::Kernels& kernels_;
  const CostSetup setup_;
  const CostInputs need_;
  const DisparityRange range_;
  const BitmapU8& left_;
  const BitmapU8& right_;
  const int w_, h_;
  const int rev_pad_, rev_len_;
  const bool diagonals_;
  const int subpixel_;
  const Buffers buffers_;
  BitmapF& disparity_;
  uint16_t p2_lut_[256];
  std::vector<std::atomic<int>> row_state_;  // 0: no sweep yet, 1: first sweep on it, 2: stored
  std::atomic<int64_t> cost_us_{0};
};

// Texture check, median, speckles, hole filling, and the border: matches must lie inside the
// right image.
void ApplyPostFilters(const SgmOptions& options, const CostSetup& setup, const BitmapU8& left,
                      int threads, BitmapF* disparity) {
  const size_t npix = disparity->data.size();
  BitmapU8 flat;
  if (options.texture_threshold >= 0) {
    flat = FlatRegionMask(left, setup.radius_x, setup.radius_y, options.texture_threshold, threads);
    for (size_t i = 0; i < npix; ++i) {
      if (flat.data[i]) disparity->data[i] = std::numeric_limits<float>::quiet_NaN();
    }
  }
  if (options.median_filter) MedianFilterDisparity(disparity, threads);
  if (options.speckle_window_size > 0) {
    RemoveSpeckles(disparity, options.speckle_window_size, options.speckle_max_diff);
  }
  if (options.fill_holes) FillDisparityHoles(disparity, flat.empty() ? nullptr : &flat);
  // The filters may move a value next to the border past it: keep only matches inside the right
  // image (the centre x + 0.5 - d of the match in [0, w]).
  const int w = disparity->width;
  for (int y = 0; y < disparity->height; ++y) {
    float* row = disparity->Row(y);
    for (int x = 0; x < w; ++x) {
      const float xr = static_cast<float>(x) + 0.5f - row[x];
      if (!(xr >= 0.0f && xr <= static_cast<float>(w))) {
        row[x] = std::numeric_limits<float>::quiet_NaN();
      }
    }
  }
}

void CheckImagePair(const BitmapU8& left, const BitmapU8& right) {
  if (left.empty() || right.empty()) {
    throw InputError("", 0, left.empty() ? "left image" : "right image", "image is empty");
  }
  if (left.width != right.width || left.height != right.height) {
    throw InputError("", 0, "right image",
                     "size " + std::to_string(right.width) + "x" + std::to_string(right.height) +
                         " differs from the left image's " + std::to_string(left.width) + "x" +
                         std::to_string(left.height));
  }
}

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
  CheckImagePair(left_in, right_in);
  Timer total_timer;
  SgmStats stats;
  const BitmapU8 left = ToGrey(left_in);
  const BitmapU8 right = ToGrey(right_in);
  const int w = left.width, h = left.height;
  stats.width = w;
  stats.height = h;

  BitmapF disparity(w, h, 1, std::numeric_limits<float>::quiet_NaN());
  DisparityRange range;
  if (!ClipDisparityRange(options, w, &range)) {
    LogWarning("SGM: disparity range [{}, {}] is outside what a {}-pixel-wide image allows",
               options.min_disparity, options.min_disparity + options.num_disparities - 1, w);
    if (stats_out) *stats_out = stats;
    return disparity;
  }
  stats.min_disparity = range.min_d;
  stats.num_disparities = range.num_d;

  const sgm::Kernels& kernels = SelectKernels(options, &stats.simd);
  const int threads = ResolveNumThreads(options.num_threads);
  stats.num_threads = threads;
  const CostSetup setup = SetupFor(options.cost);

  Timer timer;
  const PixelFeatures features{ws.census64, ws.census32, ws.grad};
  ComputePixelFeatures(kernels, setup, left, right, threads, features);
  stats.census_ms = timer.ElapsedMs();

  timer.Restart();
  const Aggregation::Buffers buffers{features, &ws.cost, &ws.stored16, &ws.stored8, ws.sweeps};
  Aggregation aggregation(options, kernels, setup, range, left, right, buffers, &disparity);
  stats.cost_ms = aggregation.Run(threads);
  stats.aggregation_ms = timer.ElapsedMs();

  timer.Restart();
  ApplyPostFilters(options, setup, left, threads, &disparity);
  stats.postprocess_ms = timer.ElapsedMs();

  size_t valid = 0;
  for (float v : disparity.data) valid += std::isfinite(v) ? 1 : 0;
  stats.valid_fraction = static_cast<double>(valid) / disparity.data.size();
  stats.buffer_bytes = ws.bytes();
  stats.total_ms = total_timer.ElapsedMs();
  if (stats_out) *stats_out = stats;
  return disparity;
}

}  // namespace mvr
