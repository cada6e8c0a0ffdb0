// Portable float maps (PFM) for depth and disparity: "Pf" (1 channel) or "PF" (3 channels),
// little- or big-endian by the sign of the scale. PFM stores rows bottom to top; in memory a Bitmap
// is top row first (COLMAP-style top-left origin), and the reader and writer flip accordingly.
#pragma once

#include <string>

#include "mvr/core/bitmap.h"

namespace mvr {

BitmapF ReadPfm(const std::string& path);  // throws InputError naming the file and field
void WritePfm(const std::string& path, const BitmapF& image);  // atomic; little-endian

}  // namespace mvr
