// mvrecon export: each format read back and checked against the model it was made from.
#include <sqlite3.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/colmap_model.h"
#include "mvr/pipeline/export.h"
#include "sfm_test_scenes.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// A workspace holding `model` as WS/sparse/0 and a plain image per registered image.
void WriteModelWorkspace(const Reconstruction& model, const std::string& ws) {
  WriteColmapText(ws + "/sparse/0", model);
  for (image_t id : model.RegImageIds()) {
    const Image& image = model.GetImage(id);
    const Camera& camera = model.GetCamera(image.camera_id);
    WriteBitmap(ws + "/images/" + image.name, BitmapU8(camera.width, camera.height, 3, 90));
  }
}

Reconstruction OrbitWithOpenCVCamera() {
  Reconstruction model = test::MakeOrbitGroundTruth(6, 200, 500, 640, 480, 3);
  Camera& camera = model.GetCamera(model.Cameras().begin()->first);
  camera.model_id = CameraModelId::kOpenCV;
  camera.params = {510.0, 495.0, 321.5, 238.25, -0.12, 0.03, 1e-3, -5e-4};
  return model;
}

TEST(Export, NerfstudioTransformsMatchTheModel) {
  test::TempDir dir;
  const std::string ws = dir.File("ws"), out = dir.File("out");
  const Reconstruction model = OrbitWithOpenCVCamera();
  WriteModelWorkspace(model, ws);
  ExportOptions options;
  options.format = ExportFormat::kNerfstudio;
  options.out_dir = out;
  const ExportSummary s = ExportWorkspace(Workspace(ws), options);
  EXPECT_EQ(s.num_images, 6u);

  const nlohmann::json j = ReadJson(out + "/transforms.json");
  EXPECT_EQ(j.at("camera_model"), "OPENCV");
  // One camera: its intrinsics at the top of the file.
  EXPECT_DOUBLE_EQ(j.at("fl_x").get<double>(), 510.0);
  EXPECT_DOUBLE_EQ(j.at("fl_y").get<double>(), 495.0);
  EXPECT_DOUBLE_EQ(j.at("cx").get<double>(), 321.5);
  EXPECT_DOUBLE_EQ(j.at("cy").get<double>(), 238.25);
  EXPECT_EQ(j.at("w").get<int>(), 640);
  EXPECT_EQ(j.at("h").get<int>(), 480);
  EXPECT_DOUBLE_EQ(j.at("k1").get<double>(), -0.12);
  EXPECT_DOUBLE_EQ(j.at("k2").get<double>(), 0.03);
  EXPECT_DOUBLE_EQ(j.at("p1").get<double>(), 1e-3);
  EXPECT_DOUBLE_EQ(j.at("p2").get<double>(), -5e-4);
  EXPECT_TRUE(fs::is_regular_file(out + "/" + j.at("ply_file_path").get<std::string>()));

  ASSERT_EQ(j.at("frames").size(), 6u);
  for (const nlohmann::json& f : j.at("frames")) {
    const std::string path = f.at("file_path");
    ASSERT_EQ(path.rfind("images/", 0), 0u) << path;
    EXPECT_TRUE(fs::is_regular_file(out + "/" + path)) << path;
    const Image* image = model.FindImageWithName(path.substr(7));
    ASSERT_NE(image, nullptr) << path;
    EXPECT_FALSE(f.contains("fl_x"));
    Eigen::Matrix4d c2w;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) c2w(r, c) = f.at("transform_matrix").at(r).at(c);
    // Camera centre, and the axes: nerfstudio's x is COLMAP's x, its y and z COLMAP's -y, -z.
    EXPECT_LT((c2w.block<3, 1>(0, 3) - image->ProjectionCenter()).norm(), 1e-9) << path;
    const Eigen::Matrix3d world_from_cam = image->cam_from_world.rotation.conjugate().matrix();
    EXPECT_LT((c2w.block<3, 1>(0, 0) - world_from_cam.col(0)).norm(), 1e-12) << path;
    EXPECT_LT((c2w.block<3, 1>(0, 1) + world_from_cam.col(1)).norm(), 1e-12) << path;
    EXPECT_LT((c2w.block<3, 1>(0, 2) + image->ViewingDirection()).norm(), 1e-12) << path;
    EXPECT_EQ(c2w.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  }
}

