// Multi-view triangulation of feature tracks into 3-D points, and the track bookkeeping of the
// incremental mapper: continuing existing points into a newly registered image, creating new
// points, completing points with observations their first triangulation missed, merging points of
// one track that turn out to be the same, and re-triangulating after bundle adjustment.
//
// Invariant kept by every operation: the observations of a 3-D point all belong to one feature
// track (so a point has at most one observation per image). A track may hold several points
// (e.g. the two ends of a loop before it is closed); merging joins them once they agree.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mvr/core/reconstruction.h"
#include "mvr/sfm/correspondence_graph.h"

namespace mvr {

struct TriangulationOptions {
  double max_reproj_error = 4.0;    // pixels: every accepted observation of a new point
  double min_tri_angle_deg = 1.5;   // largest angle between two of the point's rays, at least
  double continue_max_error = 4.0;  // pixels: adding an observation to an existing point
  double merge_max_error = 4.0;     // pixels: every observation of a merged point
  double complete_max_error = 4.0;  // pixels: completing a point with a free keypoint
  int max_ransac_views = 12;        // tracks with more views are sampled for outlier views
  int refine_iterations = 10;       // Gauss-Newton iterations on the point after the DLT
  // New points only from tracks of three or more images: a match that no third view confirms
  // is where most wrong matches that survive verification live, and its point can never help
  // register another image (COLMAP's ignore_two_view_tracks). The initial pair's points are
  // kept regardless, so a two-image set still has a model.
  bool ignore_two_view_tracks = true;
  void Check() const;
};

// One view of a point to triangulate.
struct TriangulationView {
  Eigen::Matrix<double, 3, 4> cam_from_world;
  Eigen::Vector3d center;      // camera centre in world coordinates
  Eigen::Vector2d normalized;  // observation on the normalised image plane (distortion removed)
  Eigen::Vector2d pixel;       // observation in pixels
  const Camera* camera = nullptr;
};

// Triangulates a point from two or more views: DLT, then Gauss-Newton on the reprojection errors
// (weighted by focal length, so in pixels). Views whose reprojection error exceeds the threshold
// or that see the point behind them are outliers; with more than two views, view pairs are tried
// (all of them up to max_ransac_views views, a deterministic sample beyond) to find the largest
// consistent set. Succeeds if at least two views are inliers and the largest angle between inlier
// rays reaches min_tri_angle_deg; inliers (one flag per view) are filled then.
bool TriangulateViews(const std::vector<TriangulationView>& views,
                      const TriangulationOptions& options, Eigen::Vector3d* xyz,
                      std::vector<char>* inliers);

// Reprojection error of a point in an image, in pixels; +inf when the point is behind the camera.
double ReprojectionError(const Reconstruction& reconstruction, const Image& image,
                         point2D_t point2D_idx, const Eigen::Vector3d& xyz);

struct TriangulationStats {
  size_t num_continued = 0;  // observations added to existing points
  size_t num_created = 0;    // new points
  size_t num_completed = 0;  // free keypoints of other images added to points
  size_t num_merged = 0;     // points merged into others
  TriangulationStats& operator+=(const TriangulationStats& o) {
    num_continued += o.num_continued;
    num_created += o.num_created;
    num_completed += o.num_completed;
    num_merged += o.num_merged;
    return *this;
  }
};

class Triangulator {
 public:
  Triangulator(const CorrespondenceGraph& graph, Reconstruction* reconstruction,
               const TriangulationOptions& options);

  // After `image_id` was registered: for every keypoint of it without a point, continue the best
  // existing point of its track (then complete that point), or create a new point from the
  // track's free keypoints in registered images (not from a two-view track, see the options).
  TriangulationStats TriangulateImage(image_t image_id);
  // Adds the free keypoints of the points' tracks (in registered images) that fit the points.
  TriangulationStats CompleteTracks(const std::vector<point3D_t>& point_ids);
  // Merges points of one track whose merged position fits all their observations.
  TriangulationStats MergeTracks(const std::vector<point3D_t>& point_ids);
  // After a global bundle adjustment: completes and merges every point, then triangulates every
  // track that still has at least two free keypoints in registered images (and, with
  // ignore_two_view_tracks, at least three images in all).
  TriangulationStats Retriangulate();

  // Merges two points of one track if the merged position fits every observation; returns the
  // surviving id or kInvalidPoint3DId.
  point3D_t TryMerge(point3D_t a, point3D_t b, double max_error);

 private:
  const Image& ImageAt(image_t id) const { return *images_[id]; }
  track_t TrackOfPoint(const Point3D& point) const;
  // Free keypoints (no 3-D point) of a track in registered images other than `except`.
  void CollectFree(track_t track, image_t except, std::vector<TrackElement>* free) const;
  bool MakeView(const TrackElement& el, TriangulationView* view) const;
  point3D_t CreatePoint(const std::vector<TrackElement>& elements);
  size_t CompletePoint(point3D_t id);

  const CorrespondenceGraph& graph_;
  Reconstruction* rec_;
  TriangulationOptions options_;
  std::vector<Image*> images_;  // by image id
};

}  // namespace mvr
