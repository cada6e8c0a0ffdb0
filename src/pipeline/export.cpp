#include "mvr/pipeline/export.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/io/ply.h"

namespace mvr {
namespace fs = std::filesystem;

const char* ExportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kNerfstudio:
      return "nerfstudio";
    case ExportFormat::kUndistorted:
      return "undistorted";
    case ExportFormat::kColmapDatabase:
      return "colmap-db";
  }
  return "?";
}

bool ExportFormatFromName(const std::string& name, ExportFormat* format) {
  for (ExportFormat f :
       {ExportFormat::kNerfstudio, ExportFormat::kUndistorted, ExportFormat::kColmapDatabase}) {
    if (name == ExportFormatName(f)) {
      *format = f;
      return true;
    }
  }
  return false;
}

void ExportOptions::Check() const {
  MVR_CHECK_OPTION(!out_dir.empty(), "out", "the output folder is empty");
  MVR_CHECK_OPTION(model_index >= 0, "model", "the model index must be >= 0");
}

// --- nerfstudio ------------------------------------------------------------------------------

Eigen::Matrix4d NerfstudioCameraToWorld(const Rigid3d& cam_from_world) {
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.topRows<3>() = cam_from_world.Inverse().ToMatrix();
  // COLMAP's camera looks down +z with y down; nerfstudio's (OpenGL's) down -z with y up: the
  // same x, the y and z axes reversed.
  world_from_cam.col(1).head<3>() *= -1.0;
  world_from_cam.col(2).head<3>() *= -1.0;
  return world_from_cam;
}

namespace {

using Json = nlohmann::ordered_json;

// k1, k2, p1, p2 of nerfstudio's OPENCV model from a COLMAP model's extra parameters.
void AddIntrinsics(const Camera& camera, Json* j) {
  const std::vector<double>& p = camera.params;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0;
  switch (camera.model_id) {
    case CameraModelId::kSimpleRadial:
      k1 = p[3];
      break;
    case CameraModelId::kRadial:
      k1 = p[3], k2 = p[4];
      break;
    case CameraModelId::kOpenCV:
      k1 = p[4], k2 = p[5], p1 = p[6], p2 = p[7];
      break;
    default:
      break;
  }
  // Principal points as COLMAP's: nerfstudio's rays go through pixel centres at +0.5, as
  // COLMAP's pixel convention has them, and its own COLMAP conversion copies cx, cy unchanged.
  (*j)["fl_x"] = camera.FocalLengthX();
  (*j)["fl_y"] = camera.FocalLengthY();
  (*j)["cx"] = camera.PrincipalPointX();
  (*j)["cy"] = camera.PrincipalPointY();
  (*j)["w"] = camera.width;
  (*j)["h"] = camera.height;
  (*j)["k1"] = k1;
  (*j)["k2"] = k2;
  (*j)["p1"] = p1;
  (*j)["p2"] = p2;
}

}  // namespace

std::string NerfstudioTransformsJson(const Reconstruction& model, const std::string& images_prefix,
                                     const std::string& ply_file_path) {
  std::set<camera_t> used;
  for (image_t id : model.RegImageIds()) used.insert(model.GetImage(id).camera_id);
  const bool shared = used.size() == 1;
  Json j;
  // Every COLMAP model we write (pinhole, radial, OpenCV) is a perspective camera with radial
  // and tangential terms: nerfstudio's OPENCV.
  j["camera_model"] = "OPENCV";
  if (shared) AddIntrinsics(model.GetCamera(*used.begin()), &j);
  Json frames = Json::array();
  std::vector<const Image*> images;
  for (image_t id : model.RegImageIds()) images.push_back(&model.GetImage(id));
  std::sort(images.begin(), images.end(),
            [](const Image* a, const Image* b) { return a->name < b->name; });
  for (const Image* image : images) {
    Json f;
    f["file_path"] = images_prefix + "/" + image->name;
    const Eigen::Matrix4d c2w = NerfstudioCameraToWorld(image->cam_from_world);
    Json rows = Json::array();
    for (int r = 0; r < 4; ++r) rows.push_back({c2w(r, 0), c2w(r, 1), c2w(r, 2), c2w(r, 3)});
    f["transform_matrix"] = rows;
    f["colmap_im_id"] = image->image_id;
    if (!shared) AddIntrinsics(model.GetCamera(image->camera_id), &f);
    frames.push_back(f);
  }
  j["frames"] = frames;
  if (!ply_file_path.empty()) j["ply_file_path"] = ply_file_path;
  return j.dump(2) + "\n";
}

// --- undistorted -----------------------------------------------------------------------------

Camera UndistortedCamera(const Camera& camera) {
  Camera pinhole;
  pinhole.camera_id = camera.camera_id;
  pinhole.model_id = CameraModelId::kPinhole;
  pinhole.width = camera.width;
  pinhole.height = camera.height;
  pinhole.params = {camera.FocalLengthX(), camera.FocalLengthY(), camera.PrincipalPointX(),
                    camera.PrincipalPointY()};
  pinhole.has_prior_focal_length = camera.has_prior_focal_length;
  return pinhole;
}

