#include "mvr/core/reconstruction.h"

#include <string>

#include "mvr/core/error.h"

namespace mvr {

size_t Image::NumPoints3D() const {
  size_t n = 0;
  for (const Point2D& p : points2D) n += p.HasPoint3D();
  return n;
}

void Reconstruction::AddCamera(Camera camera) {
  MVR_CHECK_MSG(!HasCamera(camera.camera_id),
                "camera id " + std::to_string(camera.camera_id) + " already exists");
  const camera_t id = camera.camera_id;
  cameras_.emplace(id, std::move(camera));
}

void Reconstruction::AddImage(Image image) {
  MVR_CHECK_MSG(!HasImage(image.image_id),
                "image id " + std::to_string(image.image_id) + " already exists");
  MVR_CHECK_MSG(HasCamera(image.camera_id), "image " + image.name + " refers to unknown camera " +
                                                std::to_string(image.camera_id));
  const image_t id = image.image_id;
  images_.emplace(id, std::move(image));
}

const Camera& Reconstruction::GetCamera(camera_t id) const {
  auto it = cameras_.find(id);
  MVR_CHECK_MSG(it != cameras_.end(), "no camera " + std::to_string(id));
  return it->second;
}
Camera& Reconstruction::GetCamera(camera_t id) {
  auto it = cameras_.find(id);
  MVR_CHECK_MSG(it != cameras_.end(), "no camera " + std::to_string(id));
  return it->second;
}
const Image& Reconstruction::GetImage(image_t id) const {
  auto it = images_.find(id);
  MVR_CHECK_MSG(it != images_.end(), "no image " + std::to_string(id));
  return it->second;
}
Image& Reconstruction::GetImage(image_t id) {
  auto it = images_.find(id);
  MVR_CHECK_MSG(it != images_.end(), "no image " + std::to_string(id));
  return it->second;
}
const Point3D& Reconstruction::GetPoint3D(point3D_t id) const {
  auto it = points3D_.find(id);
  MVR_CHECK_MSG(it != points3D_.end(), "no 3-D point " + std::to_string(id));
  return it->second;
}
Point3D& Reconstruction::GetPoint3D(point3D_t id) {
  auto it = points3D_.find(id);
  MVR_CHECK_MSG(it != points3D_.end(), "no 3-D point " + std::to_string(id));
  return it->second;
}

const Image* Reconstruction::FindImageWithName(const std::string& name) const {
  for (const auto& [id, image] : images_) {
    if (image.name == name) return &image;
  }
  return nullptr;
}

void Reconstruction::RegisterImage(image_t id, const Rigid3d& cam_from_world) {
  Image& image = GetImage(id);
  image.cam_from_world = cam_from_world;
  image.registered = true;
}

void Reconstruction::DeRegisterImage(image_t id) {
  Image& image = GetImage(id);
  for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
    if (image.points2D[idx].HasPoint3D()) DeleteObservation(id, idx);
  }
  image.registered = false;
}

std::vector<image_t> Reconstruction::RegImageIds() const {
  std::vector<image_t> ids;
  for (const auto& [id, image] : images_) {
    if (image.registered) ids.push_back(id);
  }
  return ids;
}

size_t Reconstruction::NumRegImages() const {
  size_t n = 0;
  for (const auto& [id, image] : images_) n += image.registered;
  return n;
}

point3D_t Reconstruction::AddPoint3D(const Eigen::Vector3d& xyz, Track track, const Color& color) {
  const point3D_t id = next_point3D_id_++;
  for (const TrackElement& el : track) {
    Image& image = GetImage(el.image_id);
    MVR_CHECK_MSG(el.point2D_idx < image.points2D.size(),
                  "track refers to 2-D point " + std::to_string(el.point2D_idx) + " of image " +
                      image.name + " which has " + std::to_string(image.points2D.size()));
    MVR_CHECK_MSG(!image.points2D[el.point2D_idx].HasPoint3D(),
                  "2-D point already observes a 3-D point");
    image.points2D[el.point2D_idx].point3D_id = id;
  }
  Point3D point;
  point.xyz = xyz;
  point.color = color;
  point.track = std::move(track);
  points3D_.emplace(id, std::move(point));
  return id;
}

void Reconstruction::AddPoint3DWithId(point3D_t id, Point3D point) {
  MVR_CHECK_MSG(id != kInvalidPoint3DId && !HasPoint3D(id),
                "3-D point id " + std::to_string(id) + " already exists");
  points3D_.emplace(id, std::move(point));
  if (id >= next_point3D_id_) next_point3D_id_ = id + 1;
}

void Reconstruction::DeletePoint3D(point3D_t id) {
  const Point3D& point = GetPoint3D(id);
  for (const TrackElement& el : point.track) {
    Image& image = GetImage(el.image_id);
    if (el.point2D_idx < image.points2D.size() && image.points2D[el.point2D_idx].point3D_id == id) {
      image.points2D[el.point2D_idx].point3D_id = kInvalidPoint3DId;
    }
  }
  points3D_.erase(id);
}

void Reconstruction::AddObservation(point3D_t id, const TrackElement& el) {
  Point3D& point = GetPoint3D(id);
  Image& image = GetImage(el.image_id);
  MVR_CHECK(el.point2D_idx < image.points2D.size());
  MVR_CHECK_MSG(!image.points2D[el.point2D_idx].HasPoint3D(),
                "2-D point already observes a 3-D point");
  image.points2D[el.point2D_idx].point3D_id = id;
  point.track.push_back(el);
}

