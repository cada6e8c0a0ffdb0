// Semi-global matching (Hirschmueller 2008) of a rectified image pair: a per-pixel matching cost
// (census transform + Hamming distance, absolute differences of intensity and gradient, or both),
// aggregated along 8 or 4 paths with penalties P1 / P2 (P2 lowered across intensity edges),
// winner-take-all with a sub-pixel fit, left-right consistency, uniqueness and speckle filtering,
// and optional hole filling.
//
// Disparity convention (the whole project's): left pixel (x, y) matches right pixel (x - d, y).
// The result is the disparity of the left view, top row first, invalid pixels non-finite (NaN).
//
// Memory: one aggregated volume (2 bytes per pixel and disparity: the sum of the paths of the
// first sweep to reach a row) plus the census images and a few rows of costs and path costs per
// sweep; the cost volume is never stored whole (each sweep makes the cost row it needs). That is
// about 2 * W * H * D bytes; SgmStats::buffer_bytes reports what a matcher holds.
//
// Threads: census, costs and post-filters run over rows on all threads; the aggregation runs the
// forward paths (left-to-right, top-left, top, top-right) and the backward paths (the mirror
// images) as two concurrent sweeps that meet in the middle, so it uses at most two threads. The
// result does not depend on the number of threads or on whether the AVX2 kernels are used.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "mvr/core/bitmap.h"

namespace mvr {

enum class StereoCost {
  kCensus5x5,         // 24-bit census of a 5x5 window, Hamming distance (0..24, scaled x2)
  kCensus9x7,         // 62-bit census of a 9x7 window, Hamming distance (0..62)
  kCensus9x7Sparse,   // 30-bit census of the 9x7 window's checkerboard (every other pixel),
                      // Hamming distance (0..30, scaled x2): most of 9x7's power at 5x5's price
  kAdGradient,        // truncated absolute differences of intensity and horizontal gradient
  kCensusAdGradient,  // kCensus9x7 + kAdGradient / 2 (saturated at 255)
};
const char* StereoCostName(StereoCost cost);
// "census5x5", "census9x7", "census9x7-sparse", "ad-gradient", "census+ad-gradient"; false for an
// unknown name.
bool StereoCostFromName(const char* name, StereoCost* cost);

enum class SubpixelFit { kNone, kParabola, kEquiangular };

struct SgmOptions {
  // Disparities searched: min_disparity .. min_disparity + num_disparities - 1. The range is
  // clipped to what the image width allows (|d| < width); internally it is padded to a multiple
  // of 16 but the padding never wins.
  int min_disparity = 0;
  int num_disparities = 128;
  // The sparse 9x7 census is the default: nearly the accuracy of the full 62-bit census for
  // fewer instructions (README, "Design measurements").
  StereoCost cost = StereoCost::kCensus9x7Sparse;
  // 4 (horizontal and vertical, both ways) or 8 (and the diagonals). 4 is the default: the
  // diagonals cost more instructions and did not pay off on the test scenes (README, "Design
  // measurements").
  int num_paths = 4;
  // Penalties in cost units: P1 for a disparity change of one, P2 for larger jumps. P2 is lowered
  // where the left image has an edge along the path: P2' = max(P1 + 1, P2 * T / (T + |dI|)) with
  // T = p2_edge_threshold grey levels (0 disables the adaptation).
  int p1 = 7;
  int p2 = 100;
  int p2_edge_threshold = 24;
  // The best aggregated cost must beat every cost more than one disparity away by this margin in
  // percent (0 disables the check, the default: with the left-right check and the speckle filter
  // it only removed correct pixels; README, "Design measurements").
  int uniqueness_ratio = 0;
  // Left-right consistency: the best match of the right pixel must lie within this many
  // disparities of the left pixel's (-1 disables the check).
  int lr_max_diff = 1;
  SubpixelFit subpixel = SubpixelFit::kParabola;
  // Every path adds about P1 to the aggregated costs of the best disparity's neighbours, which
  // pulls a plain fit towards integer disparities ("pixel locking"); the correction subtracts
  // num_paths * p1 from them (not below the minimum) before the fit.
  bool subpixel_correction = true;
  // Connected regions (4-neighbours differing by at most speckle_max_diff) smaller than
  // speckle_window_size pixels are removed (0 disables).
  int speckle_window_size = 100;
  double speckle_max_diff = 1.0;
  // 3x3 median of the valid disparities (invalid pixels stay invalid).
  bool median_filter = true;
  // Pixels whose census window is flat (left intensities vary by at most this many grey levels)
  // are invalid: no texture, no evidence (-1 disables).
  int texture_threshold = 0;
  // Fills invalid pixels (except textureless ones) along the row with the lower (background)
  // disparity of the nearest valid pixels on either side.
  bool fill_holes = false;
  // Keep the cost rows the first sweep makes for the second one (one more byte per pixel and
  // disparity of memory) instead of making them twice. Same results either way.
  bool store_cost_volume = false;
  int num_threads = -1;    // <= 0: all hardware threads
  bool use_simd = true;    // false forces the scalar kernels (they give identical results)
  bool use_avx512 = true;  // false keeps the AVX2 kernels where AVX-512 exists (same results)
  void Check() const;      // throws OptionError naming the field
};

struct SgmStats {
  int width = 0, height = 0;
  int min_disparity = 0;
  int num_disparities = 0;      // after clipping to the image width
  const char* simd = "scalar";  // the kernels used: "scalar", "avx2" or "avx512"
  int num_threads = 1;
  double census_ms = 0;       // census / gradients
  double cost_ms = 0;         // cost rows (summed over both sweeps, which may run in parallel)
  double aggregation_ms = 0;  // sweeps: cost rows + paths + winner-take-all + left-right check
  double postprocess_ms = 0;  // median, speckles, hole filling
  double total_ms = 0;
  size_t buffer_bytes = 0;    // bytes of all buffers allocated by the run
  double valid_fraction = 0;  // share of pixels with a disparity
};

// A matcher that keeps its buffers from one pair to the next (first-touch page faults of the
// volumes can cost more than the matching itself). Not thread-safe: one Compute at a time per
// object.
class SgmMatcher {
 public:
  explicit SgmMatcher(SgmOptions options = {});  // throws OptionError
  ~SgmMatcher();
  SgmMatcher(SgmMatcher&&) noexcept;
  SgmMatcher& operator=(SgmMatcher&&) noexcept;

  const SgmOptions& options() const { return options_; }
  // A new disparity range for the next pairs; the buffers are kept (throws OptionError).
  void SetDisparityRange(int min_disparity, int num_disparities);
  // left, right: rectified images of the same size, grey or RGB (RGB is converted to grey).
  // Throws InputError if the sizes differ.
  BitmapF Compute(const BitmapU8& left, const BitmapU8& right, SgmStats* stats = nullptr);

 private:
  struct Workspace;
  SgmOptions options_;
  std::unique_ptr<Workspace> workspace_;
};

// One-shot form of SgmMatcher::Compute.
BitmapF ComputeSgmDisparity(const BitmapU8& left, const BitmapU8& right, const SgmOptions& options,
                            SgmStats* stats = nullptr);

// Integer grey value of an RGB pixel (ITU-R BT.601 weights), the conversion used by all matchers.
BitmapU8 ToGrey(const BitmapU8& image);

}  // namespace mvr
