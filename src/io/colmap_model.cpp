#include "mvr/io/colmap_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/line_reader.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

// The first observation a track lists twice, or nullptr. Every entry refers back to the same
// 2-D point, so the reader's other checks pass, but bundle adjustment would count that
// observation twice and the track length would be wrong.
const TrackElement* FindRepeatedTrackElement(const Track& track) {
  std::vector<std::pair<image_t, point2D_t>> sorted;
  sorted.reserve(track.size());
  for (const TrackElement& el : track) sorted.emplace_back(el.image_id, el.point2D_idx);
  std::sort(sorted.begin(), sorted.end());
  const auto it = std::adjacent_find(sorted.begin(), sorted.end());
  if (it == sorted.end()) return nullptr;
  for (const TrackElement& el : track) {
    if (el.image_id == it->first && el.point2D_idx == it->second) return &el;
  }
  return nullptr;
}

std::string Join(const std::string& dir, const char* name) {
  return (fs::path(dir) / name).string();
}

std::string SupportedModels() {
  std::string s;
  for (CameraModelId id : kAllCameraModels) {
    if (!s.empty()) s += ", ";
    s += CameraModelName(id);
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// Text
// ---------------------------------------------------------------------------------------------

void ReadCamerasText(const std::string& path, Reconstruction* rec) {
  LineReader reader(path);
  std::string line;
  while (reader.NextData(&line)) {
    const std::vector<std::string> t = Split(line, " \t");
    if (t.size() < 4) reader.Fail("CAMERA_ID, MODEL, WIDTH, HEIGHT", "expected at least 4 fields");
    Camera camera;
    const uint64_t id = reader.ParseUint(t[0], "CAMERA_ID");
    if (id >= kInvalidCameraId) reader.Fail("CAMERA_ID", "id out of range");
    camera.camera_id = static_cast<camera_t>(id);
    camera.model_id = CameraModelIdFromName(t[1]);
    if (camera.model_id == CameraModelId::kInvalid) {
      reader.Fail("MODEL",
                  "unsupported camera model '" + t[1] + "' (supported: " + SupportedModels() + ")");
    }
    const int64_t w = reader.ParseInt(t[2], "WIDTH");
    const int64_t h = reader.ParseInt(t[3], "HEIGHT");
    if (w <= 0 || h <= 0 || w > (1 << 20) || h > (1 << 20)) {
      reader.Fail("WIDTH, HEIGHT", "image size must be positive");
    }
    camera.width = static_cast<int>(w);
    camera.height = static_cast<int>(h);
    for (size_t i = 4; i < t.size(); ++i) {
      camera.params.push_back(reader.ParseDouble(t[i], "PARAMS[" + std::to_string(i - 4) + "]"));
    }
    std::string why;
    if (!camera.VerifyParams(&why)) reader.Fail("PARAMS", why);
    if (rec->HasCamera(camera.camera_id)) {
      reader.Fail("CAMERA_ID", "duplicate camera id " + t[0]);
    }
    rec->AddCamera(std::move(camera));
  }
}

void ReadImagesText(const std::string& path, Reconstruction* rec, bool with_points2D = true) {
  LineReader reader(path);
  std::string line;
  std::vector<std::string> names_seen;
  while (reader.NextData(&line)) {
    const std::vector<std::string> t = Split(line, " \t");
    if (t.size() < 10) {
      reader.Fail("IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME",
                  "expected 10 fields, got " + std::to_string(t.size()));
    }
    Image image;
    const uint64_t id = reader.ParseUint(t[0], "IMAGE_ID");
    if (id >= kInvalidImageId) reader.Fail("IMAGE_ID", "id out of range");
    image.image_id = static_cast<image_t>(id);
    const double qw = reader.ParseDouble(t[1], "QW"), qx = reader.ParseDouble(t[2], "QX");
    const double qy = reader.ParseDouble(t[3], "QY"), qz = reader.ParseDouble(t[4], "QZ");
    image.cam_from_world.rotation = Eigen::Quaterniond(qw, qx, qy, qz);
    const double norm = image.cam_from_world.rotation.norm();
    if (!(norm > 1e-6) || !std::isfinite(norm)) reader.Fail("QW, QX, QY, QZ", "not a rotation");
    if (std::abs(norm - 1.0) > 1e-6) image.cam_from_world.rotation.normalize();
    image.cam_from_world.translation =
        Eigen::Vector3d(reader.ParseDouble(t[5], "TX"), reader.ParseDouble(t[6], "TY"),
                        reader.ParseDouble(t[7], "TZ"));
    const uint64_t cam = reader.ParseUint(t[8], "CAMERA_ID");
    if (cam >= kInvalidCameraId || !rec->HasCamera(static_cast<camera_t>(cam))) {
      reader.Fail("CAMERA_ID", "camera " + t[8] + " is not in cameras.txt");
    }
    image.camera_id = static_cast<camera_t>(cam);
    // The name is the rest of the line (COLMAP itself stops at a space; we keep names with spaces).
    {
      size_t pos = 0;
      for (int field = 0; field < 9; ++field) {
        pos = line.find_first_not_of(" \t", pos);
        pos = line.find_first_of(" \t", pos);
      }
      image.name = Trim(line.substr(pos));
    }
    if (rec->HasImage(image.image_id)) reader.Fail("IMAGE_ID", "duplicate image id " + t[0]);
    if (rec->FindImageWithName(image.name))
      reader.Fail("NAME", "duplicate image name " + image.name);
    image.registered = true;

    std::string points_line;
    if (!reader.Next(&points_line)) points_line.clear();
    if (!with_points2D) {
      rec->AddImage(std::move(image));
      continue;
    }
    const std::vector<std::string> p = Split(points_line, " \t");
    if (p.size() % 3 != 0) {
      reader.Fail("POINTS2D[] as (X, Y, POINT3D_ID)",
                  "expected a multiple of 3 values, got " + std::to_string(p.size()));
    }
    image.points2D.resize(p.size() / 3);
    for (size_t i = 0; i < image.points2D.size(); ++i) {
      Point2D& pt = image.points2D[i];
      const std::string field = "POINTS2D[" + std::to_string(i) + "]";
      pt.xy = Eigen::Vector2d(reader.ParseDouble(p[3 * i], field + ".X"),
                              reader.ParseDouble(p[3 * i + 1], field + ".Y"));
      const int64_t pid = reader.ParseInt(p[3 * i + 2], field + ".POINT3D_ID");
      if (pid < -1) reader.Fail(field + ".POINT3D_ID", "must be -1 or a point id");
      pt.point3D_id = pid == -1 ? kInvalidPoint3DId : static_cast<point3D_t>(pid);
    }
    rec->AddImage(std::move(image));
  }
}

void ReadPoints3DText(const std::string& path, Reconstruction* rec) {
  LineReader reader(path);
  std::string line;
  while (reader.NextData(&line)) {
    const std::vector<std::string> t = Split(line, " \t");
    if (t.size() < 8 || (t.size() - 8) % 2 != 0) {
      reader.Fail("POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[]",
                  "expected 8 fields and (IMAGE_ID, POINT2D_IDX) pairs, got " +
                      std::to_string(t.size()) + " values");
    }
    const uint64_t id = reader.ParseUint(t[0], "POINT3D_ID");
    if (id == kInvalidPoint3DId) reader.Fail("POINT3D_ID", "id out of range");
    if (rec->HasPoint3D(id)) reader.Fail("POINT3D_ID", "duplicate point id " + t[0]);
    Point3D point;
    point.xyz = Eigen::Vector3d(reader.ParseDouble(t[1], "X"), reader.ParseDouble(t[2], "Y"),
                                reader.ParseDouble(t[3], "Z"));
    const char* kRgb[] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c) {
      const int64_t v = reader.ParseInt(t[4 + c], kRgb[c]);
      if (v < 0 || v > 255) reader.Fail(kRgb[c], "colour must be in 0..255");
      point.color[c] = static_cast<uint8_t>(v);
    }
    point.error = reader.ParseDouble(t[7], "ERROR");
    for (size_t i = 8; i < t.size(); i += 2) {
      const std::string field = "TRACK[" + std::to_string((i - 8) / 2) + "]";
      TrackElement el;
      const uint64_t img = reader.ParseUint(t[i], field + ".IMAGE_ID");
      const uint64_t idx = reader.ParseUint(t[i + 1], field + ".POINT2D_IDX");
      if (img >= kInvalidImageId || !rec->HasImage(static_cast<image_t>(img))) {
        reader.Fail(field + ".IMAGE_ID", "image " + t[i] + " is not in images.txt");
      }
      const Image& image = rec->GetImage(static_cast<image_t>(img));
      if (idx >= image.points2D.size()) {
        reader.Fail(field + ".POINT2D_IDX", "image " + image.name + " has only " +
                                                std::to_string(image.points2D.size()) +
                                                " 2-D points");
      }
      if (image.points2D[idx].point3D_id != id) {
        reader.Fail(field, "image " + image.name + " 2-D point " + t[i + 1] +
                               " does not refer back to this point");
      }
      el.image_id = static_cast<image_t>(img);
      el.point2D_idx = static_cast<point2D_t>(idx);
      point.track.push_back(el);
    }
    if (const TrackElement* el = FindRepeatedTrackElement(point.track)) {
      reader.Fail("TRACK[]", "image " + rec->GetImage(el->image_id).name + " 2-D point " +
                                 std::to_string(el->point2D_idx) +
                                 " is listed twice in the track of point " + t[0]);
    }
    rec->AddPoint3DWithId(id, std::move(point));
  }
}

// Every 2-D point that names a 3-D point must be in that point's track.
void CheckPoint2DLinks(const std::string& images_path, const Reconstruction& rec) {
  for (const auto& [id, image] : rec.Images()) {
    for (size_t i = 0; i < image.points2D.size(); ++i) {
      const point3D_t pid = image.points2D[i].point3D_id;
      if (pid == kInvalidPoint3DId) continue;
      if (!rec.HasPoint3D(pid)) {
        throw InputError(images_path, 0, "POINTS2D[" + std::to_string(i) + "].POINT3D_ID",
                         "image " + image.name + " refers to 3-D point " + std::to_string(pid) +
                             " which is not in points3D.txt");
      }
      bool found = false;
      for (const TrackElement& el : rec.GetPoint3D(pid).track) {
        found |= el.image_id == id && el.point2D_idx == i;
      }
      if (!found) {
        throw InputError(images_path, 0, "POINTS2D[" + std::to_string(i) + "].POINT3D_ID",
                         "image " + image.name + " refers to 3-D point " + std::to_string(pid) +
                             " whose track does not list it");
      }
    }
  }
}

template <typename T>
void Put(std::ostream& os, const T& v) {
  os.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

double MeanObservationsPerRegImage(const Reconstruction& rec) {
  const size_t n = rec.NumRegImages();
  return n ? static_cast<double>(rec.ComputeNumObservations()) / n : 0.0;
}

// ---------------------------------------------------------------------------------------------
// Binary
// ---------------------------------------------------------------------------------------------

class BinaryReader {
 public:
  explicit BinaryReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw InputError(path, "cannot open file");
  }
  template <typename T>
  T Get(const char* field) {
    T v;
    const size_t at = offset_;
    in_.read(reinterpret_cast<char*>(&v), sizeof(T));
    if (in_.gcount() != static_cast<std::streamsize>(sizeof(T)))
      Fail(field, "unexpected end of file");
    offset_ += sizeof(T);
    last_offset_ = at;
    return v;
  }
  // A double that must be finite (every number of a model is).
  double GetFinite(const std::string& field) {
    const double v = Get<double>(field.c_str());
    if (!std::isfinite(v)) FailLast(field, "not a finite number (" + std::to_string(v) + ")");
    return v;
  }
  std::string GetString(const char* field) {
    std::string s;
    char c;
    while (true) {
      in_.get(c);
      if (!in_) Fail(field, "unexpected end of file inside a name");
      ++offset_;
      if (c == '\0') break;
      s.push_back(c);
      if (s.size() > 4096) Fail(field, "name longer than 4096 bytes (corrupt file?)");
    }
    return s;
  }
  [[noreturn]] void Fail(const std::string& field, const std::string& message) const {
    throw InputError(path_, 0, field,
                     message + " (at byte offset " + std::to_string(offset_) + ")");
  }
  // As Fail, at the offset where the last value read started.
  [[noreturn]] void FailLast(const std::string& field, const std::string& message) const {
    throw InputError(path_, 0, field,
                     message + " (at byte offset " + std::to_string(last_offset_) + ")");
  }
  // Guards counts against corrupt headers: a count cannot exceed the bytes left.
  void CheckCount(uint64_t count, size_t min_bytes_each, const char* field) {
    const auto pos = in_.tellg();
    in_.seekg(0, std::ios::end);
    const auto end = in_.tellg();
    in_.seekg(pos);
    if (count > static_cast<uint64_t>(end - pos) / std::max<size_t>(1, min_bytes_each)) {
      Fail(field, "count " + std::to_string(count) + " exceeds the file size (corrupt file?)");
    }
  }

 private:
  std::string path_;
  std::ifstream in_;
  size_t offset_ = 0;
  size_t last_offset_ = 0;
};

}  // namespace

