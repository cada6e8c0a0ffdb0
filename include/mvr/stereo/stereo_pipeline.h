// The stereo stage: one rectified pair, or all pairs of a workspace, from image files to the output
// folders. Each pair's folder holds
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
  size_t num_points = 0;  // points.ply
};

// Matches a rectified pair of image files and writes out_dir (see above). Throws InputError when
// an image cannot be read or the two differ in size (the message names both files).
StereoPairSummary RunStereoPair(const std::string& left_path, const std::string& right_path,
                                const std::string& out_dir, const StereoPairOptions& options);

// Writes a pair's output folder from its results (images, depth, points; not stereo.json);
// `colour` is the (rectified) left image. Sets summary->output_dir.
void WriteStereoPairOutputs(const std::string& out_dir, const BitmapF& disparity,
                            const BitmapU8& colour, const StereoPairOptions& options,
                            const Rigid3d& left_from_world, StereoPairSummary* summary,
                            BitmapF* depth_out = nullptr);
// Writes summary.output_dir/stereo.json. Called once the summary is final (success set), so the
// file never says a pair failed that succeeded.
void WriteStereoPairSummary(const StereoPairSummary& summary);

// "LEFT RIGHT [BASELINE]" lines; '#' comments and empty lines are skipped. Throws InputError
// naming the file and line.
struct StereoPairEntry {
  std::string left, right;
  double baseline = 0;  // 0 = unknown
};
std::vector<StereoPairEntry> ReadStereoPairs(const std::string& path);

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

struct StereoWorkspaceSummary {
  std::string model_dir;     // where the cameras came from ("" if none)
  bool given_pairs = false;  // stereo_pairs.txt (rectified) rather than pairs of the model
  std::vector<StereoPairSummary> pairs;
  size_t num_failed = 0;
  FusionSummary fusion;
  std::string fused_path;
  double total_ms = 0;
};

// Runs every pair of the workspace WS: WS/stereo_pairs.txt (rectified pairs, images in WS/images/,
// cameras from WS/gt/ or WS/sparse/) or, without it, neighbouring pairs of the SfM model in
// WS/sparse/ (rectified here). Writes WS/stereo/<pair>/..., WS/stereo/fused.ply and
// WS/stereo/stereo.json. A pair that fails is reported and skipped. Throws InputError if the
// workspace has neither pairs nor a model.
StereoWorkspaceSummary RunStereoWorkspace(const std::string& workspace,
                                          const StereoWorkspaceOptions& options);

// Where RunStereoWorkspace reads and writes, for workspaces whose input lives elsewhere.
struct StereoWorkspaceLayout {
  std::string images_dir;         // WS/images
  std::string stereo_pairs_path;  // WS/stereo_pairs.txt (may not exist)
  std::string gt_dir;             // WS/gt (cameras of given pairs; may not exist)
  std::string sparse_dir;         // WS/sparse (the SfM model, or sparse/0)
  std::string output_dir;         // WS/stereo
  static StereoWorkspaceLayout Below(const std::string& workspace);
};
StereoWorkspaceSummary RunStereoWorkspace(const StereoWorkspaceLayout& layout,
                                          const StereoWorkspaceOptions& options);

std::string StereoPairSummaryToJson(const StereoPairSummary& summary);
std::string StereoWorkspaceSummaryToJson(const StereoWorkspaceSummary& summary);

}  // namespace mvr
