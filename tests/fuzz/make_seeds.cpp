// Writes the seed corpus of every fuzz target (tests/fuzz/corpus/NAME/) with the project's own
// writers, so that the seeds are valid files of today's formats:
//   build-fuzz/bin/fuzz_make_seeds tests/fuzz/corpus
// The hand-written seeds (big-endian PLY and PFM, an image header over the pixel limit, configs,
// scenes) are written here too. Run it again after a format changes, and commit the result.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "mvr/core/reconstruction.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
#include "mvr/pipeline/stage.h"

namespace fs = std::filesystem;
using namespace mvr;

namespace {

std::string g_root;
std::string g_tmp;

void Put(const std::string& target, const std::string& name, const std::string& bytes) {
  const fs::path dir = fs::path(g_root) / target;
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string Read(const std::string& path) {
  return ReadFileToString(path);
}

// Three cameras of different models, three registered images, four points seen in two or three.
Reconstruction SmallModel(CameraModelId second_model) {
  Reconstruction rec;
  rec.AddCamera(Camera::Create(1, CameraModelId::kPinhole, 500.25, 64, 48));
  Camera c2 = Camera::Create(2, second_model, 420.5, 80, 60);
  for (size_t k = 3; k < c2.params.size(); ++k) c2.params[k] = 0.01 * k;
  rec.AddCamera(c2);
  for (image_t id = 1; id <= 3; ++id) {
    Image image;
    image.image_id = id;
    image.camera_id = id == 3 ? 2 : 1;
    image.name = "img" + std::to_string(id) + (id == 2 ? " with space.png" : ".png");
    image.registered = true;
    image.cam_from_world = Rigid3d(Eigen::Quaterniond(1, 0.01 * id, -0.02, 0.03).normalized(),
                                   Eigen::Vector3d(0.1 * id, -0.2, 1.5));
    for (int k = 0; k < 5; ++k) {
      Point2D p;
      p.xy = Eigen::Vector2d(3.5 + 7 * k, 40.25 - 5 * k + id);
      image.points2D.push_back(p);
    }
    rec.AddImage(image);
  }
  for (int k = 0; k < 4; ++k) {
    Track track;
    for (image_t id = 1; id <= (k % 2 ? 3u : 2u); ++id) track.push_back({id, point2D_t(k)});
    rec.AddPoint3D(Eigen::Vector3d(0.1 * k, -0.3, 2.0 + k), track, Color(10 * k, 200, 33));
  }
  return rec;
}

// points3D.txt with its first point's last track element listed again: the readers' error for a
// repeated observation.
std::string RepeatLastTrackElementOfFirstPoint(const std::string& points) {
  size_t begin = 0;
  while (begin < points.size() && points[begin] == '#') begin = points.find('\n', begin) + 1;
  const size_t end = points.find('\n', begin);
  const std::string line = points.substr(begin, end - begin);
  const size_t last_pair = line.rfind(' ', line.rfind(' ') - 1);
  return points.substr(0, end) + line.substr(last_pair) + points.substr(end);
}

void ColmapSeeds() {
  const std::string dir = g_tmp + "/model";
  int n = 0;
  for (CameraModelId model : {CameraModelId::kSimpleRadial, CameraModelId::kOpenCV}) {
    const Reconstruction rec = SmallModel(model);
    fs::remove_all(dir);
    WriteColmapText(dir, rec);
    const std::string c = Read(dir + "/cameras.txt"), i = Read(dir + "/images.txt"),
                      p = Read(dir + "/points3D.txt");
    Put("colmap_text", "model" + std::to_string(n) + ".txt", c + "\n%%\n" + i + "\n%%\n" + p);
    WriteColmapBinary(dir, rec);
    const std::string cb = Read(dir + "/cameras.bin"), ib = Read(dir + "/images.bin"),
                      pb = Read(dir + "/points3D.bin");
    Put("colmap_binary", "model" + std::to_string(n) + ".bin",
        cb + "%%BIN%%" + ib + "%%BIN%%" + pb);
    if (n == 0) {
      Put("colmap_text", "repeated_track.txt",
          c + "\n%%\n" + i + "\n%%\n" + RepeatLastTrackElementOfFirstPoint(p));
      // Cameras and poses only (no points3D file).
      Reconstruction poses;
      for (const auto& [id, cam] : rec.Cameras()) poses.AddCamera(cam);
      for (const auto& [id, image] : rec.Images()) {
        Image copy = image;
        for (Point2D& pt : copy.points2D) pt.point3D_id = kInvalidPoint3DId;
        poses.AddImage(copy);
      }
      fs::remove_all(dir);
      WriteColmapText(dir, poses);
      Put("colmap_text", "poses.txt",
          Read(dir + "/cameras.txt") + "\n%%\n" + Read(dir + "/images.txt") + "\n%%\n");
      WriteColmapBinary(dir, poses);
      Put("colmap_binary", "poses.bin",
          Read(dir + "/cameras.bin") + "%%BIN%%" + Read(dir + "/images.bin") + "%%BIN%%");
    }
    ++n;
  }
}

void PlySeeds() {
  PlyData cloud;
  for (int k = 0; k < 6; ++k) {
    cloud.vertices.emplace_back(0.5f * k, -1.25f + k, 3.0f - 0.5f * k);
    cloud.normals.emplace_back(0.f, 0.f, 1.f);
    cloud.colors.emplace_back(uint8_t(40 * k), uint8_t(255 - 40 * k), uint8_t(7));
  }
  const std::string path = g_tmp + "/seed.ply";
  WritePly(path, cloud, PlyFormat::kAscii);
  Put("ply", "cloud_ascii.ply", Read(path));
  WritePly(path, cloud, PlyFormat::kBinaryLittleEndian);
  Put("ply", "cloud_binary.ply", Read(path));
  PlyData mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 1}};
  mesh.faces = {{0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}, {0, 2, 1}, {0, 3, 2}};
  WritePly(path, mesh, PlyFormat::kBinaryLittleEndian);
  Put("ply", "mesh_binary.ply", Read(path));
  WritePly(path, mesh, PlyFormat::kAscii);
  Put("ply", "mesh_ascii.ply", Read(path));
  // Big-endian, doubles, a quad (fan-triangulated), an unknown element and property.
  std::string be =
      "ply\nformat binary_big_endian 1.0\ncomment hand-written\nelement vertex 4\n"
      "property double x\nproperty double y\nproperty double z\nproperty uchar quality\n"
      "element face 1\nproperty list uchar int vertex_indices\nelement extra 1\n"
      "property short w\nend_header\n";
  auto be_bytes = [&](const void* v, size_t n) {
    const auto* b = static_cast<const unsigned char*>(v);
    for (size_t i = 0; i < n; ++i) be.push_back(static_cast<char>(b[n - 1 - i]));
  };
  for (int k = 0; k < 4; ++k) {
    const double xyz[3] = {double(k & 1), double(k >> 1), 0.25 * k};
    for (double d : xyz) be_bytes(&d, 8);
    be.push_back(static_cast<char>(k));
  }
  be.push_back(4);
  for (int32_t i : {0, 1, 3, 2}) be_bytes(&i, 4);
  const int16_t w = -3;
  be_bytes(&w, 2);
  Put("ply", "quad_big_endian.ply", be);
}

