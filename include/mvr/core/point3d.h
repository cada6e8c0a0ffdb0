// A 3-D point and its track: the observations (image, 2-D point index) that see it.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "mvr/core/types.h"

namespace mvr {

struct TrackElement {
  image_t image_id = kInvalidImageId;
  point2D_t point2D_idx = kInvalidPoint2DIdx;
  bool operator==(const TrackElement& o) const {
    return image_id == o.image_id && point2D_idx == o.point2D_idx;
  }
};

using Track = std::vector<TrackElement>;
using Color = Eigen::Matrix<uint8_t, 3, 1>;

struct Point3D {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();  // point3D_in_world
  Color color = Color::Zero();
  double error = -1.0;  // mean reprojection error in pixels; -1 if not computed
  Track track;
};

}  // namespace mvr
