#include "mvr/io/bitmap_io.h"

#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace {

uint32_t Be16(const std::string& b, size_t i) {
  return (static_cast<uint32_t>(static_cast<uint8_t>(b[i])) << 8) | static_cast<uint8_t>(b[i + 1]);
}
uint32_t Be32(const std::string& b, size_t i) {
  return (Be16(b, i) << 16) | Be16(b, i + 2);
}
uint32_t Le16(const std::string& b, size_t i) {
  return (static_cast<uint32_t>(static_cast<uint8_t>(b[i + 1])) << 8) | static_cast<uint8_t>(b[i]);
}
uint32_t Le32(const std::string& b, size_t i) {
  return (Le16(b, i + 2) << 16) | Le16(b, i);
}

// What the header of a JPEG stream says, walked marker by marker: the frame size (SOF) and
// whether the stream reaches its end-of-image marker (a cut-off file does not).
struct JpegScan {
  int64_t width = -1, height = -1;
  bool has_eoi = false;
};

JpegScan ScanJpeg(const std::string& b) {
  JpegScan scan;
  size_t i = 2;  // after SOI
  while (i + 1 < b.size()) {
    if (static_cast<uint8_t>(b[i]) != 0xFF) {
      ++i;  // entropy-coded data, or garbage between segments
      continue;
    }
    const uint8_t m = static_cast<uint8_t>(b[i + 1]);
    if (m == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (m == 0x00 || (m >= 0xD0 && m <= 0xD7) || m == 0x01 || m == 0xD8) {
      i += 2;  // stuffed zero, restart marker, TEM, SOI: no length
      continue;
    }
    if (m == 0xD9) {
      scan.has_eoi = true;
      return scan;
    }
    if (i + 4 > b.size()) break;
    const size_t length = Be16(b, i + 2);
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof && scan.width < 0 && i + 9 <= b.size()) {
      scan.height = Be16(b, i + 5);
      scan.width = Be16(b, i + 7);
    }
    i += 2 + length;  // after SOS the scan data follows; the loop walks it byte by byte
  }
  return scan;
}

// Width and height from the header of the formats the loader reads (PNG, JPEG, BMP, TIFF,
// PBM/PGM/PPM); false for anything else or a header too short to say.
bool HeaderSize(const std::string& b, int64_t* width, int64_t* height) {
  if (b.size() >= 24 && b.compare(0, 8, "\x89PNG\r\n\x1a\n", 8) == 0 &&
      b.compare(12, 4, "IHDR") == 0) {
    *width = Be32(b, 16);
    *height = Be32(b, 20);
    return true;
  }
  if (b.size() >= 4 && static_cast<uint8_t>(b[0]) == 0xFF && static_cast<uint8_t>(b[1]) == 0xD8) {
    const JpegScan scan = ScanJpeg(b);
    *width = scan.width;
    *height = scan.height;
    return scan.width >= 0;
  }
  if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
    if (Le32(b, 14) == 12) {  // OS/2 core header: 16-bit sizes
      *width = Le16(b, 18);
      *height = Le16(b, 20);
    } else {
      *width = std::abs(static_cast<int64_t>(static_cast<int32_t>(Le32(b, 18))));
      *height = std::abs(static_cast<int64_t>(static_cast<int32_t>(Le32(b, 22))));
    }
    return true;
  }
  const bool tiff_le = b.size() >= 8 && b.compare(0, 4, "II*\0", 4) == 0;
  const bool tiff_be = b.size() >= 8 && b.compare(0, 4, "MM\0*", 4) == 0;
  if (tiff_le || tiff_be) {
    auto u16 = [&](size_t i) { return tiff_le ? Le16(b, i) : Be16(b, i); };
    auto u32 = [&](size_t i) { return tiff_le ? Le32(b, i) : Be32(b, i); };
    const size_t ifd = u32(4);
    if (ifd + 2 > b.size()) return false;
    const size_t n = u16(ifd);
    *width = *height = -1;
    for (size_t k = 0; k < n && ifd + 2 + 12 * (k + 1) <= b.size(); ++k) {
      const size_t e = ifd + 2 + 12 * k;
      const uint32_t tag = u16(e), type = u16(e + 2);
      if (tag != 256 && tag != 257) continue;
      const int64_t v = type == 3 ? u16(e + 8) : type == 4 ? u32(e + 8) : -1;
      (tag == 256 ? *width : *height) = v;
    }
    return *width >= 0 && *height >= 0;
  }
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') {
    // Netpbm: whitespace-separated tokens after the magic, '#' comments to the end of the line.
    size_t i = 2;
    int64_t v[2];
    for (int64_t& value : v) {
      while (i < b.size() && (std::isspace(static_cast<unsigned char>(b[i])) || b[i] == '#')) {
        if (b[i] == '#') {
          while (i < b.size() && b[i] != '\n') ++i;
        } else {
          ++i;
        }
      }
      const size_t start = i;
      while (i < b.size() && std::isdigit(static_cast<unsigned char>(b[i])) && i - start < 12) ++i;
      if (i == start || !ParseInt64(b.substr(start, i - start), &value)) return false;
    }
    *width = v[0];
    *height = v[1];
    return true;
  }
  return false;
}

