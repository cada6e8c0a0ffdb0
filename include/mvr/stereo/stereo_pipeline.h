// The stereo stage in memory: one rectified pair, or a pair of an SfM model rectified here, from
// images to disparity, depth and points; pairs chosen from a model. The stereo stage's controller
// (pipeline/stereo_controller.h) reads the workspace and writes, per pair, a folder holding
//   disparity.pfm   disparity of the left view (COLMAP-style top-left origin in memory, invalid
//                   pixels NaN), disparity.png its colour map;
//   depth.pfm       z-depth (when the calibration is known), depth.png its colour map;
//   points.ply      the coloured points of the valid depths (when the calibration is known);
//   stereo.json     method, disparity range, compute_ms (matching only, no image loading), the
//                   SGM timings and memory, coverage, calibration.
// A workspace also gets stereo/fused.ply (all pairs fused) and stereo/stereo.json (all pairs).
#pragma once

#include <string>
#include <vector>

#include "mvr/core/bitmap.h"
#include "mvr/core/reconstruction.h"
#include "mvr/eval/stereo_metrics.h"
#include "mvr/io/ply.h"
#include "mvr/stereo/fusion.h"
#include "mvr/stereo/rectification.h"
#include "mvr/stereo/stereo_matcher.h"

namespace mvr {

struct StereoPairOptions {
  StereoMatchOptions match;
  StereoCalibration calibration;  // focal and baseline known: depth and points are written
  int point_stride = 1;           // points.ply: every stride-th pixel in x and y
  bool write_point_cloud = true;
  void Check() const;
};

struct StereoPairSummary {
  std::string name;  // LEFTSTEM_RIGHTSTEM
  std::string left_path, right_path, output_dir;
  bool success = false;
  std::string error;
  int width = 0, height = 0;
  bool rectified = false;         // rectified here (from the poses) rather than given so
  bool range_from_scene = false;  // disparity range from the scene's 3-D points
  size_t range_points = 0;
  StereoMatchStats stats;
  StereoCalibration calibration;
  bool has_depth = false;
  Rigid3d left_from_world;  // has_depth: the pose of the depth map's (rectified) left view
  size_t num_points = 0;    // points.ply
  // Against the true disparity of the left view (given rectified pairs whose input has one),
  // scored on the disparity in memory; truth_error says why a pair with a truth file was not.
  bool scored = false;
  DisparityMetrics truth;
  std::string truth_error;
};

// What a pair gives in memory: the disparity of the left view, and with a known calibration its
// depth and points. The stereo stage's controller (pipeline/stereo_controller.h) writes them.
struct StereoPairProducts {
  BitmapF disparity;                         // COLMAP-style top-left origin, invalid pixels NaN
  BitmapU8 colour;                           // the (rectified) left image
  BitmapU8 left_rectified, right_rectified;  // when rectified here (summary.rectified)
  BitmapF depth;                             // z-depth when summary.has_depth
  bool has_points = false;                   // has_depth and options.write_point_cloud
  PlyData points;                            // the coloured points of the valid depths
  StereoCalibration calibration;
  Rigid3d left_from_world;
};

// Matches a rectified pair: the two must have one size (InputError naming summary->left_path and
// summary->right_path otherwise); an unknown principal point of a valid calibration is the image
// centre. Fills the summary's size, stats, calibration, depth and point counts (not success).
StereoPairProducts ComputeStereoPair(const BitmapU8& left, const BitmapU8& right,
                                     const StereoPairOptions& options, StereoPairSummary* summary);

struct StereoWorkspaceOptions {
  StereoMatchOptions match;      // its disparity range is the fallback
  bool range_from_scene = true;  // disparity range from the model's points where it has them
  DisparityRangeOptions range;
  RectificationOptions rectification;
  // Pairs of an SfM model (no stereo_pairs.txt): each image with its best partner.
  int max_pairs = 0;  // 0 = no limit
  int min_shared_points = 30;
  double min_triangulation_angle_deg = 2;
  double max_triangulation_angle_deg = 40;
  double max_view_angle_deg = 45;  // between the viewing directions
  FusionOptions fusion;
  bool fuse = true;
  int point_stride = 1;
  void Check() const;
};

// Pairs of an SfM model: each registered image with its best partner (most shared points among
// those with a usable triangulation angle and a similar viewing direction), best first, at most
// options.max_pairs.
struct StereoPairChoice {
  image_t image_id1, image_id2;
  double score;  // shared points
};
std::vector<StereoPairChoice> SelectStereoPairs(const Reconstruction& model,
                                                const StereoWorkspaceOptions& options);

// One pair of images of `model` (by name), in memory. given_rectified: the images are a
// rectified pair (stereo_pairs.txt; `baseline` as given there, 0 = from the poses), with depth
// when both have poses in the model; else both must be registered and are rectified here. The
// disparity range comes from the model's points where options.range_from_scene allows it.
// `matcher` keeps its buffers across pairs. Throws when the pair cannot be matched.
StereoPairProducts ComputeModelStereoPair(const Reconstruction& model, const std::string& left_name,
                                          const std::string& right_name, BitmapU8 left,
                                          BitmapU8 right, bool given_rectified, double baseline,
                                          const StereoWorkspaceOptions& options,
                                          StereoMatcher* matcher, StereoPairSummary* summary);

}  // namespace mvr
