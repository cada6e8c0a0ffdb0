// Reading and writing 8-bit images (PNG, JPEG, anything OpenCV's imgcodecs reads). Colour images
// are returned as RGB (not OpenCV's BGR).
#pragma once

#include <cstdint>
#include <string>

#include "mvr/core/bitmap.h"

namespace mvr {

// The largest image read unless a caller raises it: a 45 MP photo and the largest medium-format
// sensors pass; a header claiming 20000 x 20000 pixels is refused before any decoding.
constexpr int64_t kDefaultMaxImagePixels = 150'000'000;

// channels: 1 (grey), 3 (RGB) or 0 (as stored: 1 or 3). Throws InputError naming the file if it
// is missing, unreadable, not a decodable image, a JPEG cut off before its end marker, or if its
// header claims more than max_pixels pixels (<= 0: no limit), checked before decoding. The
// formats read are PNG, JPEG, BMP, TIFF and PBM/PGM/PPM (those whose header size is checked).
BitmapU8 ReadBitmap(const std::string& path, int channels = 0,
                    int64_t max_pixels = kDefaultMaxImagePixels);
// The same from the file's bytes (all checks as above); `path` is the name errors give.
BitmapU8 DecodeBitmap(const std::string& bytes, const std::string& path, int channels = 0,
                      int64_t max_pixels = kDefaultMaxImagePixels);
// Width and height without decoding the whole image where the format allows; throws InputError.
void ReadBitmapSize(const std::string& path, int* width, int* height);
// The image's bytes in the format of `extension` (".png", ".jpg"); jpeg_quality 0-100 for JPEG.
// Throws Error if OpenCV cannot encode it.
std::string EncodeBitmap(const BitmapU8& image, const std::string& extension,
                         int jpeg_quality = 95);
// The image scaled to width x height (area averaging when shrinking, bilinear otherwise).
BitmapU8 ResizeBitmap(const BitmapU8& image, int width, int height);
// Writes atomically; the format follows the extension (.png, .jpg). 16-bit PNGs via WriteBitmap16.
void WriteBitmap(const std::string& path, const BitmapU8& image);
void WriteBitmap16(const std::string& path, const Bitmap<uint16_t>& image);
Bitmap<uint16_t> ReadBitmap16(const std::string& path);

}  // namespace mvr
