// Checks of a rendered scene folder that read only its files (images, gt/, manifest.json), shared
// by the unit tests (smoke, tiny scenes) and the accuracy tests (the whole suite).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/bitmap.h"
#include "mvr/core/reconstruction.h"
#include "mvr/synth/mesh.h"

namespace mvr::test {

struct ProjectionCheck {
  size_t num_points = 0;
  size_t num_observations = 0;
  double max_error_px = 0.0;
  double mean_track_length = 0.0;
};
// Re-projects every gt/points3D.txt point through the true cameras and compares with its
// observations in gt/images.txt.
ProjectionCheck CheckProjections(const std::string& dir);

// Unprojects `samples` pixels (with finite depth) of each listed image through its depth map and
// returns the largest distance to the nearest triangle of gt/mesh.ply, relative to the depth
// (metres per metre of depth).
double MaxUnprojectionDistance(const std::string& dir, const std::vector<int>& image_indices,
                               int samples, uint64_t seed, double* max_abs_distance = nullptr);

struct PhotometricCheck {
  size_t covisible = 0;          // pixels of image a whose surface point image b sees
  double mean_abs_error = 0.0;   // 8-bit units, over channels and co-visible pixels
  double fraction_within = 0.0;  // fraction of co-visible pixels with error < 20 (all channels)
};
// Warps image b into image a with a's depth and the true poses (bilinear in b). A point counts
// as co-visible when b's depth at its projection agrees with its z in b (within 1 %). Pixels
// within 2 px of a depth discontinuity in a are skipped.
PhotometricCheck WarpCompare(const std::string& dir, int a, int b,
                             const Reconstruction* model_override = nullptr);

struct StereoCheck {
  size_t num_pairs = 0;
  size_t checked = 0;               // non-occluded left pixels
  double max_relative_error = 0.0;  // |d - fx B / Z| / d over all pixels with a surface
  double max_row_error = 0.0;       // |y_right - y_left| (px) of the re-projected points
  double max_column_error = 0.0;    // |x_right - (x_left - d)| (px)
  double max_disparity = 0.0;
  double mean_abs_color_error = 0.0;  // left pixel vs right image at x - d (bilinear), 8-bit
};
// Checks stereo_pairs.txt, gt/disparity and gt/nonocc against the depth maps and the true poses.
StereoCheck CheckStereoPairs(const std::string& dir);

// Fraction of the vertices of gt/object_mesh.ply, over all images where they project inside,
// that fall on (or within 1 px of) mask pixels; and the fraction of mask pixels in the images.
double MaskCoverageOfObjectVertices(const std::string& dir, double* mask_fraction = nullptr);

// Distance from p to the nearest triangle of the mesh (brute force over all triangles).
double NearestTriangleDistance(const TriangleMesh& mesh, const Eigen::Vector3d& p);

std::string ImageName(const std::string& dir, int index);  // from manifest.json
std::string ReadManifestText(const std::string& dir);

}  // namespace mvr::test