// Projects like nerfstudio does (OpenGL camera: looks down -z, y up), from the exported numbers
// alone, and compares with the model's own projection: the same pixel for every point an image
// observes.
TEST(Export, NerfstudioFramesProjectTheModelsPointsToItsObservationsPerFrameIntrinsics) {
  test::TempDir dir;
  const std::string ws = dir.File("ws"), out = dir.File("out");
  Reconstruction model = test::MakeOrbitGroundTruth(6, 300, 500, 640, 480, 5);
  // A second camera for the last three images: the intrinsics go on every frame.
  Camera second = Camera::Create(2, CameraModelId::kPinhole, 620.0, 640, 480);
  second.SetPrincipalPoint(330.0, 250.0);
  model.AddCamera(second);
  for (image_t id : model.RegImageIds())
    if (id > 3) model.GetImage(id).camera_id = 2;
  WriteModelWorkspace(model, ws);
  ExportOptions options;
  options.out_dir = out;
  ExportWorkspace(Workspace(ws), options);
  const nlohmann::json j = ReadJson(out + "/transforms.json");
  EXPECT_FALSE(j.contains("fl_x"));
  size_t checked = 0;
  for (const nlohmann::json& f : j.at("frames")) {
    const Image& image = *model.FindImageWithName(f.at("file_path").get<std::string>().substr(7));
    const Camera& camera = model.GetCamera(image.camera_id);
    EXPECT_DOUBLE_EQ(f.at("fl_x").get<double>(), camera.FocalLengthX());
    EXPECT_DOUBLE_EQ(f.at("cx").get<double>(), camera.PrincipalPointX());
    Eigen::Matrix4d c2w;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) c2w(r, c) = f.at("transform_matrix").at(r).at(c);
    const Eigen::Matrix4d w2c = c2w.inverse();
    const double fx = f.at("fl_x"), fy = f.at("fl_y"), cx = f.at("cx"), cy = f.at("cy");
    for (const auto& [pid, point] : model.Points3D()) {
      for (const TrackElement& el : point.track) {
        if (el.image_id != image.image_id) continue;
        const Eigen::Vector4d p = w2c * point.xyz.homogeneous();
        ASSERT_LT(p.z(), 0.0) << "a point in front of the camera has negative z in nerfstudio's";
        const Eigen::Vector2d pixel(cx + fx * p.x() / -p.z(), cy - fy * p.y() / -p.z());
        EXPECT_LT((pixel - camera.ImgFromCam(image.cam_from_world * point.xyz)).norm(), 1e-6);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 300u);
}

TEST(Export, WithoutAModelOrItsImagesIsAnInputErrorNamingTheFile) {
  test::TempDir dir;
  ExportOptions options;
  options.out_dir = dir.File("out");
  try {
    ExportWorkspace(Workspace(dir.File("empty")), options);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sparse/0"), std::string::npos) << e.what();
  }
  const Reconstruction model = test::MakeOrbitGroundTruth(3, 50, 500, 64, 48, 1);
  WriteColmapText(dir.File("ws/sparse/0"), model);
  try {
    ExportWorkspace(Workspace(dir.File("ws")), options);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(model.GetImage(1).name), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir.File("out/transforms.json")));
}

// --- undistorted -----------------------------------------------------------------------------

// Bright Gaussian spots at `pixels` (COLMAP pixel convention), on black.
BitmapU8 Spots(int width, int height, const std::vector<Eigen::Vector2d>& pixels, double sigma) {
  BitmapU8 image(width, height, 1, 0);
  for (const Eigen::Vector2d& q : pixels) {
    for (int y = std::max(0, int(q.y()) - 8); y < std::min(height, int(q.y()) + 9); ++y) {
      for (int x = std::max(0, int(q.x()) - 8); x < std::min(width, int(q.x()) + 9); ++x) {
        const double d2 = (Eigen::Vector2d(x + 0.5, y + 0.5) - q).squaredNorm();
        const double v = image(x, y) + 250.0 * std::exp(-d2 / (2 * sigma * sigma));
        image(x, y) = static_cast<uint8_t>(std::min(255.0, v));
      }
    }
  }
  return image;
}

