// The container of a sparse model: cameras, images (registered or not) and 3-D points, keeping
// the links between 2-D points and 3-D points consistent in both directions.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mvr/core/camera.h"
#include "mvr/core/image.h"
#include "mvr/core/point3d.h"
#include "mvr/core/rigid3.h"

namespace mvr {

class Reconstruction {
 public:
  // --- cameras and images ------------------------------------------------------------------
  // Throws InternalError if the id is taken (or, for images, the name or camera is unknown).
  void AddCamera(Camera camera);
  void AddImage(Image image);
  bool HasCamera(camera_t id) const { return cameras_.count(id) > 0; }
  bool HasImage(image_t id) const { return images_.count(id) > 0; }
  const Camera& GetCamera(camera_t id) const;
  Camera& GetCamera(camera_t id);
  const Image& GetImage(image_t id) const;
  Image& GetImage(image_t id);
  const std::map<camera_t, Camera>& Cameras() const { return cameras_; }
  const std::map<image_t, Image>& Images() const { return images_; }
  size_t NumCameras() const { return cameras_.size(); }
  size_t NumImages() const { return images_.size(); }
  // The image with this name, or nullptr.
  const Image* FindImageWithName(const std::string& name) const;

  void RegisterImage(image_t id, const Rigid3d& cam_from_world);
  // Unregisters the image and removes all its observations (points left with fewer than two
  // observations are deleted).
  void DeRegisterImage(image_t id);
  std::vector<image_t> RegImageIds() const;  // ascending
  size_t NumRegImages() const;

  // --- 3-D points ----------------------------------------------------------------------------
  // Adds a point with a new id, links every track element's 2-D point to it (each must exist and
  // not already observe a point) and returns the id.
  point3D_t AddPoint3D(const Eigen::Vector3d& xyz, Track track, const Color& color = Color::Zero());
  // Adds a point with a given id (used by readers); the id must be unused.
  void AddPoint3DWithId(point3D_t id, Point3D point);
  bool HasPoint3D(point3D_t id) const { return points3D_.count(id) > 0; }
  const Point3D& GetPoint3D(point3D_t id) const;
  Point3D& GetPoint3D(point3D_t id);
  const std::map<point3D_t, Point3D>& Points3D() const { return points3D_; }
  size_t NumPoints3D() const { return points3D_.size(); }
  void DeletePoint3D(point3D_t id);
  void AddObservation(point3D_t id, const TrackElement& element);
  // Removes one observation; deletes the point if fewer than two observations remain.
  void DeleteObservation(image_t image_id, point2D_t point2D_idx);
  // Merges point b into a (track union, position weighted by track length); returns a's id.
  point3D_t MergePoints3D(point3D_t a, point3D_t b);

  // --- whole-model operations ----------------------------------------------------------------
  // Moves the model into the frame new_from_old: points and camera poses.
  void Transform(const Sim3d& new_from_old);
  size_t ComputeNumObservations() const;
  double ComputeMeanTrackLength() const;
  // Mean reprojection error in pixels over all observations of all points (0 if there are none).
  double ComputeMeanReprojectionError() const;
  // Recomputes Point3D::error for every point.
  void UpdatePointErrors();
  // Checks every link (2-D <-> 3-D, image -> camera); throws InternalError naming the first broken
  // one. Used by tests and by readers after loading.
  void Validate() const;

 private:
  std::map<camera_t, Camera> cameras_;
  std::map<image_t, Image> images_;
  std::map<point3D_t, Point3D> points3D_;
  point3D_t next_point3D_id_ = 1;
};

}  // namespace mvr