Reconstruction ReadColmapText(const std::string& dir) {
  Reconstruction rec;
  const std::string cameras = Join(dir, "cameras.txt");
  const std::string images = Join(dir, "images.txt");
  const std::string points = Join(dir, "points3D.txt");
  if (!fs::exists(cameras)) throw InputError(cameras, "missing (not a COLMAP text model folder?)");
  if (!fs::exists(images)) throw InputError(images, "missing (not a COLMAP text model folder?)");
  ReadCamerasText(cameras, &rec);
  ReadImagesText(images, &rec);
  if (fs::exists(points)) ReadPoints3DText(points, &rec);
  CheckPoint2DLinks(images, rec);
  return rec;
}

Reconstruction ReadColmapTextPoses(const std::string& dir) {
  Reconstruction rec;
  const std::string cameras = Join(dir, "cameras.txt");
  const std::string images = Join(dir, "images.txt");
  if (!fs::exists(cameras)) throw InputError(cameras, "missing (not a COLMAP text model folder?)");
  if (!fs::exists(images)) throw InputError(images, "missing (not a COLMAP text model folder?)");
  ReadCamerasText(cameras, &rec);
  ReadImagesText(images, &rec, /*with_points2D=*/false);
  return rec;
}

void WriteColmapText(const std::string& dir, const Reconstruction& rec) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  WriteFileAtomic(Join(dir, "cameras.txt"), [&](std::ostream& f) {
    f.precision(17);
    f << "# Camera list with one line of data per camera:\n";
    f << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
    f << "# Number of cameras: " << rec.NumCameras() << "\n";
    for (const auto& [id, camera] : rec.Cameras()) {
      f << id << " " << camera.ModelName() << " " << camera.width << " " << camera.height;
      for (double p : camera.params) f << " " << p;
      f << "\n";
    }
  });
  WriteFileAtomic(Join(dir, "images.txt"), [&](std::ostream& f) {
    f.precision(17);
    f << "# Image list with two lines of data per image:\n";
    f << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n";
    f << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
    f << "# Number of images: " << rec.NumRegImages()
      << ", mean observations per image: " << MeanObservationsPerRegImage(rec) << "\n";
    for (const auto& [id, image] : rec.Images()) {
      if (!image.registered) continue;
      Eigen::Quaterniond q = image.cam_from_world.rotation;
      if (std::abs(q.norm() - 1.0) > 1e-12) q.normalize();
      const Eigen::Vector3d& t = image.cam_from_world.translation;
      f << id << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << " " << t.x() << " "
        << t.y() << " " << t.z() << " " << image.camera_id << " " << image.name << "\n";
      bool first = true;
      for (const Point2D& p : image.points2D) {
        if (!first) f << " ";
        first = false;
        f << p.xy.x() << " " << p.xy.y() << " ";
        if (p.HasPoint3D()) {
          f << p.point3D_id;
        } else {
          f << -1;
        }
      }
      f << "\n";
    }
  });
  WriteFileAtomic(Join(dir, "points3D.txt"), [&](std::ostream& f) {
    f.precision(17);
    f << "# 3D point list with one line of data per point:\n";
    f << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
    f << "# Number of points: " << rec.NumPoints3D()
      << ", mean track length: " << rec.ComputeMeanTrackLength() << "\n";
    for (const auto& [id, point] : rec.Points3D()) {
      f << id << " " << point.xyz.x() << " " << point.xyz.y() << " " << point.xyz.z() << " "
        << static_cast<int>(point.color[0]) << " " << static_cast<int>(point.color[1]) << " "
        << static_cast<int>(point.color[2]) << " " << point.error;
      for (const TrackElement& el : point.track) f << " " << el.image_id << " " << el.point2D_idx;
      f << "\n";
    }
  });
}

