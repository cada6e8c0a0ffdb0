// The features stage's controller: reads the workspace's images, extracts each image's features
// in memory (features/extraction.h), threads across images, and writes one feature file per image
// (WS/features/NAME.feat, io/feature_file.h), optionally COLMAP's text feature files and a debug
// picture. A corrupt or unreadable image is logged by name and skipped; the run goes on. A feature
// file that cannot be written ends the stage with an error (the next run does the stage again).
#pragma once

#include <set>
#include <string>
#include <vector>

#include "mvr/dist/communicator.h"
#include "mvr/features/extraction.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/pipeline/workspace.h"

namespace mvr {

struct FeatureExtractionOptions {
  FeatureOptions features;        // per image (its num_threads is ignored: 1 per image)
  std::string export_colmap_dir;  // if set: DIR/NAME.txt in COLMAP's text format
  std::string debug_image;        // if set: NAME of an image to draw (Workspace::FeatureDebugPath)
  int num_threads = -1;           // across images; <= 0: all hardware threads
  // An image whose header claims more pixels is skipped, before decoding; <= 0: no limit.
  int64_t max_image_pixels = kDefaultMaxImagePixels;
  // Images whose feature file a killed run of the same options and images finished: kept as they
  // are (touched, so that the stage records them), not extracted again. Not with
  // export_colmap_dir (whose files are outside the workspace); the debug image is always drawn.
  std::set<std::string> finished_images;
  void Check() const;
};

struct ImageFeatureResult {
  std::string name;
  bool success = false;
  std::string error;          // why it failed
  bool write_failed = false;  // its output could not be written (not a bad image)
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

// Every image of ws.ImagesDir() (ListImageFiles) to WS/features/NAME.feat. Throws InputError when
// the image folder does not exist, and Error (naming the first file) when any image's output
// could not be written: an image that cannot be read is skipped, an output that cannot be
// written fails the stage.
// Distributed (communicator with several ranks; every rank calls it): rank r extracts the images
// r, r + size, r + 2 size, ... of the sorted list; rank 0 returns the report of every image (the
// others their own images' and never throw for a write failure, which rank 0 reports).
FeatureExtractionReport ExtractWorkspaceFeatures(const Workspace& ws,
                                                 const FeatureExtractionOptions& options,
                                                 const Communicator* communicator = nullptr);

}  // namespace mvr