void PfmSeeds() {
  const std::string path = g_tmp + "/seed.pfm";
  BitmapF grey(5, 4, 1);
  for (size_t i = 0; i < grey.data.size(); ++i) grey.data[i] = 0.5f * i - 3.f;
  WritePfm(path, grey);
  Put("pfm", "grey.pfm", Read(path));
  BitmapF rgb(3, 2, 3);
  for (size_t i = 0; i < rgb.data.size(); ++i) rgb.data[i] = 1.0f / (i + 1);
  WritePfm(path, rgb);
  Put("pfm", "rgb.pfm", Read(path));
  std::string be = "Pf\n2 2\n1.0\n";
  for (float f : {1.f, 2.f, -0.5f, 1e-3f}) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    u = __builtin_bswap32(u);
    be.append(reinterpret_cast<const char*>(&u), 4);
  }
  Put("pfm", "big_endian.pfm", be);
}

void FeatureSeeds() {
  const std::string path = g_tmp + "/seed.feat";
  for (int dim : {128, 32, 0}) {
    FeatureSet f;
    f.detector = dim == 128 ? "sift" : dim == 32 ? "harris" : "none";
    f.image_width = 640;
    f.image_height = 480;
    const int n = dim == 0 ? 0 : 4;
    for (int k = 0; k < n; ++k) f.keypoints.push_back({10.5f * k, 20.f, 1.6f, 0.3f * k, 0.01f});
    f.descriptors.resize(n, dim);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < dim; ++c) f.descriptors(r, c) = static_cast<uint8_t>(r * 31 + c);
    WriteFeatureFile(path, f);
    Put("feature_file", f.detector + ".feat", Read(path));
  }
}

void MatchSeeds() {
  const std::string path = g_tmp + "/matches.bin";
  MatchSet m;
  m.image_names = {"a.png", "b.png", "c.png"};
  for (auto [i, j] : {std::pair<image_t, image_t>{1, 2}, {1, 3}, {2, 3}}) {
    ImagePairMatches p;
    p.image_id1 = i;
    p.image_id2 = j;
    for (point2D_t k = 0; k < 3; ++k) p.raw_matches.push_back({k, point2D_t(k + i)});
    p.geometry.config = i == 1 ? TwoViewConfig::kCalibrated : TwoViewConfig::kPlanar;
    p.geometry.num_raw_matches = 3;
    p.geometry.F = Eigen::Matrix3d::Identity() * 0.5;
    p.geometry.tri_angle_deg = 4.5;
    p.geometry.inlier_matches = {p.raw_matches[0], p.raw_matches[2]};
    m.pairs.push_back(p);
  }
  WriteMatchFile(path, m);
  Put("match_file", "three_images.bin", Read(path));
  m.pairs.clear();
  WriteMatchFile(path, m);
  Put("match_file", "no_pairs.bin", Read(path));
}