Reconstruction ReadColmapBinary(const std::string& dir) {
  Reconstruction rec;
  {
    BinaryReader r(Join(dir, "cameras.bin"));
    const uint64_t n = r.Get<uint64_t>("num_cameras");
    r.CheckCount(n, 24, "num_cameras");
    for (uint64_t i = 0; i < n; ++i) {
      Camera camera;
      camera.camera_id = r.Get<uint32_t>("camera_id");
      const int32_t model = r.Get<int32_t>("model_id");
      camera.model_id = CameraModelIdFromInt(model);
      if (camera.model_id == CameraModelId::kInvalid) {
        r.Fail("model_id", "unsupported camera model id " + std::to_string(model) +
                               " (supported: " + SupportedModels() + ")");
      }
      const uint64_t w = r.Get<uint64_t>("width"), h = r.Get<uint64_t>("height");
      if (w == 0 || h == 0 || w > (1u << 20) || h > (1u << 20)) r.Fail("width, height", "bad size");
      camera.width = static_cast<int>(w);
      camera.height = static_cast<int>(h);
      camera.params.resize(CameraModelNumParams(camera.model_id));
      for (size_t k = 0; k < camera.params.size(); ++k) {
        camera.params[k] = r.GetFinite("camera " + std::to_string(camera.camera_id) + " params[" +
                                       std::to_string(k) + "]");
      }
      std::string why;
      if (!camera.VerifyParams(&why)) r.Fail("params", why);
      if (rec.HasCamera(camera.camera_id)) r.Fail("camera_id", "duplicate camera id");
      rec.AddCamera(std::move(camera));
    }
  }
  {
    BinaryReader r(Join(dir, "images.bin"));
    const uint64_t n = r.Get<uint64_t>("num_reg_images");
    r.CheckCount(n, 64, "num_reg_images");
    for (uint64_t i = 0; i < n; ++i) {
      Image image;
      image.image_id = r.Get<uint32_t>("image_id");
      double q[4], t[3];
      const std::string which = "image " + std::to_string(image.image_id);
      for (int k = 0; k < 4; ++k) q[k] = r.GetFinite(which + " qvec[" + std::to_string(k) + "]");
      for (int k = 0; k < 3; ++k) t[k] = r.GetFinite(which + " tvec[" + std::to_string(k) + "]");
      image.cam_from_world =
          Rigid3d(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2]));
      const double norm = image.cam_from_world.rotation.norm();
      if (!(norm > 1e-6) || !std::isfinite(norm)) r.Fail("qvec", "not a rotation");
      if (std::abs(norm - 1.0) > 1e-6) image.cam_from_world.rotation.normalize();
      image.camera_id = r.Get<uint32_t>("camera_id");
      if (!rec.HasCamera(image.camera_id)) r.Fail("camera_id", "camera not in cameras.bin");
      image.name = r.GetString("name");
      image.registered = true;
      const uint64_t np = r.Get<uint64_t>("num_points2D");
      r.CheckCount(np, 24, "num_points2D");
      image.points2D.resize(np);
      for (Point2D& p : image.points2D) {
        p.xy.x() = r.GetFinite(which + " points2D.x");
        p.xy.y() = r.GetFinite(which + " points2D.y");
        p.point3D_id = r.Get<uint64_t>("points2D.point3D_id");
      }
      if (rec.HasImage(image.image_id)) r.Fail("image_id", "duplicate image id");
      rec.AddImage(std::move(image));
    }
  }
  const std::string points_path = Join(dir, "points3D.bin");
  if (fs::exists(points_path)) {
    BinaryReader r(points_path);
    const uint64_t n = r.Get<uint64_t>("num_points3D");
    r.CheckCount(n, 43, "num_points3D");
    for (uint64_t i = 0; i < n; ++i) {
      const uint64_t id = r.Get<uint64_t>("point3D_id");
      Point3D point;
      for (int k = 0; k < 3; ++k) {
        point.xyz[k] =
            r.GetFinite("point " + std::to_string(id) + " xyz[" + std::to_string(k) + "]");
      }
      for (int k = 0; k < 3; ++k) point.color[k] = r.Get<uint8_t>("rgb");
      point.error = r.Get<double>("error");
      const uint64_t len = r.Get<uint64_t>("track_length");
      r.CheckCount(len, 8, "track_length");
      for (uint64_t k = 0; k < len; ++k) {
        TrackElement el;
        el.image_id = r.Get<uint32_t>("track.image_id");
        el.point2D_idx = r.Get<uint32_t>("track.point2D_idx");
        if (!rec.HasImage(el.image_id) ||
            el.point2D_idx >= rec.GetImage(el.image_id).points2D.size() ||
            rec.GetImage(el.image_id).points2D[el.point2D_idx].point3D_id != id) {
          r.Fail("track", "track element (" + std::to_string(el.image_id) + ", " +
                              std::to_string(el.point2D_idx) + ") of point " + std::to_string(id) +
                              " does not match images.bin");
        }
        point.track.push_back(el);
      }
      if (const TrackElement* el = FindRepeatedTrackElement(point.track)) {
        r.Fail("track", "track element (" + std::to_string(el->image_id) + ", " +
                            std::to_string(el->point2D_idx) +
                            ") is listed twice in the track of point " + std::to_string(id));
      }
      if (id == kInvalidPoint3DId || rec.HasPoint3D(id))
        r.Fail("point3D_id", "bad or duplicate id");
      rec.AddPoint3DWithId(id, std::move(point));
    }
  }
  CheckPoint2DLinks(Join(dir, "images.bin"), rec);
  return rec;
}