// Decodes from memory: imread would print codec warnings and return empty for many failures.
cv::Mat DecodeBytes(const std::string& bytes, const std::string& path, int flags,
                    int64_t max_pixels) {
  if (bytes.empty()) throw InputError(path, "image file is empty");
  // The size the header claims is checked before decoding: a small file may claim a huge image,
  // and the decoder would allocate all of it.
  int64_t w = 0, h = 0;
  if (!HeaderSize(bytes, &w, &h)) {
    throw InputError(path, "not an image mvrecon reads (PNG, JPEG, BMP, TIFF, PBM/PGM/PPM)");
  }
  // w * h in 64 bits can overflow (a PNG header holds two 32-bit sizes, a PBM header any digits):
  // compared by division.
  if (max_pixels > 0 && w > 0 && h > 0 && w > max_pixels / h) {
    throw InputError(path, 0, "size",
                     fmt::format("the header claims {} x {} pixels, over the limit of {} "
                                 "pixels (max_image_pixels); image not read",
                                 w, h, max_pixels));
  }
  // libjpeg fills a cut-off file's missing rows with grey and only warns on stderr: the edge
  // between real and filled rows would give keypoints of nothing in the scene.
  if (static_cast<uint8_t>(bytes[0]) == 0xFF && !ScanJpeg(bytes).has_eoi) {
    throw InputError(path, 0, "data",
                     fmt::format("truncated JPEG: no end-of-image marker in its {} bytes "
                                 "(a cut-off copy or download?); image not read",
                                 bytes.size()));
  }
  cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
  cv::Mat img;
  try {
    img = cv::imdecode(buf, flags);
  } catch (const cv::Exception& e) {
    throw InputError(path, std::string("cannot decode image: ") + e.what());
  }
  if (img.empty()) throw InputError(path, "cannot decode image (corrupt or unsupported format)");
  return img;
}

cv::Mat Decode(const std::string& path, int flags, int64_t max_pixels) {
  if (!std::filesystem::exists(path)) throw InputError(path, "image file does not exist");
  return DecodeBytes(ReadFileToString(path), path, flags, max_pixels);
}

int ChannelFlags(int channels) {
  MVR_CHECK(channels == 0 || channels == 1 || channels == 3);
  if (channels == 0) return cv::IMREAD_ANYCOLOR;
  return channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR;
}

// OpenCV's decoded image as 8-bit grey or RGB.
BitmapU8 ToBitmap(cv::Mat img) {
  if (img.depth() != CV_8U) {
    cv::Mat tmp;
    img.convertTo(tmp, CV_8U, img.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
    img = tmp;
  }
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2RGB);
  BitmapU8 out(img.cols, img.rows, img.channels());
  for (int r = 0; r < img.rows; ++r) {
    std::memcpy(out.Row(r), img.ptr(r), static_cast<size_t>(img.cols) * img.channels());
  }
  return out;
}

