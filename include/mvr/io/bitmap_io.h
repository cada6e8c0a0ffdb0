// Reading and writing 8-bit images (PNG, JPEG, anything OpenCV's imgcodecs reads). Colour images
// are returned as RGB (not OpenCV's BGR).
#pragma once

#include <string>

#include "mvr/core/bitmap.h"

namespace mvr {

// channels: 1 (grey), 3 (RGB) or 0 (as stored: 1 or 3). Throws InputError naming the file if it
// is missing, unreadable or not a decodable image.
BitmapU8 ReadBitmap(const std::string& path, int channels = 0);
// Width and height without decoding the whole image where the format allows; throws InputError.
void ReadBitmapSize(const std::string& path, int* width, int* height);
// Writes atomically; the format follows the extension (.png, .jpg). 16-bit PNGs via WriteBitmap16.
void WriteBitmap(const std::string& path, const BitmapU8& image);
void WriteBitmap16(const std::string& path, const Bitmap<uint16_t>& image);
Bitmap<uint16_t> ReadBitmap16(const std::string& path);

}  // namespace mvr
