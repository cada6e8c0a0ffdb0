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

// A PNG whose IHDR claims width x height; the rest of the file is one empty IDAT and IEND (CRCs
// are not checked before the size is).
std::string PngClaiming(uint32_t width, uint32_t height) {
  std::string b = "\x89PNG\r\n\x1a\n";
  auto be32 = [&](uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<char>((v >> s) & 0xFF));
  };
  be32(13);
  b += "IHDR";
  be32(width);
  be32(height);
  b += std::string("\x08\x02\x00\x00\x00", 5);
  be32(0);  // CRC
  be32(0);
  b += "IDAT";
  be32(0);
  be32(0);
  b += "IEND";
  be32(0);
  return b;
}

TEST(BitmapIo, HeaderClaimOverThePixelLimitIsRefusedBeforeDecoding) {
  test::TempDir dir;
  WriteStringAtomic(dir.File("huge.png"), PngClaiming(20000, 20000));
  try {
    ReadBitmap(dir.File("huge.png"), 1);
    ADD_FAILURE() << "a 20000 x 20000 header was decoded";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("huge.png"), std::string::npos) << what;
    EXPECT_NE(what.find("20000 x 20000"), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(kDefaultMaxImagePixels)), std::string::npos) << what;
  }
  // A 45 MP photo passes the default.
  EXPECT_LT(8192 * 5464, kDefaultMaxImagePixels);
}

TEST(BitmapIo, PixelLimitIsReadFromEveryFormatsHeaderAndCanBeRaised) {
  test::TempDir dir;
  BitmapU8 img(40, 30, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<uint8_t>(i * 7);
  for (const char* name : {"a.png", "a.jpg", "a.bmp", "a.tiff", "a.ppm"}) {
    WriteBitmap(dir.File(name), img);
    EXPECT_THROW(ReadBitmap(dir.File(name), 3, 40 * 30 - 1), InputError) << name;
    const BitmapU8 back = ReadBitmap(dir.File(name), 3, 40 * 30);
    EXPECT_EQ(back.width, 40) << name;
    EXPECT_EQ(back.height, 30) << name;
    EXPECT_EQ(ReadBitmap(dir.File(name), 3, 0).width, 40) << name;  // no limit
  }
}

// Found by fuzzing (tests/fuzz/fuzz_image.cpp): width x height of a PNG (two 32-bit sizes) or
// a PBM header (any digits) overflowed the 64-bit product the limit was compared with.
TEST(BitmapIo, HeaderSizesWhoseProductOverflowsAreRefused) {
  test::TempDir dir;
  const std::string ppm = "P6\n999999999999 999999999999\n255\n" + std::string(12, 'x');
  for (const std::string& bytes : {PngClaiming(0xFFFFFFFFu, 0xFFFFFFFFu), ppm}) {
    try {
      DecodeBitmap(bytes, "huge.img", 0, kDefaultMaxImagePixels);
      ADD_FAILURE() << "an overflowing header size was decoded";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "huge.img");
      EXPECT_EQ(e.field(), "size");
      EXPECT_NE(std::string(e.what()).find("over the limit"), std::string::npos) << e.what();
    }
  }
}

TEST(BitmapIo, DecodingBytesIsReadingTheFile) {
  test::TempDir dir;
  BitmapU8 img(9, 7, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<uint8_t>(i * 11);
  WriteBitmap(dir.File("a.png"), img);
  const std::string bytes = ReadFileToString(dir.File("a.png"));
  EXPECT_EQ(DecodeBitmap(bytes, "a.png", 3).data, ReadBitmap(dir.File("a.png"), 3).data);
  EXPECT_EQ(DecodeBitmap(bytes, "a.png", 1).data, ReadBitmap(dir.File("a.png"), 1).data);
  EXPECT_THROW(DecodeBitmap(bytes, "a.png", 3, 9 * 7 - 1), InputError);
  EXPECT_THROW(DecodeBitmap("", "empty.png"), InputError);
}

TEST(BitmapIo, TruncatedJpegIsRefusedByName) {
  test::TempDir dir;
  BitmapU8 img(64, 48, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<uint8_t>((i * 37) % 251);
  WriteBitmap(dir.File("full.jpg"), img);
  const std::string bytes = ReadFileToString(dir.File("full.jpg"));
  EXPECT_EQ(ReadBitmap(dir.File("full.jpg"), 1).height, 48);
  WriteStringAtomic(dir.File("cut.jpg"), bytes.substr(0, bytes.size() * 6 / 10));
  try {
    ReadBitmap(dir.File("cut.jpg"), 1);
    ADD_FAILURE() << "a cut-off JPEG was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cut.jpg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated JPEG"), std::string::npos) << e.what();
  }
  // Bytes after the end marker (as some cameras append) do not make a file truncated.
  WriteStringAtomic(dir.File("tail.jpg"), bytes + std::string(100, '\0'));
  EXPECT_EQ(ReadBitmap(dir.File("tail.jpg"), 1).width, 64);
}

}  // namespace
}  // namespace mvr