std::string EncodeExt(const std::string& path) {
  std::string ext = ToLower(std::filesystem::path(path).extension().string());
  if (ext.empty()) ext = ".png";
  return ext;
}

}  // namespace

BitmapU8 ReadBitmap(const std::string& path, int channels, int64_t max_pixels) {
  return ToBitmap(Decode(path, ChannelFlags(channels), max_pixels));
}

BitmapU8 DecodeBitmap(const std::string& bytes, const std::string& path, int channels,
                      int64_t max_pixels) {
  return ToBitmap(DecodeBytes(bytes, path, ChannelFlags(channels), max_pixels));
}

void ReadBitmapSize(const std::string& path, int* width, int* height) {
  // OpenCV 4.6 has no header-only query; decoding at reduced size keeps this cheap for JPEG.
  const BitmapU8 img = ReadBitmap(path, 1);
  *width = img.width;
  *height = img.height;
}

std::string EncodeBitmap(const BitmapU8& image, const std::string& extension, int jpeg_quality) {
  MVR_CHECK(image.channels == 1 || image.channels == 3 || image.channels == 4);
  MVR_CHECK(jpeg_quality >= 0 && jpeg_quality <= 100);
  const int type = CV_8UC(image.channels);
  cv::Mat m(image.height, image.width, type, const_cast<uint8_t*>(image.data.data()));
  cv::Mat bgr;
  if (image.channels == 3) {
    cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  } else if (image.channels == 4) {
    cv::cvtColor(m, bgr, cv::COLOR_RGBA2BGRA);
  } else {
    bgr = m;
  }
  std::vector<uchar> buf;
  const std::string ext = EncodeExt("x" + extension);
  std::vector<int> params;
  if (ext == ".jpg" || ext == ".jpeg") params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  if (!cv::imencode(ext, bgr, buf, params)) {
    throw Error("cannot encode an image as " + extension);
  }
  return std::string(reinterpret_cast<const char*>(buf.data()), buf.size());
}

BitmapU8 ResizeBitmap(const BitmapU8& image, int width, int height) {
  MVR_CHECK(width > 0 && height > 0 && !image.empty());
  if (width == image.width && height == image.height) return image;
  cv::Mat m(image.height, image.width, CV_8UC(image.channels),
            const_cast<uint8_t*>(image.data.data()));
  BitmapU8 out(width, height, image.channels);
  cv::Mat dst(height, width, CV_8UC(image.channels), out.data.data());
  const bool smaller = width < image.width && height < image.height;
  cv::resize(m, dst, dst.size(), 0, 0, smaller ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

void WriteBitmap(const std::string& path, const BitmapU8& image) {
  std::string bytes;
  try {
    bytes = EncodeBitmap(image, EncodeExt(path));
  } catch (const Error&) {
    throw Error(path + ": cannot encode image");
  }
  WriteFileAtomic(path, [&](std::ostream& out) { out.write(bytes.data(), bytes.size()); });
}

void WriteBitmap16(const std::string& path, const Bitmap<uint16_t>& image) {
  MVR_CHECK(image.channels == 1);
  cv::Mat m(image.height, image.width, CV_16UC1, const_cast<uint16_t*>(image.data.data()));
  std::vector<uchar> buf;
  if (!cv::imencode(".png", m, buf)) throw Error(path + ": cannot encode image");
  WriteFileAtomic(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(buf.data()), buf.size());
  });
}

Bitmap<uint16_t> ReadBitmap16(const std::string& path) {
  cv::Mat img = Decode(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE, kDefaultMaxImagePixels);
  if (img.depth() != CV_16U) img.convertTo(img, CV_16U);
  Bitmap<uint16_t> out(img.cols, img.rows, 1);
  for (int r = 0; r < img.rows; ++r) std::memcpy(out.Row(r), img.ptr(r), img.cols * 2);
  return out;
}

}  // namespace mvr
