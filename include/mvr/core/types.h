// Identifiers shared by every module. Typed ids (as in COLMAP) name what an integer refers to.
#pragma once

#include <cstdint>
#include <limits>

namespace mvr {

using camera_t = uint32_t;   // Camera::camera_id
using image_t = uint32_t;    // Image::image_id
using point2D_t = uint32_t;  // index into Image::points2D (and into the image's keypoints)
using point3D_t = uint64_t;  // Point3D id inside a Reconstruction

constexpr camera_t kInvalidCameraId = std::numeric_limits<camera_t>::max();
constexpr image_t kInvalidImageId = std::numeric_limits<image_t>::max();
constexpr point2D_t kInvalidPoint2DIdx = std::numeric_limits<point2D_t>::max();
constexpr point3D_t kInvalidPoint3DId = std::numeric_limits<point3D_t>::max();

// An unordered pair of images, stored with image_id1 < image_id2.
struct ImagePair {
  image_t image_id1 = kInvalidImageId;
  image_t image_id2 = kInvalidImageId;
  static ImagePair Ordered(image_t a, image_t b) {
    return a < b ? ImagePair{a, b} : ImagePair{b, a};
  }
  bool operator==(const ImagePair& o) const {
    return image_id1 == o.image_id1 && image_id2 == o.image_id2;
  }
  bool operator<(const ImagePair& o) const {
    return image_id1 != o.image_id1 ? image_id1 < o.image_id1 : image_id2 < o.image_id2;
  }
};

}  // namespace mvr
