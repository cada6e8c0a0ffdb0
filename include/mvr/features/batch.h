// Feature extraction over a folder of images: threads across images, one feature file per image
// in the workspace (io/feature_file.h), optionally COLMAP's text feature files, a debug picture.
// A corrupt or unreadable image is logged by name and skipped; the run goes on.
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/features.h"
#include "mvr/features/extraction.h"

namespace mvr {

struct FeatureExtractionOptions {
  FeatureOptions features;        // per image (its num_threads is ignored: 1 per image)
  std::string images_dir;         // input images (png, jpg, jpeg, bmp, tif, tiff, pgm, ppm)
  std::string workspace;          // writes WORKSPACE/features/NAME.feat
  std::string export_colmap_dir;  // if set: DIR/NAME.txt in COLMAP's text format
  std::string debug_image;        // if set: NAME of an image to draw, features/debug/NAME.png
  int num_threads = -1;           // across images; <= 0: all hardware threads
  void Check() const;
};

struct ImageFeatureResult {
  std::string name;
  bool success = false;
  std::string error;  // why it failed
  int num_keypoints = 0;
  double seconds = 0.0;  // extraction time (without reading and writing)
};

struct FeatureExtractionReport {
  std::vector<ImageFeatureResult> images;  // in name order
  int num_succeeded = 0;
  int num_failed = 0;
  size_t num_keypoints = 0;
  double seconds = 0.0;  // wall time of the whole run
  std::string Summary() const;
};

FeatureExtractionReport ExtractFeaturesFromFolder(const FeatureExtractionOptions& options);

// Image files below dir (recursively), as names relative to dir, sorted.
std::vector<std::string> ListImageFiles(const std::string& dir);

// COLMAP's text feature file: "N 128", then "X Y SCALE ORIENTATION D1 ... D128" per keypoint
// (x, y in COLMAP's pixel convention, orientation in radians as COLMAP stores it; descriptors in
// the UBC layout COLMAP keeps in its database). `colmap feature_importer --import_path DIR`
// reads DIR/NAME.txt for the image NAME.
void WriteColmapFeatureText(const std::string& path, const FeatureSet& features);
FeatureSet ReadColmapFeatureText(const std::string& path);  // throws InputError

// The image (grey or RGB) as RGB with every keypoint drawn: a circle of radius 3 * scale and a
// line from the centre along the orientation.
BitmapU8 DrawKeypoints(const BitmapU8& image, const std::vector<Keypoint>& keypoints);

}  // namespace mvr