void ImageSeeds() {
  BitmapU8 grey(16, 12, 1), rgb(12, 8, 3);
  for (size_t i = 0; i < grey.data.size(); ++i) grey.data[i] = static_cast<uint8_t>(i * 7);
  for (size_t i = 0; i < rgb.data.size(); ++i) rgb.data[i] = static_cast<uint8_t>(i * 13);
  for (const char* ext : {"png", "jpg", "bmp", "tif", "pgm"}) {
    const std::string path = g_tmp + "/seed." + ext;
    WriteBitmap(path, grey);
    Put("image", std::string("grey.") + ext, Read(path));
  }
  for (const char* ext : {"png", "jpg", "ppm"}) {
    const std::string path = g_tmp + "/seed." + ext;
    WriteBitmap(path, rgb);
    Put("image", std::string("rgb.") + ext, Read(path));
  }
  Bitmap<uint16_t> deep(6, 5, 1);
  for (size_t i = 0; i < deep.data.size(); ++i) deep.data[i] = static_cast<uint16_t>(i * 2000);
  WriteBitmap16(g_tmp + "/seed16.png", deep);
  Put("image", "grey16.png", Read(g_tmp + "/seed16.png"));
  // The PNG of the issue: a small file whose header claims 60000 x 60000 pixels.
  std::string png = Read(g_tmp + "/seed.png");
  const unsigned char size[8] = {0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60};
  png.replace(16, 8, reinterpret_cast<const char*>(size), 8);
  Put("image", "claims_60000x60000.png", png);
}

void StampSeeds() {
  const std::string dir = g_tmp + "/stage";
  fs::create_directories(dir);
  WriteStageStamp(dir, "features", "0123456789abcdef",
                  {{"a.feat", 10, 0x1234}, {"sub/b.feat", 99, 0xfedcba9876543210ull}});
  Put("stamp", "finished.json", Read(dir + "/stamp.json"));
  WriteStageStamp(dir, "matching", "feedface");
  Put("stamp", "finished_no_outputs.json", Read(dir + "/stamp.json"));
  WriteRunningStamp(dir, "sparse", 1700000000123456789, {{"0/cameras.txt", 120, 42}});
  Put("stamp", "running.json", Read(dir + "/stamp.json"));
  Put("stamp", "older.json", "{\"stage\": \"features\", \"key\": \"abc\"}\n");
}

void ConfigSeeds() {
  Put("config", "all_types.json",
      "{\n  // every option type of the fuzz table\n  \"features\": {\"count\": 12, \"big\": "
      "-9000000000, \"seed\": 18446744073709551615, \"ratio\": 0.25, \"flag\": true, \"mode\": "
      "\"fast\"},\n  \"matching\": {},\n  \"sparse\": null\n}\n");
  Put("config", "default.config.json",
      "{\n  \"stereo\": {\"mode\": \"exact\", \"count\": 6},\n  \"hull\": {\"count\": 256}\n}\n");
  Put("config", "errors.json", "{\"features\": {\"count\": 4294967396, \"mode\": \"slow\"}}");
}

void SceneSeeds(const std::string& datasets) {
  for (const char* name : {"turntable.json", "smoke.json", "stereo.json"}) {
    Put("scene", name, Read(datasets + "/" + name));
  }
  Put("scene", "mesh_object.json",
      "{\n  \"camera\": {\"width\": 64, \"height\": 48, \"fov_deg\": 60},\n"
      "  \"objects\": [{\"shape\": \"mesh\", \"file\": \"mesh.obj\", \"material\": {\"diffuse\": "
      "\"#808080\"}}],\n  \"lights\": [{\"type\": \"ambient\", \"intensity\": 0.5}],\n"
      "  \"paths\": [{\"type\": \"turntable\", \"num_views\": 4, \"radius\": 3, \"height\": 1}]\n}"
      "\n%%MESH%%\n" +
          Read(datasets + "/meshes/pyramid.obj"));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR (tests/fuzz/corpus)\n", argv[0]);
    return 2;
  }
  g_root = argv[1];
  g_tmp = (fs::temp_directory_path() / ("mvr-seeds-" + std::to_string(::getpid()))).string();
  fs::create_directories(g_tmp);
  const std::string datasets = (fs::path(g_root) / "../../../datasets-synthetic").string();
  ColmapSeeds();
  PlySeeds();
  PfmSeeds();
  FeatureSeeds();
  MatchSeeds();
  ImageSeeds();
  StampSeeds();
  ConfigSeeds();
  SceneSeeds(datasets);
  fs::remove_all(g_tmp);
  return 0;
}
