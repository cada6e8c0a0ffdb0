#include "mvr/io/bitmap_io.h"

#include <gtest/gtest.h>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(BitmapIo, PngRoundTripKeepsRgbOrder) {
  test::TempDir dir;
  BitmapU8 img(4, 3, 3);
  img(0, 0, 0) = 255;  // red top-left
  img(3, 2, 2) = 200;  // blue bottom-right
  WriteBitmap(dir.File("a.png"), img);
  const BitmapU8 back = ReadBitmap(dir.File("a.png"), 3);
  EXPECT_EQ(back.data, img.data);
  const BitmapU8 grey = ReadBitmap(dir.File("a.png"), 1);
  EXPECT_EQ(grey.channels, 1);
  EXPECT_GT(grey(0, 0), 50);  // red has a luminance of ~76
  Bitmap<uint16_t> deep(3, 2, 1);
  deep(2, 1) = 60000;
  WriteBitmap16(dir.File("d.png"), deep);
  EXPECT_EQ(ReadBitmap16(dir.File("d.png")).data, deep.data);
}

TEST(BitmapIo, CorruptOrMissingImagesAreNamed) {
  test::TempDir dir;
  WriteStringAtomic(dir.File("bad.png"), "\x89PNG\r\n\x1a\n garbage");
  WriteStringAtomic(dir.File("empty.jpg"), "");
  for (const char* f : {"bad.png", "empty.jpg", "missing.png"}) {
    try {
      ReadBitmap(dir.File(f));
      ADD_FAILURE() << f;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace mvr
