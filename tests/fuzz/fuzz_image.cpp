// Image decoding through the project's loader (DecodeBitmap: PNG, JPEG, BMP, TIFF, PBM/PGM/PPM)
// with a pixel limit, as features.max_image_pixels sets it: a header that claims more (a PNG of
// 60000 x 60000) must be refused before decoding, which -malloc_limit_mb checks (an allocation
// of what the header claims is reported as a crash).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/io/bitmap_io.h"

namespace {
// Large enough for every seed, small enough that a decode past the check stands out.
constexpr int64_t kFuzzMaxPixels = 1 << 20;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const std::string path = "images/fuzz.png";
  // As stored, grey or RGB: one decode per input (the size picks which).
  const int channels = size % 3 == 0 ? 0 : size % 3 == 1 ? 1 : 3;
  try {
    const mvr::BitmapU8 img = mvr::DecodeBitmap(bytes, path, channels, kFuzzMaxPixels);
    if (static_cast<int64_t>(img.width) * img.height > kFuzzMaxPixels) {
      std::fprintf(stderr, "fuzz: decoded %d x %d pixels, over the limit\n", img.width, img.height);
      std::abort();
    }
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, path);
  }
  return 0;
}
