#include "mvr/io/bitmap_io.h"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace {

cv::Mat Decode(const std::string& path, int flags) {
  if (!std::filesystem::exists(path)) throw InputError(path, "image file does not exist");
  // Decode from memory: imread would print codec warnings and return empty for many failures.
  const std::string bytes = ReadFileToString(path);
  if (bytes.empty()) throw InputError(path, "image file is empty");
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

std::string EncodeExt(const std::string& path) {
  std::string ext = ToLower(std::filesystem::path(path).extension().string());
  if (ext.empty()) ext = ".png";
  return ext;
}

}  // namespace

BitmapU8 ReadBitmap(const std::string& path, int channels) {
  MVR_CHECK(channels == 0 || channels == 1 || channels == 3);
  int flags = channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR;
  if (channels == 0) flags = cv::IMREAD_ANYCOLOR;
  cv::Mat img = Decode(path, flags);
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

void ReadBitmapSize(const std::string& path, int* width, int* height) {
  // OpenCV 4.6 has no header-only query; decoding at reduced size keeps this cheap for JPEG.
  const BitmapU8 img = ReadBitmap(path, 1);
  *width = img.width;
  *height = img.height;
}

void WriteBitmap(const std::string& path, const BitmapU8& image) {
  MVR_CHECK(image.channels == 1 || image.channels == 3 || image.channels == 4);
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
  if (!cv::imencode(EncodeExt(path), bgr, buf)) throw Error(path + ": cannot encode image");
  WriteFileAtomic(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(buf.data()), buf.size());
  });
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
  cv::Mat img = Decode(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (img.depth() != CV_16U) img.convertTo(img, CV_16U);
  Bitmap<uint16_t> out(img.cols, img.rows, 1);
  for (int r = 0; r < img.rows; ++r) std::memcpy(out.Row(r), img.ptr(r), img.cols * 2);
  return out;
}

}  // namespace mvr
