// Camera metadata from an image file's EXIF (read with libexiv2): what a user's photos say about
// their intrinsics. The mapper turns it into a focal-length prior and groups images into
// cameras by make, model, size and focal length.
#pragma once

#include <string>
#include <vector>

namespace mvr {

struct ExifCamera {
  bool available = false;  // the file has EXIF at all
  std::string make, model;
  double focal_length_mm = 0;           // Exif.Photo.FocalLength; 0 = absent
  double focal_length_35mm = 0;         // Exif.Photo.FocalLengthIn35mmFilm; 0 = absent
  double focal_plane_x_resolution = 0;  // pixels per unit of the sensor, at the EXIF size
  double focal_plane_unit_mm = 0;       // the unit of that resolution in mm (25.4, 10, 1)
  int exif_width = 0, exif_height = 0;  // Exif.Photo.PixelX/YDimension, 0 = absent
  int orientation = 1;                  // Exif.Image.Orientation (1 = as stored)
};

// Reads the EXIF of an image file. A file without EXIF, or one whose EXIF cannot be parsed,
// gives available = false (with the reason in *why when given); never throws for its contents.
ExifCamera ReadExifCamera(const std::string& path, std::string* why = nullptr);

// The focal length in pixels of an image of width x height pixels, from its EXIF: the 35 mm
// equivalent (the long side of a 36 x 24 mm frame), else the focal length in mm over the sensor
// size given by the focal plane resolution (rescaled from the EXIF size to this one). 0 when
// neither is there or the values are implausible. Contradictions (the two estimates more than
// 20% apart) are reported in *warning; the 35 mm equivalent is used then.
double ExifFocalLengthPixels(const ExifCamera& exif, int width, int height,
                             std::string* warning = nullptr);

}  // namespace mvr