// The intensity-weighted centre of the spot near `guess` (COLMAP pixel convention).
Eigen::Vector2d SpotCentre(const BitmapU8& image, const Eigen::Vector2d& guess) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double weight = 0;
  for (int y = int(guess.y()) - 6; y <= int(guess.y()) + 6; ++y) {
    for (int x = int(guess.x()) - 6; x <= int(guess.x()) + 6; ++x) {
      if (x < 0 || y < 0 || x >= image.width || y >= image.height) continue;
      const double w = image(x, y, 0);
      sum += w * Eigen::Vector2d(x + 0.5, y + 0.5);
      weight += w;
    }
  }
  return weight > 0 ? Eigen::Vector2d(sum / weight) : Eigen::Vector2d(-1e9, -1e9);
}

TEST(Export, UndistortedImagesShowThePointsWhereThePinholeModelProjectsThem) {
  test::TempDir dir;
  const std::string ws = dir.File("ws"), out = dir.File("out");
  Reconstruction model;
  Camera camera;
  camera.camera_id = 1;
  camera.model_id = CameraModelId::kOpenCV;
  camera.width = 640;
  camera.height = 480;
  camera.params = {500.0, 505.0, 318.0, 243.0, -0.15, 0.03, 1e-3, -5e-4};
  model.AddCamera(camera);
  Image image;
  image.image_id = 1;
  image.camera_id = 1;
  image.name = "view.png";
  std::vector<Eigen::Vector3d> points;
  for (int gy = 0; gy < 5; ++gy)
    for (int gx = 0; gx < 7; ++gx)
      points.emplace_back(-1.6 + gx * (3.2 / 6), -1.2 + gy * (2.4 / 4), 2.6);
  std::vector<Eigen::Vector2d> distorted;
  for (const Eigen::Vector3d& x : points) {
    distorted.push_back(camera.ImgFromCam(x));
    Point2D p;
    p.xy = distorted.back();
    image.points2D.push_back(p);
  }
  model.AddImage(image);
  model.RegisterImage(1, Rigid3d());
  for (point2D_t i = 0; i < points.size(); ++i) model.AddPoint3D(points[i], {{1, i}});
  WriteColmapText(ws + "/sparse/0", model);
  WriteBitmap(ws + "/images/view.png", Spots(640, 480, distorted, 1.5));

  ExportOptions options;
  options.format = ExportFormat::kUndistorted;
  options.out_dir = out;
  ExportWorkspace(Workspace(ws), options);

  // The layout of Gaussian-splatting trainers: images/NAME and sparse/0/*.bin, PINHOLE cameras.
  const Reconstruction pinhole = ReadColmapBinary(out + "/sparse/0");
  ASSERT_TRUE(fs::is_regular_file(out + "/sparse/0/points3D.bin"));
  const Camera& k = pinhole.GetCamera(1);
  ASSERT_EQ(k.model_id, CameraModelId::kPinhole);
  EXPECT_EQ(k.params, std::vector<double>({500.0, 505.0, 318.0, 243.0}));
  const BitmapU8 undistorted = ReadBitmap(out + "/images/view.png", 1);
  ASSERT_EQ(undistorted.width, 640);
  double largest_shift = 0;
  for (point2D_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d projected = k.ImgFromCam(points[i]);
    largest_shift = std::max(largest_shift, (projected - distorted[i]).norm());
    // The model's 2-D points moved to the pinhole projection of their 3-D points ...
    EXPECT_LT((pinhole.GetImage(1).points2D[i].xy - projected).norm(), 1e-6) << "point " << i;
    // ... and the image's spots with them.
    EXPECT_LT((SpotCentre(undistorted, projected) - projected).norm(), 0.3) << "point " << i;
  }
  // The distortion moves the outer points by far more than the tolerance: a copy would fail.
  EXPECT_GT(largest_shift, 10.0);
  EXPECT_LT(pinhole.ComputeMeanReprojectionError(), 1e-6);
}

