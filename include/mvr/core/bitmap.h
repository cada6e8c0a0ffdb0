// A plain interleaved image buffer (row-major, top row first). Public headers speak Bitmap; the
// modules that use OpenCV wrap it as a cv::Mat inside their .cpp files without copying.
#pragma once

#include <cstdint>
#include <vector>

#include "mvr/core/error.h"

namespace mvr {

template <typename T>
struct Bitmap {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<T> data;  // size width * height * channels

  Bitmap() = default;
  Bitmap(int w, int h, int c, T fill = T()) : width(w), height(h), channels(c) {
    MVR_CHECK(w >= 0 && h >= 0 && c >= 0);
    data.assign(static_cast<size_t>(w) * h * c, fill);
  }
  bool empty() const { return data.empty(); }
  size_t Index(int x, int y, int c = 0) const {
    return (static_cast<size_t>(y) * width + x) * channels + c;
  }
  T& operator()(int x, int y, int c = 0) { return data[Index(x, y, c)]; }
  const T& operator()(int x, int y, int c = 0) const { return data[Index(x, y, c)]; }
  T* Row(int y) { return data.data() + static_cast<size_t>(y) * width * channels; }
  const T* Row(int y) const { return data.data() + static_cast<size_t>(y) * width * channels; }
};

using BitmapU8 = Bitmap<uint8_t>;
using BitmapF = Bitmap<float>;

}  // namespace mvr
