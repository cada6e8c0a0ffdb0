#include "mvr/io/pfm.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace {

// Reads one whitespace-delimited header token.
std::string HeaderToken(std::istream& in) {
  std::string token;
  char c;
  while (in.get(c) && std::isspace(static_cast<unsigned char>(c))) {
  }
  if (!in) return token;
  token.push_back(c);
  while (in.get(c) && !std::isspace(static_cast<unsigned char>(c))) token.push_back(c);
  return token;  // the single whitespace after the token has been consumed
}

}  // namespace

BitmapF ReadPfm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open file");
  const std::string magic = HeaderToken(in);
  int channels;
  if (magic == "Pf") {
    channels = 1;
  } else if (magic == "PF") {
    channels = 3;
  } else {
    throw InputError(path, 1, "magic",
                     "not a PFM file (expected 'Pf' or 'PF', got '" + magic + "')");
  }
  int64_t w, h;
  double scale;
  const std::string ws = HeaderToken(in), hs = HeaderToken(in), ss = HeaderToken(in);
  if (!ParseInt64(ws, &w) || w <= 0 || w > (1 << 20))
    throw InputError(path, 2, "width", "bad width '" + ws + "'");
  if (!ParseInt64(hs, &h) || h <= 0 || h > (1 << 20))
    throw InputError(path, 2, "height", "bad height '" + hs + "'");
  // The scale's sign gives the byte order: nan, inf and 0 have no sign to read.
  if (!ParseDouble(ss, &scale) || scale == 0.0 || !std::isfinite(scale)) {
    throw InputError(path, 3, "scale",
                     "bad scale '" + ss +
                         "' (a finite non-zero number: < 0 little-endian, > 0 "
                         "big-endian)");
  }
  const bool little = scale < 0;
  // The data must be in the file before its size is allocated.
  {
    const auto data_start = in.tellg();
    in.seekg(0, std::ios::end);
    const uint64_t bytes = static_cast<uint64_t>(in.tellg() - data_start);
    in.seekg(data_start);
    const uint64_t need = static_cast<uint64_t>(w) * static_cast<uint64_t>(h) * channels * 4;
    if (need > bytes) {
      throw InputError(path, 0, "data",
                       "the header claims " + std::to_string(w) + " x " + std::to_string(h) +
                           " x " + std::to_string(channels) + " floats (" + std::to_string(need) +
                           " bytes), the file has " + std::to_string(bytes) +
                           " bytes of data (truncated or corrupt)");
    }
  }
  BitmapF image(static_cast<int>(w), static_cast<int>(h), channels);
  const size_t row_floats = static_cast<size_t>(w) * channels;
  for (int64_t r = 0; r < h; ++r) {
    // PFM rows run bottom to top.
    float* row = image.Row(static_cast<int>(h - 1 - r));
    in.read(reinterpret_cast<char*>(row), row_floats * sizeof(float));
    if (static_cast<size_t>(in.gcount()) != row_floats * sizeof(float)) {
      throw InputError(
          path, 0, "data",
          "file is truncated: expected " + std::to_string(w * h * channels) + " floats");
    }
    if (!little) {
      for (size_t i = 0; i < row_floats; ++i) {
        uint32_t u;
        std::memcpy(&u, &row[i], 4);
        u = __builtin_bswap32(u);
        std::memcpy(&row[i], &u, 4);
      }
    }
  }
  return image;
}

void WritePfm(const std::string& path, const BitmapF& image) {
  MVR_CHECK_MSG(image.channels == 1 || image.channels == 3, "PFM holds 1 or 3 channels");
  WriteFileAtomic(path, [&](std::ostream& out) {
    out << (image.channels == 1 ? "Pf" : "PF") << "\n"
        << image.width << " " << image.height << "\n-1\n";
    for (int r = image.height - 1; r >= 0; --r) {
      out.write(reinterpret_cast<const char*>(image.Row(r)),
                static_cast<std::streamsize>(image.width) * image.channels * sizeof(float));
    }
  });
}

}  // namespace mvr
