// Post-filters of a disparity map (invalid = non-finite), used by semi-global matching and
// available for any disparity map.
#pragma once

#include "mvr/core/bitmap.h"

namespace mvr {

// 3x3 median over the valid pixels of each valid pixel's neighbourhood (invalid pixels stay
// invalid). Runs over rows on num_threads threads.
void MedianFilterDisparity(BitmapF* disparity, int num_threads = -1);

// Removes (sets to NaN) connected regions of fewer than min_region_size pixels, where 4-neighbours
// belong to one region if their disparities differ by at most max_diff. Returns the number of
// pixels removed.
size_t RemoveSpeckles(BitmapF* disparity, int min_region_size, double max_diff);

// Fills invalid pixels along each row with the lower (background) disparity of the nearest valid
// pixels on its left and right; pixels marked in `keep_invalid` (non-zero, may be nullptr) stay
// invalid and stop the search. Returns the number of pixels filled.
size_t FillDisparityHoles(BitmapF* disparity, const BitmapU8* keep_invalid = nullptr);

// Marks (255) pixels whose (2*radius_x+1) x (2*radius_y+1) window of `grey` varies by at most
// `threshold` grey levels.
BitmapU8 FlatRegionMask(const BitmapU8& grey, int radius_x, int radius_y, int threshold,
                        int num_threads = -1);

}  // namespace mvr