void WriteColmapBinary(const std::string& dir, const Reconstruction& rec) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  WriteFileAtomic(Join(dir, "cameras.bin"), [&](std::ostream& f) {
    Put<uint64_t>(f, rec.NumCameras());
    for (const auto& [id, camera] : rec.Cameras()) {
      Put<uint32_t>(f, id);
      Put<int32_t>(f, static_cast<int32_t>(camera.model_id));
      Put<uint64_t>(f, camera.width);
      Put<uint64_t>(f, camera.height);
      for (double p : camera.params) Put<double>(f, p);
    }
  });
  WriteFileAtomic(Join(dir, "images.bin"), [&](std::ostream& f) {
    Put<uint64_t>(f, rec.NumRegImages());
    for (const auto& [id, image] : rec.Images()) {
      if (!image.registered) continue;
      Put<uint32_t>(f, id);
      const Eigen::Quaterniond& q = image.cam_from_world.rotation;
      Put(f, q.w());
      Put(f, q.x());
      Put(f, q.y());
      Put(f, q.z());
      for (int k = 0; k < 3; ++k) Put<double>(f, image.cam_from_world.translation[k]);
      Put<uint32_t>(f, image.camera_id);
      f.write(image.name.c_str(), image.name.size() + 1);
      Put<uint64_t>(f, image.points2D.size());
      for (const Point2D& p : image.points2D) {
        Put<double>(f, p.xy.x());
        Put<double>(f, p.xy.y());
        Put<uint64_t>(f, p.point3D_id);
      }
    }
  });
  WriteFileAtomic(Join(dir, "points3D.bin"), [&](std::ostream& f) {
    Put<uint64_t>(f, rec.NumPoints3D());
    for (const auto& [id, point] : rec.Points3D()) {
      Put<uint64_t>(f, id);
      for (int k = 0; k < 3; ++k) Put<double>(f, point.xyz[k]);
      for (int k = 0; k < 3; ++k) Put<uint8_t>(f, point.color[k]);
      Put<double>(f, point.error);
      Put<uint64_t>(f, point.track.size());
      for (const TrackElement& el : point.track) {
        Put<uint32_t>(f, el.image_id);
        Put<uint32_t>(f, el.point2D_idx);
      }
    }
  });
}

Reconstruction ReadColmapModel(const std::string& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir, "model folder does not exist");
  if (fs::exists(Join(dir, "cameras.bin"))) return ReadColmapBinary(dir);
  return ReadColmapText(dir);
}

bool IsColmapModelDir(const std::string& dir) {
  return (fs::exists(Join(dir, "cameras.bin")) && fs::exists(Join(dir, "images.bin"))) ||
         (fs::exists(Join(dir, "cameras.txt")) && fs::exists(Join(dir, "images.txt")));
}

}  // namespace mvr