BitmapU8 UndistortBitmap(const BitmapU8& image, const Camera& camera, const Camera& pinhole) {
  BitmapU8 out(pinhole.width, pinhole.height, image.channels, 0);
  const double fx = pinhole.FocalLengthX(), fy = pinhole.FocalLengthY();
  const double cx = pinhole.PrincipalPointX(), cy = pinhole.PrincipalPointY();
  for (int row = 0; row < out.height; ++row) {
    for (int col = 0; col < out.width; ++col) {
      // The pixel centre (COLMAP's convention: +0.5) as a ray, seen through the distorted camera.
      const Eigen::Vector3d ray((col + 0.5 - cx) / fx, (row + 0.5 - cy) / fy, 1.0);
      const Eigen::Vector2d src = camera.ImgFromCam(ray);
      // Back to array coordinates (pixel centres at integers) for bilinear interpolation.
      const double sx = src.x() - 0.5, sy = src.y() - 0.5;
      if (!(sx >= -0.5 && sy >= -0.5 && sx <= image.width - 0.5 && sy <= image.height - 0.5))
        continue;
      const double cxs = std::clamp(sx, 0.0, image.width - 1.0);
      const double cys = std::clamp(sy, 0.0, image.height - 1.0);
      const int x0 = std::min(static_cast<int>(cxs), image.width - 1);
      const int y0 = std::min(static_cast<int>(cys), image.height - 1);
      const int x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
      const double ax = cxs - x0, ay = cys - y0;
      for (int c = 0; c < image.channels; ++c) {
        const double v = (1 - ay) * ((1 - ax) * image(x0, y0, c) + ax * image(x1, y0, c)) +
                         ay * ((1 - ax) * image(x0, y1, c) + ax * image(x1, y1, c));
        out(col, row, c) = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
  }
  return out;
}

Reconstruction UndistortReconstruction(const Reconstruction& model) {
  Reconstruction out = model;
  for (const auto& [id, camera] : model.Cameras()) out.GetCamera(id) = UndistortedCamera(camera);
  for (const auto& [id, image] : model.Images()) {
    const Camera& camera = model.GetCamera(image.camera_id);
    const Camera& pinhole = out.GetCamera(image.camera_id);
    Image& moved = out.GetImage(id);
    for (Point2D& p : moved.points2D) {
      const Eigen::Vector2d n = camera.CamFromImg(p.xy);
      p.xy = pinhole.ImgFromCam(Eigen::Vector3d(n.x(), n.y(), 1.0));
    }
  }
  out.UpdatePointErrors();
  return out;
}

// --- the workspace ---------------------------------------------------------------------------

namespace {

std::string ModelDir(const Workspace& ws, int index) {
  return (fs::path(ws.SparseDir()) / std::to_string(index)).string();
}

Reconstruction ReadModel(const Workspace& ws, int index, std::string* dir) {
  *dir = ModelDir(ws, index);
  if (!IsColmapModelDir(*dir))
    throw InputError(*dir,
                     "no sparse model here (run `mvrecon reconstruct` or `mvrecon map` "
                     "on the workspace first)");
  Reconstruction model = ReadColmapModel(*dir);
  if (model.NumRegImages() == 0) throw InputError(*dir, "the model has no registered image");
  return model;
}

std::string ImagePath(const Workspace& ws, const std::string& name) {
  return (fs::path(ws.ImagesDir()) / name).string();
}

// Copies the image NAME of the workspace to DIR/images/NAME; throws InputError if it is missing.
void CopyImage(const Workspace& ws, const std::string& name, const std::string& dir) {
  const std::string src = ImagePath(ws, name);
  if (!fs::is_regular_file(src))
    throw InputError(src, "image \"" + name + "\" of the model is not in the input's images");
  const fs::path dst = fs::path(dir) / "images" / name;
  std::error_code ec;
  fs::create_directories(dst.parent_path(), ec);
  fs::copy_file(src, dst, fs::copy_options::overwrite_existing, ec);
  if (ec) throw WriteError(dst.string(), "cannot copy the image: " + ec.message());
}

std::vector<std::string> RegisteredNames(const Reconstruction& model) {
  std::vector<std::string> names;
  for (image_t id : model.RegImageIds()) names.push_back(model.GetImage(id).name);
  std::sort(names.begin(), names.end());
  return names;
}

PlyData PointCloud(const Reconstruction& model) {
  PlyData ply;
  for (const auto& [id, point] : model.Points3D()) {
    ply.vertices.push_back(point.xyz.cast<float>());
    ply.colors.push_back(point.color);
  }
  return ply;
}

void ExportNerfstudio(const Workspace& ws, const Reconstruction& model, const std::string& dir,
                      ExportSummary* s) {
  for (const std::string& name : RegisteredNames(model)) CopyImage(ws, name, dir);
  WritePly(dir + "/sparse_pc.ply", PointCloud(model));
  WriteStringAtomic(dir + "/transforms.json",
                    NerfstudioTransformsJson(model, "images", "sparse_pc.ply"));
  s->files = {"transforms.json", "images/", "sparse_pc.ply"};
}

void ExportUndistorted(const Workspace& ws, const Reconstruction& model, const std::string& dir,
                       ExportSummary* s) {
  const Reconstruction pinhole_model = UndistortReconstruction(model);
  for (image_t id : model.RegImageIds()) {
    const Image& image = model.GetImage(id);
    const std::string src = ImagePath(ws, image.name);
    if (!fs::is_regular_file(src))
      throw InputError(src,
                       "image \"" + image.name + "\" of the model is not in the input's images");
    const BitmapU8 bitmap = ReadBitmap(src);
    const Camera& camera = model.GetCamera(image.camera_id);
    if (bitmap.width != camera.width || bitmap.height != camera.height)
      throw InputError(src, 0, "size",
                       "the image is " + std::to_string(bitmap.width) + "x" +
                           std::to_string(bitmap.height) + ", its camera " +
                           std::to_string(camera.camera_id) + " " + std::to_string(camera.width) +
                           "x" + std::to_string(camera.height));
    WriteBitmap(dir + "/images/" + image.name,
                UndistortBitmap(bitmap, camera, pinhole_model.GetCamera(image.camera_id)));
  }
  WriteColmapBinary(dir + "/sparse/0", pinhole_model);
  s->files = {"images/", "sparse/0/cameras.bin", "sparse/0/images.bin", "sparse/0/points3D.bin"};
}

// COLMAP's default guess for an image without a known camera: SIMPLE_RADIAL, focal length 1.2
// times the larger side, principal point at the centre.
Camera GuessedCamera(camera_t id, int width, int height) {
  Camera camera = Camera::Create(id, CameraModelId::kSimpleRadial, 1.2 * std::max(width, height),
                                 width, height);
  camera.has_prior_focal_length = false;
  return camera;
}

void ExportColmapDatabase(const Workspace& ws, const Reconstruction* model, const std::string& dir,
                          ExportSummary* s) {
  const MatchSet matches = ReadMatchFile(ws.MatchFilePath());
  ColmapDatabaseContent db;
  camera_t next_camera_id = 1;
  if (model != nullptr) {
    for (const auto& [id, camera] : model->Cameras()) {
      Camera known = camera;
      // The model estimated it: COLMAP may start from it (and still refines it).
      known.has_prior_focal_length = true;
      db.cameras.push_back(known);
      next_camera_id = std::max(next_camera_id, id + 1);
    }
  }
  size_t missing = 0;
  for (size_t k = 0; k < matches.image_names.size(); ++k) {
    ColmapDatabaseImage image;
    image.image_id = static_cast<image_t>(k + 1);
    image.name = matches.image_names[k];
    image.features = ReadFeatureFile(ws.FeaturePath(image.name));
    const Image* in_model = model != nullptr ? model->FindImageWithName(image.name) : nullptr;
    if (in_model != nullptr) {
      image.camera_id = in_model->camera_id;
    } else {
      int width = image.features.image_width, height = image.features.image_height;
      if (width <= 0 || height <= 0) ReadBitmapSize(ImagePath(ws, image.name), &width, &height);
      db.cameras.push_back(GuessedCamera(next_camera_id, width, height));
      image.camera_id = next_camera_id++;
    }
    if (fs::is_regular_file(ImagePath(ws, image.name))) {
      CopyImage(ws, image.name, dir);
    } else {
      ++missing;
    }
    db.images.push_back(std::move(image));
  }
  if (missing > 0)
    LogWarning("{} of {} images are not in {}: COLMAP will map without their colours", missing,
               matches.image_names.size(), ws.ImagesDir());
  db.pairs = matches.pairs;
  WriteColmapDatabase(dir + "/database.db", db);
  s->num_images = db.images.size();
  s->num_cameras = db.cameras.size();
  s->num_pairs = db.pairs.size();
  s->files = {"database.db", "images/"};
}

}  // namespace

ExportSummary ExportWorkspace(const Workspace& ws, const ExportOptions& options) {
  options.Check();
  std::error_code ec;
  if (fs::equivalent(options.out_dir, ws.root(), ec))
    throw OptionError("out", "the output folder is the workspace itself: export next to it");
  ExportSummary s;
  Reconstruction model;
  bool have_model = false;
  if (options.format != ExportFormat::kColmapDatabase ||
      IsColmapModelDir(ModelDir(ws, options.model_index))) {
    model = ReadModel(ws, options.model_index, &s.model_dir);
    have_model = true;
    s.num_images = model.NumRegImages();
    s.num_cameras = model.NumCameras();
    s.num_points3D = model.NumPoints3D();
  }
  WriteDirMerged(options.out_dir, [&](const std::string& dir) {
    switch (options.format) {
      case ExportFormat::kNerfstudio:
        ExportNerfstudio(ws, model, dir, &s);
        break;
      case ExportFormat::kUndistorted:
        ExportUndistorted(ws, model, dir, &s);
        break;
      case ExportFormat::kColmapDatabase:
        ExportColmapDatabase(ws, have_model ? &model : nullptr, dir, &s);
        break;
    }
  });
  return s;
}

}  // namespace mvr
