// The interactive 3-D view of report.html and the per-image table: the SfM model (with its
// alignment to the ground truth), the fused stereo cloud and the hull mesh, drawn in the browser
// by Debian's three.js, which is inlined so that the page stays one self-contained file.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "mvr/core/reconstruction.h"
#include "mvr/eval/pose_metrics.h"
#include "mvr/io/ply.h"

namespace mvr::internal {

// The SfM model and its alignment to the ground truth, read and computed once for every section
// of the report.
struct SparseModelView {
  bool has_model = false;
  Reconstruction est;
  bool has_gt = false;
  Reconstruction gt;
  ModelComparison comparison;  // valid when has_gt
  bool aligned() const { return has_gt && comparison.aligned; }
};

// What the report says about one image of the model.
struct ImageStats {
  std::string name;
  bool registered = false;
  size_t keypoints = 0;                         // 2-D points of the image in the model
  size_t observations = 0;                      // of those, the ones that observe a 3-D point
  std::optional<double> reprojection_error_px;  // mean over the observations
  std::optional<double> rotation_error_deg;     // against the ground truth, after alignment
  std::optional<double> center_error_rel;       // fraction of the ground truth's extent
};

// One entry per image of the estimate (in name order), then the ground truth's images that the
// estimate lacks.
std::vector<ImageStats> ComputeImageStats(const SparseModelView& view);

// Bounds on what the page embeds, so that its size stays bounded for any model.
struct View3dLimits {
  size_t max_sparse_points = 50000;
  size_t max_fused_points = 100000;
  size_t max_hull_triangles = 100000;
};

// Everything the 3-D view shows, in one frame (the ground truth's when the model is aligned).
struct View3dScene {
  std::vector<Eigen::Vector3d> sparse_points;
  std::vector<Color> sparse_colors;
  std::vector<Eigen::Vector3d> fused_points;
  std::vector<Color> fused_colors;  // empty or fused_points.size()
  PlyData hull;
  struct Frustum {
    std::string name;
    Rigid3d world_from_cam;         // in the view's frame (rotation and centre, no scale)
    Eigen::Vector2d half_tangents;  // tan of the half field of view, x and y
    std::optional<double> error;
  };
  std::vector<Frustum> cameras;
  std::string camera_error_label;  // what Frustum::error measures
};

// The model and the outputs of the later stages in the frame of the 3-D view.
View3dScene BuildView3dScene(const SparseModelView& view, const std::vector<ImageStats>& stats,
                             const std::string& fused_ply, const std::string& hull_ply);

// The mesh with at most max_triangles triangles (itself when it has no more), by clustering its
// vertices on a grid.
PlyData DecimateMesh(const PlyData& mesh, size_t max_triangles);

// The three.js scripts (three.min.js and OrbitControls.js) of Debian's libjs-three, read once;
// empty when they are not installed. MVR_THREEJS_DIR overrides the directory looked in.
const std::string& ThreeJsSource();

// The HTML of the 3-D view: a canvas, its data as base64 typed arrays and the scripts; without
// three.js a note that the static pictures stand in for it.
std::string View3dSection(const View3dScene& scene, const View3dLimits& limits = {});

// A <script> that records the page's script errors on <html> (data-mvr-js-errors), for the
// browser test and for a user looking at the DOM; first in the page.
std::string ErrorCollectorScript();

// The per-image table.
std::string ImageTable(const std::vector<ImageStats>& stats);

// Histograms of the model's reprojection errors (one per observation) and track lengths.
std::string ModelHistograms(const SparseModelView& view);

// 12,904 for integers and 1,234.6 for reals: numbers people read (not 1.29e+04).
std::string ReadableNumber(double value, int decimals);

}  // namespace mvr::internal
