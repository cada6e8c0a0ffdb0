#include "mvr/io/exif.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#include <exiv2/exiv2.hpp>
#pragma GCC diagnostic pop

#include "mvr/io/bitmap_io.h"
#include "test_support.h"

namespace mvr {
namespace {

// A small JPEG with the given EXIF entries (key -> value as EXIF text), in `dir`.
std::string JpegWithExif(const test::TempDir& dir, const std::string& name,
                         const std::vector<std::pair<std::string, std::string>>& entries) {
  const std::string path = dir.File(name);
  WriteBitmap(path, BitmapU8(64, 48, 3, 128));
  if (!entries.empty()) {
    auto image = Exiv2::ImageFactory::open(path);
    image->readMetadata();
    Exiv2::ExifData data;
    for (const auto& [key, value] : entries) data[key] = value;
    image->setExifData(data);
    image->writeMetadata();
  }
  return path;
}

TEST(Exif, FocalLengthFromThe35mmEquivalent) {
  const test::TempDir dir;
  const std::string path = JpegWithExif(dir, "a.jpg",
                                        {{"Exif.Image.Make", "NIKON"},
                                         {"Exif.Image.Model", "D3X"},
                                         {"Exif.Photo.FocalLength", "24/1"},
                                         {"Exif.Photo.FocalLengthIn35mmFilm", "24"},
                                         {"Exif.Image.Orientation", "6"}});
  std::string why;
  const ExifCamera e = ReadExifCamera(path, &why);
  ASSERT_TRUE(e.available) << why;
  EXPECT_EQ(e.make, "NIKON");
  EXPECT_EQ(e.model, "D3X");
  EXPECT_DOUBLE_EQ(e.focal_length_mm, 24.0);
  EXPECT_DOUBLE_EQ(e.focal_length_35mm, 24.0);
  EXPECT_EQ(e.orientation, 6);
  // 24 mm on a 36 mm wide frame, 1244 px wide: 829.3 px (at either orientation: the long side).
  EXPECT_NEAR(ExifFocalLengthPixels(e, 1244, 829), 24.0 / 36.0 * 1244, 1e-9);
  EXPECT_NEAR(ExifFocalLengthPixels(e, 829, 1244), 24.0 / 36.0 * 1244, 1e-9);
}

// A photo taken with the camera turned (EXIF orientation 6: the stored pixels must be turned 90
// degrees clockwise for display) is read upright, as the photographer saw it, so that features,
// masks and the focal length's long side all refer to the displayed image.
TEST(Exif, ImagesAreReadTurnedAsTheirOrientationSays) {
  const test::TempDir dir;
  BitmapU8 stored(64, 32, 3, 0);
  for (int y = 0; y < 8; ++y) {  // a bright block at the stored image's top left
    for (int x = 0; x < 8; ++x) {
      for (int c = 0; c < 3; ++c) stored(x, y, c) = 255;
    }
  }
  const std::string plain = dir.File("plain.jpg"), turned = dir.File("turned.jpg");
  WriteBitmap(plain, stored);
  WriteBitmap(turned, stored);
  {
    auto image = Exiv2::ImageFactory::open(turned);
    image->readMetadata();
    Exiv2::ExifData data;
    data["Exif.Image.Orientation"] = uint16_t(6);
    image->setExifData(data);
    image->writeMetadata();
  }
  const BitmapU8 a = ReadBitmap(plain, 3);
  EXPECT_EQ(a.width, 64);
  EXPECT_EQ(a.height, 32);
  EXPECT_GT(a(2, 2, 0), 200);
  const BitmapU8 b = ReadBitmap(turned, 3);
  ASSERT_EQ(b.width, 32);
  ASSERT_EQ(b.height, 64);
  // Turned clockwise, the stored top-left corner is the displayed top-right corner.
  EXPECT_GT(b(29, 2, 0), 200);
  EXPECT_LT(b(2, 2, 0), 60);
  EXPECT_LT(b(29, 61, 0), 60);
  const BitmapU8 grey = ReadBitmap(turned, 1);
  EXPECT_EQ(grey.width, 32);
  EXPECT_EQ(grey.height, 64);
  int w = 0, h = 0;
  ReadBitmapSize(turned, &w, &h);
  EXPECT_EQ(w, 32);
  EXPECT_EQ(h, 64);
  EXPECT_EQ(ReadExifCamera(turned).orientation, 6);
}

TEST(Exif, FocalLengthFromTheSensorResolutionRescaledToTheImage) {
  const test::TempDir dir;
  // 6048 px over 35.9 mm: 168.5 px/mm at the EXIF size; the image is at a fifth of it.
  const std::string path = JpegWithExif(dir, "b.jpg",
                                        {{"Exif.Photo.FocalLength", "24/1"},
                                         {"Exif.Photo.FocalPlaneXResolution", "6048000/35900"},
                                         {"Exif.Photo.FocalPlaneResolutionUnit", "4"},
                                         {"Exif.Photo.PixelXDimension", "6048"},
                                         {"Exif.Photo.PixelYDimension", "4032"}});
  const ExifCamera e = ReadExifCamera(path);
  ASSERT_TRUE(e.available);
  EXPECT_NEAR(ExifFocalLengthPixels(e, 1209, 806), 24.0 * 6048 / 35.9 * 1209 / 6048, 1e-6);
}

TEST(Exif, ContradictionsAreReportedAndAbsentOrImplausibleValuesGiveNothing) {
  const test::TempDir dir;
  const std::string both = JpegWithExif(dir, "c.jpg",
                                        {{"Exif.Photo.FocalLength", "50/1"},
                                         {"Exif.Photo.FocalLengthIn35mmFilm", "24"},
                                         {"Exif.Photo.FocalPlaneXResolution", "100/1"},
                                         {"Exif.Photo.FocalPlaneResolutionUnit", "4"}});
  std::string warning;
  const double f = ExifFocalLengthPixels(ReadExifCamera(both), 1000, 800, &warning);
  EXPECT_NEAR(f, 24.0 / 36.0 * 1000, 1e-9);
  EXPECT_NE(warning.find("contradictory EXIF"), std::string::npos) << warning;

  std::string why;
  const ExifCamera none = ReadExifCamera(JpegWithExif(dir, "d.jpg", {}), &why);
  EXPECT_FALSE(none.available);
  EXPECT_EQ(ExifFocalLengthPixels(none, 640, 480), 0.0);
  // A 35 mm equivalent of 2000 mm (a 1 degree field of view is the limit) is not believed.
  const ExifCamera odd =
      ReadExifCamera(JpegWithExif(dir, "e.jpg", {{"Exif.Photo.FocalLengthIn35mmFilm", "65000"}}));
  EXPECT_EQ(ExifFocalLengthPixels(odd, 640, 480), 0.0);
  // Not an image at all: no EXIF, a reason, no exception.
  const std::string text = dir.File("f.jpg");
  { std::ofstream(text) << "not a jpeg"; }
  EXPECT_FALSE(ReadExifCamera(text, &why).available);
  EXPECT_FALSE(why.empty());
}

// Sizes and codes beyond int (a LONG tag holds up to 2^32 - 1) or negative (an SRATIONAL) are
// absent, not wrapped: the sensor estimate is then not rescaled by a garbage size.
TEST(Exif, CountsBeyondIntOrNegativeAreAbsent) {
  const test::TempDir dir;
  Exiv2::ExifData data;
  const std::string path = dir.File("g.jpg");
  WriteBitmap(path, BitmapU8(64, 48, 3, 128));
  auto image = Exiv2::ImageFactory::open(path);
  image->readMetadata();
  data["Exif.Photo.FocalLength"] = Exiv2::Rational(24, 1);
  data["Exif.Photo.FocalPlaneXResolution"] = Exiv2::Rational(100, 1);
  data["Exif.Photo.FocalPlaneResolutionUnit"] = uint16_t(4);
  data["Exif.Photo.PixelXDimension"] = uint32_t(4000000000u);
  data["Exif.Photo.PixelYDimension"] = uint32_t(3000000000u);
  data["Exif.Image.Orientation"] = Exiv2::Rational(-6, 1);  // signed rational
  image->setExifData(data);
  image->writeMetadata();
  std::string why;
  const ExifCamera e = ReadExifCamera(path, &why);
  ASSERT_TRUE(e.available) << why;
  EXPECT_EQ(e.exif_width, 0);
  EXPECT_EQ(e.exif_height, 0);
  EXPECT_EQ(e.orientation, 1);
  EXPECT_DOUBLE_EQ(e.focal_plane_unit_mm, 1.0);
  // 24 mm at 100 px/mm, not rescaled by the claimed size.
  EXPECT_NEAR(ExifFocalLengthPixels(e, 3000, 2000), 2400.0, 1e-9);
}

}  // namespace
}  // namespace mvr