// --- colmap-db -------------------------------------------------------------------------------

struct Db {
  sqlite3* db = nullptr;
  explicit Db(const std::string& path) {
    EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  }
  ~Db() { sqlite3_close(db); }
  int64_t Count(const std::string& table) {
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, ("SELECT COUNT(*) FROM " + table).c_str(), -1, &s, nullptr),
              SQLITE_OK);
    sqlite3_step(s);
    const int64_t n = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return n;
  }
};

template <typename T>
std::vector<T> Blob(sqlite3_stmt* s, int col) {
  std::vector<T> v(sqlite3_column_bytes(s, col) / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), sqlite3_column_blob(s, col), v.size() * sizeof(T));
  return v;
}

TEST(Export, ColmapDatabaseTablesHoldTheFeaturesAndMatches) {
  test::TempDir dir;
  const std::string ws = dir.File("ws"), out = dir.File("out");
  const Reconstruction gt = test::MakeOrbitGroundTruth(6, 800, 500, 640, 480, 7);
  test::SyntheticSfmInput input = test::MakeSfmInput(gt, {});
  // Descriptors of SIFT's shape (the synthetic keypoints come without), to see every byte back.
  for (size_t k = 0; k < input.features.size(); ++k) {
    FeatureSet& f = input.features[k];
    f.descriptors.resize(f.keypoints.size(), 128);
    for (Eigen::Index i = 0; i < f.descriptors.size(); ++i)
      f.descriptors.data()[i] = static_cast<uint8_t>((i * 131 + k * 7) % 251);
  }
  test::WriteSfmWorkspace(input, ws);
  WriteColmapText(ws + "/sparse/0", gt);
  ExportOptions options;
  options.format = ExportFormat::kColmapDatabase;
  options.out_dir = out;
  const ExportSummary s = ExportWorkspace(Workspace(ws), options);
  ASSERT_GT(input.matches.pairs.size(), 3u);
  EXPECT_EQ(s.num_pairs, input.matches.pairs.size());

  EXPECT_EQ(ColmapPairId(3, 1), 2147483647LL * 1 + 3);
  EXPECT_EQ(ColmapPairId(1, 3), ColmapPairId(3, 1));
  Db db(out + "/database.db");
  EXPECT_EQ(db.Count("cameras"), static_cast<int64_t>(gt.NumCameras()));
  EXPECT_EQ(db.Count("images"), 6);
  EXPECT_EQ(db.Count("keypoints"), 6);
  EXPECT_EQ(db.Count("descriptors"), 6);
  EXPECT_EQ(db.Count("matches"), static_cast<int64_t>(input.matches.pairs.size()));
  EXPECT_EQ(db.Count("two_view_geometries"), static_cast<int64_t>(input.matches.pairs.size()));

  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db.db,
                               "SELECT c.model, c.width, c.params, c.prior_focal_length FROM "
                               "cameras c JOIN images i ON i.camera_id = c.camera_id "
                               "WHERE i.name = ?",
                               -1, &st, nullptr),
            SQLITE_OK);
  const Image& first = gt.GetImage(1);
  sqlite3_bind_text(st, 1, first.name.c_str(), -1, SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  const Camera& camera = gt.GetCamera(first.camera_id);
  EXPECT_EQ(sqlite3_column_int(st, 0), static_cast<int>(camera.model_id));
  EXPECT_EQ(sqlite3_column_int(st, 1), camera.width);
  EXPECT_EQ(Blob<double>(st, 2), camera.params);
  EXPECT_EQ(sqlite3_column_int(st, 3), 1);
  sqlite3_finalize(st);

  ASSERT_EQ(sqlite3_prepare_v2(db.db,
                               "SELECT i.image_id, i.name, k.rows, k.cols, k.data, d.rows, "
                               "d.cols, d.data FROM images i JOIN keypoints k ON k.image_id = "
                               "i.image_id JOIN descriptors d ON d.image_id = i.image_id",
                               -1, &st, nullptr),
            SQLITE_OK);
  int images = 0;
  while (sqlite3_step(st) == SQLITE_ROW) {
    ++images;
    const image_t id = sqlite3_column_int(st, 0);
    ASSERT_GE(id, 1u);
    ASSERT_LE(id, 6u);
    EXPECT_EQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 1)),
              input.matches.ImageName(id));
    const FeatureSet& f = input.features[id - 1];
    ASSERT_EQ(sqlite3_column_int(st, 2), static_cast<int>(f.keypoints.size()));
    ASSERT_EQ(sqlite3_column_int(st, 3), 6);
    const std::vector<float> kp = Blob<float>(st, 4);
    ASSERT_EQ(kp.size(), 6 * f.keypoints.size());
    for (size_t i = 0; i < f.keypoints.size(); ++i) {
      const Keypoint& k = f.keypoints[i];
      ASSERT_EQ(kp[6 * i], k.x);
      ASSERT_EQ(kp[6 * i + 1], k.y);
      // The affine shape gives the scale and orientation back.
      ASSERT_NEAR(std::hypot(kp[6 * i + 2], kp[6 * i + 4]), k.scale, 1e-4 * k.scale);
      ASSERT_NEAR(std::atan2(kp[6 * i + 4], kp[6 * i + 2]), std::remainder(k.orientation, 2 * M_PI),
                  1e-4);
    }
    ASSERT_EQ(sqlite3_column_int(st, 5), f.descriptors.rows());
    ASSERT_EQ(sqlite3_column_int(st, 6), f.descriptors.cols());
    const std::vector<uint8_t> desc = Blob<uint8_t>(st, 7);
    ASSERT_EQ(desc.size(), 128 * f.keypoints.size());
    ASSERT_FALSE(desc.empty());
    EXPECT_EQ(std::memcmp(desc.data(), f.descriptors.data(), desc.size()), 0);
  }
  EXPECT_EQ(images, 6);
  sqlite3_finalize(st);

  ASSERT_EQ(sqlite3_prepare_v2(db.db,
                               "SELECT rows, cols, data, config, qvec, tvec, F FROM "
                               "two_view_geometries WHERE pair_id = ?",
                               -1, &st, nullptr),
            SQLITE_OK);
  for (const ImagePairMatches& p : input.matches.pairs) {
    sqlite3_bind_int64(st, 1, ColmapPairId(p.image_id2, p.image_id1));
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    const FeatureMatches& inliers = p.geometry.inlier_matches;
    ASSERT_EQ(sqlite3_column_int(st, 0), static_cast<int>(inliers.size()));
    ASSERT_EQ(sqlite3_column_int(st, 1), 2);
    const std::vector<uint32_t> m = Blob<uint32_t>(st, 2);
    ASSERT_EQ(m.size(), 2 * inliers.size());
    for (size_t i = 0; i < inliers.size(); ++i) {
      ASSERT_EQ(m[2 * i], inliers[i].idx1);
      ASSERT_EQ(m[2 * i + 1], inliers[i].idx2);
    }
    EXPECT_EQ(sqlite3_column_int(st, 3), static_cast<int>(p.geometry.config));
    const std::vector<double> q = Blob<double>(st, 4), t = Blob<double>(st, 5),
                              F = Blob<double>(st, 6);
    ASSERT_EQ(q.size(), 4u);
    ASSERT_EQ(t.size(), 3u);
    ASSERT_EQ(F.size(), 9u);
    const Rigid3d& pose = p.geometry.cam2_from_cam1;
    EXPECT_EQ(q, std::vector<double>(
                     {pose.rotation.w(), pose.rotation.x(), pose.rotation.y(), pose.rotation.z()}));
    EXPECT_EQ(t[2], pose.translation.z());
    EXPECT_EQ(F[1], p.geometry.F(0, 1));  // row-major
    EXPECT_EQ(F[3], p.geometry.F(1, 0));
    sqlite3_reset(st);
  }
  sqlite3_finalize(st);
}

}  // namespace
}  // namespace mvr
