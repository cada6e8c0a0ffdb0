#include "mvr/io/exif.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#include <exiv2/exiv2.hpp>
#pragma GCC diagnostic pop

namespace mvr {
namespace {

// The value of an EXIF key as a double (rationals divided out), or 0 when absent or not finite.
double Number(const Exiv2::ExifData& data, const char* key) {
  const auto it = data.findKey(Exiv2::ExifKey(key));
  if (it == data.end() || it->count() == 0) return 0.0;
  const Exiv2::Rational r = it->toRational(0);
  const double v =
      r.second != 0 ? static_cast<double>(r.first) / r.second : static_cast<double>(it->toFloat(0));
  return std::isfinite(v) ? v : 0.0;
}

// A count or code that must fit an int (image sizes, enumerations): 0, "absent", when it is
// negative, fractional or too large. A LONG tag may hold up to 2^32 - 1, and converting a double
// beyond int's range is undefined.
int SmallCount(double v) {
  return v >= 0 && v <= 1e9 && v == std::floor(v) ? static_cast<int>(v) : 0;
}

std::string Text(const Exiv2::ExifData& data, const char* key) {
  const auto it = data.findKey(Exiv2::ExifKey(key));
  if (it == data.end()) return "";
  std::string s = it->toString();
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

}  // namespace

ExifCamera ReadExifCamera(const std::string& path, std::string* why) {
  ExifCamera e;
  try {
    Exiv2::LogMsg::setLevel(Exiv2::LogMsg::mute);  // problems come back as the reason
    auto image = Exiv2::ImageFactory::open(path);
    if (!image.get()) {
      if (why) *why = "not an image file libexiv2 knows";
      return e;
    }
    image->readMetadata();
    const Exiv2::ExifData& data = image->exifData();
    if (data.empty()) {
      if (why) *why = "no EXIF";
      return e;
    }
    e.available = true;
    e.make = Text(data, "Exif.Image.Make");
    e.model = Text(data, "Exif.Image.Model");
    e.focal_length_mm = Number(data, "Exif.Photo.FocalLength");
    e.focal_length_35mm = Number(data, "Exif.Photo.FocalLengthIn35mmFilm");
    e.focal_plane_x_resolution = Number(data, "Exif.Photo.FocalPlaneXResolution");
    const int unit = SmallCount(Number(data, "Exif.Photo.FocalPlaneResolutionUnit"));
    e.focal_plane_unit_mm = unit == 2 ? 25.4 : unit == 3 ? 10.0 : unit == 4 ? 1.0 : 0.0;
    e.exif_width = SmallCount(Number(data, "Exif.Photo.PixelXDimension"));
    e.exif_height = SmallCount(Number(data, "Exif.Photo.PixelYDimension"));
    const int orientation = SmallCount(Number(data, "Exif.Image.Orientation"));
    e.orientation = orientation >= 1 && orientation <= 8 ? orientation : 1;
  } catch (const std::exception& ex) {
    if (why) *why = fmt::format("unreadable EXIF: {}", ex.what());
    return ExifCamera{};
  }
  return e;
}

double ExifFocalLengthPixels(const ExifCamera& exif, int width, int height, std::string* warning) {
  if (!exif.available || width <= 0 || height <= 0) return 0.0;
  const double long_side = std::max(width, height);
  // Plausible focal lengths: a field of view between ~1 and ~150 degrees.
  auto plausible = [&](double f) { return f > 0.15 * long_side && f < 100 * long_side; };
  double from_35mm = 0, from_sensor = 0;
  if (exif.focal_length_35mm > 0) from_35mm = exif.focal_length_35mm / 36.0 * long_side;
  if (exif.focal_length_mm > 0 && exif.focal_plane_x_resolution > 0 &&
      exif.focal_plane_unit_mm > 0) {
    // Pixels per mm on the sensor at the EXIF size, rescaled to this image's size (images are
    // often downscaled after capture; the EXIF keeps the original resolution).
    double scale = 1.0;
    if (exif.exif_width > 0 && exif.exif_height > 0) {
      scale = long_side / std::max(exif.exif_width, exif.exif_height);
    }
    from_sensor =
        exif.focal_length_mm * exif.focal_plane_x_resolution / exif.focal_plane_unit_mm * scale;
  }
  if (!plausible(from_35mm)) from_35mm = 0;
  if (!plausible(from_sensor)) from_sensor = 0;
  if (from_35mm > 0 && from_sensor > 0 &&
      std::abs(from_35mm - from_sensor) > 0.2 * std::max(from_35mm, from_sensor)) {
    if (warning) {
      *warning = fmt::format(
          "contradictory EXIF: the 35 mm equivalent gives a focal length of {:.0f} px, the "
          "focal length and sensor resolution {:.0f} px; using the 35 mm equivalent",
          from_35mm, from_sensor);
    }
  }
  return from_35mm > 0 ? from_35mm : from_sensor;
}

}  // namespace mvr