void Reconstruction::DeleteObservation(image_t image_id, point2D_t point2D_idx) {
  Image& image = GetImage(image_id);
  MVR_CHECK(point2D_idx < image.points2D.size());
  const point3D_t id = image.points2D[point2D_idx].point3D_id;
  MVR_CHECK_MSG(id != kInvalidPoint3DId, "2-D point has no 3-D point");
  Point3D& point = GetPoint3D(id);
  if (point.track.size() <= 2) {
    DeletePoint3D(id);
    return;
  }
  for (size_t i = 0; i < point.track.size(); ++i) {
    if (point.track[i].image_id == image_id && point.track[i].point2D_idx == point2D_idx) {
      point.track.erase(point.track.begin() + i);
      break;
    }
  }
  image.points2D[point2D_idx].point3D_id = kInvalidPoint3DId;
}

point3D_t Reconstruction::MergePoints3D(point3D_t a, point3D_t b) {
  MVR_CHECK(a != b);
  Point3D& pa = GetPoint3D(a);
  Point3D pb = GetPoint3D(b);
  const double wa = static_cast<double>(pa.track.size());
  const double wb = static_cast<double>(pb.track.size());
  pa.xyz = (wa * pa.xyz + wb * pb.xyz) / (wa + wb);
  pa.color = ((wa * pa.color.cast<double>() + wb * pb.color.cast<double>()) / (wa + wb))
                 .array()
                 .round()
                 .cast<uint8_t>();
  for (const TrackElement& el : pb.track) {
    GetImage(el.image_id).points2D[el.point2D_idx].point3D_id = a;
    pa.track.push_back(el);
  }
  points3D_.erase(b);
  return a;
}

void Reconstruction::Transform(const Sim3d& new_from_old) {
  for (auto& [id, point] : points3D_) point.xyz = new_from_old * point.xyz;
  for (auto& [id, image] : images_) {
    if (image.registered) {
      image.cam_from_world = new_from_old.TransformCamFromWorld(image.cam_from_world);
    }
  }
}

size_t Reconstruction::ComputeNumObservations() const {
  size_t n = 0;
  for (const auto& [id, point] : points3D_) n += point.track.size();
  return n;
}

double Reconstruction::ComputeMeanTrackLength() const {
  return points3D_.empty() ? 0.0 : static_cast<double>(ComputeNumObservations()) / points3D_.size();
}

double Reconstruction::ComputeMeanReprojectionError() const {
  double sum = 0.0;
  size_t n = 0;
  for (const auto& [id, point] : points3D_) {
    for (const TrackElement& el : point.track) {
      const Image& image = GetImage(el.image_id);
      if (!image.registered) continue;
      const Camera& camera = GetCamera(image.camera_id);
      const Eigen::Vector3d p = image.cam_from_world * point.xyz;
      if (p.z() <= 0) continue;
      sum += (camera.ImgFromCam(p) - image.points2D[el.point2D_idx].xy).norm();
      ++n;
    }
  }
  return n ? sum / n : 0.0;
}

void Reconstruction::UpdatePointErrors() {
  for (auto& [id, point] : points3D_) {
    double sum = 0.0;
    size_t n = 0;
    for (const TrackElement& el : point.track) {
      const Image& image = GetImage(el.image_id);
      if (!image.registered) continue;
      const Eigen::Vector3d p = image.cam_from_world * point.xyz;
      if (p.z() <= 0) continue;
      sum += (GetCamera(image.camera_id).ImgFromCam(p) - image.points2D[el.point2D_idx].xy).norm();
      ++n;
    }
    point.error = n ? sum / n : -1.0;
  }
}

void Reconstruction::Validate() const {
  for (const auto& [id, image] : images_) {
    MVR_CHECK_MSG(HasCamera(image.camera_id), "image " + image.name + " has an unknown camera");
    for (point2D_t idx = 0; idx < image.points2D.size(); ++idx) {
      const point3D_t pid = image.points2D[idx].point3D_id;
      if (pid == kInvalidPoint3DId) continue;
      auto it = points3D_.find(pid);
      MVR_CHECK_MSG(it != points3D_.end(), "image " + image.name + " point " + std::to_string(idx) +
                                               " refers to missing 3-D point " +
                                               std::to_string(pid));
      bool found = false;
      for (const TrackElement& el : it->second.track) {
        found |= el.image_id == id && el.point2D_idx == idx;
      }
      MVR_CHECK_MSG(found, "3-D point " + std::to_string(pid) + " does not list image " +
                               image.name + " point " + std::to_string(idx));
    }
  }
  for (const auto& [pid, point] : points3D_) {
    for (const TrackElement& el : point.track) {
      auto it = images_.find(el.image_id);
      MVR_CHECK_MSG(it != images_.end(), "3-D point " + std::to_string(pid) +
                                             " refers to missing image " +
                                             std::to_string(el.image_id));
      MVR_CHECK_MSG(el.point2D_idx < it->second.points2D.size() &&
                        it->second.points2D[el.point2D_idx].point3D_id == pid,
                    "3-D point " + std::to_string(pid) + " track element in image " +
                        it->second.name + " is not linked back");
    }
  }
}

}  // namespace mvr
