// An image of a reconstruction: its camera, its pose when registered and its 2-D points.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/rigid3.h"
#include "mvr/core/types.h"

namespace mvr {

// A 2-D observation in pixels (COLMAP convention: upper-left pixel centre at (0.5, 0.5)), and the
// 3-D point it observes, if any.
struct Point2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  point3D_t point3D_id = kInvalidPoint3DId;
  bool HasPoint3D() const { return point3D_id != kInvalidPoint3DId; }
};

struct Image {
  image_t image_id = kInvalidImageId;
  camera_t camera_id = kInvalidCameraId;
  std::string name;  // file name relative to the image folder; unique within a reconstruction
  bool registered = false;  // cam_from_world is meaningful only when registered
  Rigid3d cam_from_world;
  std::vector<Point2D> points2D;

  Eigen::Vector3d ProjectionCenter() const { return cam_from_world.Center(); }
  // Unit viewing direction (the camera's +z axis) in world coordinates.
  Eigen::Vector3d ViewingDirection() const {
    return cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  }
  size_t NumPoints3D() const;
};

}  // namespace mvr
