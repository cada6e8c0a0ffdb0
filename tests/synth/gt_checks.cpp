#include "gt_checks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "mvr/core/random.h"
#include "mvr/core/triangle_distance.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"

namespace mvr::test {
namespace {

std::string Stem(const std::string& name) {
  const size_t dot = name.rfind('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

const Image& ImageByIndex(const Reconstruction& rec, int index) {
  return rec.GetImage(static_cast<image_t>(index + 1));
}

Eigen::Vector3f Bilinear(const BitmapU8& img, double x, double y) {
  // COLMAP coordinates: pixel centres at +0.5.
  const double fx = x - 0.5, fy = y - 0.5;
  const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
  const double ax = fx - x0, ay = fy - y0;
  Eigen::Vector3f out = Eigen::Vector3f::Zero();
  for (int dy = 0; dy <= 1; ++dy) {
    for (int dx = 0; dx <= 1; ++dx) {
      const int xi = std::clamp(x0 + dx, 0, img.width - 1),
                yi = std::clamp(y0 + dy, 0, img.height - 1);
      const double w = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
      for (int c = 0; c < 3; ++c) out[c] += static_cast<float>(w * img(xi, yi, c));
    }
  }
  return out;
}

}  // namespace

std::string ReadManifestText(const std::string& dir) {
  return ReadFileToString(dir + "/manifest.json");
}

std::string ImageName(const std::string& dir, int index) {
  const nlohmann::json m = nlohmann::json::parse(ReadManifestText(dir));
  return m["images"].at(index).get<std::string>();
}

ProjectionCheck CheckProjections(const std::string& dir) {
  const Reconstruction rec = ReadColmapText(dir + "/gt");
  ProjectionCheck out;
  out.num_points = rec.NumPoints3D();
  for (const auto& [id, point] : rec.Points3D()) {
    for (const TrackElement& el : point.track) {
      const Image& image = rec.GetImage(el.image_id);
      const Camera& camera = rec.GetCamera(image.camera_id);
      const Eigen::Vector3d pc = image.cam_from_world * point.xyz;
      const Eigen::Vector2d xy = camera.ImgFromCam(pc);
      out.max_error_px =
          std::max(out.max_error_px, (xy - image.points2D[el.point2D_idx].xy).norm());
      ++out.num_observations;
    }
  }
  out.mean_track_length = rec.ComputeMeanTrackLength();
  return out;
}

double NearestTriangleDistance(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[f[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[f[2]].cast<double>();
    // Cheap reject by the triangle's bounding box.
    const Eigen::Vector3d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const Eigen::Vector3d outside = (lo - p).cwiseMax(p - hi).cwiseMax(Eigen::Vector3d::Zero());
    if (outside.norm() >= best) continue;
    best = std::min(best, PointTriangleDistance(p, a, b, c));
  }
  return best;
}

double MaxUnprojectionDistance(const std::string& dir, const std::vector<int>& image_indices,
                               int samples, uint64_t seed, double* max_abs_distance) {
  const Reconstruction rec = ReadColmapText(dir + "/gt");
  const PlyData ply = ReadPly(dir + "/gt/mesh.ply");
  TriangleMesh mesh;
  mesh.vertices = ply.vertices;
  mesh.faces = ply.faces;
  Rng rng(seed);
  double worst = 0.0, worst_abs = 0.0;
  for (int index : image_indices) {
    const Image& image = ImageByIndex(rec, index);
    const Camera& camera = rec.GetCamera(image.camera_id);
    const BitmapF depth = ReadPfm(dir + "/gt/depth/" + Stem(image.name) + ".pfm");
    int found = 0;
    for (int attempt = 0; attempt < 50 * samples && found < samples; ++attempt) {
      const int x = static_cast<int>(rng.UniformInt(0, depth.width - 1));
      const int y = static_cast<int>(rng.UniformInt(0, depth.height - 1));
      const float z = depth(x, y);
      if (!std::isfinite(z)) continue;
      ++found;
      const Eigen::Vector2d uv = camera.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
      const Eigen::Vector3d p_cam(uv.x() * z, uv.y() * z, z);
      const Eigen::Vector3d p = image.cam_from_world.Inverse() * p_cam;
      const double d = NearestTriangleDistance(mesh, p);
      worst = std::max(worst, d / z);
      worst_abs = std::max(worst_abs, d);
    }
  }
  if (max_abs_distance) *max_abs_distance = worst_abs;
  return worst;
}

PhotometricCheck WarpCompare(const std::string& dir, int a, int b,
                             const Reconstruction* model_override) {
  const Reconstruction loaded = model_override ? Reconstruction() : ReadColmapText(dir + "/gt");
  const Reconstruction& rec = model_override ? *model_override : loaded;
  const Image& ia = ImageByIndex(rec, a);
  const Image& ib = ImageByIndex(rec, b);
  const Camera& camera = rec.GetCamera(ia.camera_id);
  const BitmapU8 img_a = ReadBitmap(dir + "/images/" + ia.name, 3);
  const BitmapU8 img_b = ReadBitmap(dir + "/images/" + ib.name, 3);
  const BitmapF depth_a = ReadPfm(dir + "/gt/depth/" + Stem(ia.name) + ".pfm");
  const BitmapF depth_b = ReadPfm(dir + "/gt/depth/" + Stem(ib.name) + ".pfm");
  const Rigid3d b_from_a = ib.cam_from_world * ia.cam_from_world.Inverse();
  auto smooth = [](const BitmapF& d, int x, int y) {
    const float z = d(x, y);
    if (!std::isfinite(z)) return false;
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        const int xi = std::clamp(x + dx, 0, d.width - 1), yi = std::clamp(y + dy, 0, d.height - 1);
        const float n = d(xi, yi);
        if (!std::isfinite(n) || std::abs(n - z) > 0.02f * z) return false;
      }
    }
    return true;
  };
  PhotometricCheck out;
  double sum = 0.0;
  size_t within = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      if (!smooth(depth_a, x, y)) continue;
      const float z = depth_a(x, y);
      const Eigen::Vector2d uv = camera.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
      const Eigen::Vector3d pb = b_from_a * Eigen::Vector3d(uv.x() * z, uv.y() * z, z);
      if (pb.z() <= 0) continue;
      const Eigen::Vector2d xb = camera.ImgFromCam(pb);
      if (!(xb.x() >= 1 && xb.y() >= 1 && xb.x() < camera.width - 1 && xb.y() < camera.height - 1))
        continue;
      const int bx = static_cast<int>(xb.x()), by = static_cast<int>(xb.y());
      if (!smooth(depth_b, bx, by)) continue;
      if (std::abs(depth_b(bx, by) - pb.z()) > 0.01 * pb.z()) continue;
      const Eigen::Vector3f cb = Bilinear(img_b, xb.x(), xb.y());
      float err = 0.0f, worst = 0.0f;
      for (int c = 0; c < 3; ++c) {
        const float e = std::abs(cb[c] - static_cast<float>(img_a(x, y, c)));
        err += e;
        worst = std::max(worst, e);
      }
      sum += err / 3.0;
      within += worst < 20.0f;
      ++out.covisible;
    }
  }
  if (out.covisible > 0) {
    out.mean_abs_error = sum / out.covisible;
    out.fraction_within = static_cast<double>(within) / out.covisible;
  }
  return out;
}

StereoCheck CheckStereoPairs(const std::string& dir) {
  const Reconstruction rec = ReadColmapText(dir + "/gt");
  StereoCheck out;
  const std::string text = ReadFileToString(dir + "/stereo_pairs.txt");
  std::istringstream lines(text);
  std::string left_name, right_name;
  double baseline;
  double color_sum = 0.0;
  size_t color_n = 0;
  while (lines >> left_name >> right_name >> baseline) {
    ++out.num_pairs;
    const Image* left = rec.FindImageWithName(left_name);
    const Image* right = rec.FindImageWithName(right_name);
    if (!left || !right) throw std::runtime_error("stereo pair names unknown images");
    const Camera& cam = rec.GetCamera(left->camera_id);
    const BitmapF disp = ReadPfm(dir + "/gt/disparity/" + Stem(left_name) + ".pfm");
    const BitmapF depth = ReadPfm(dir + "/gt/depth/" + Stem(left_name) + ".pfm");
    const BitmapU8 nonocc = ReadBitmap(dir + "/gt/nonocc/" + Stem(left_name) + ".png", 1);
    const BitmapU8 limg = ReadBitmap(dir + "/images/" + left_name, 3);
    const BitmapU8 rimg = ReadBitmap(dir + "/images/" + right_name, 3);
    const Rigid3d world_from_left = left->cam_from_world.Inverse();
    for (int y = 0; y < cam.height; ++y) {
      for (int x = 0; x < cam.width; ++x) {
        const float z = depth(x, y), d = disp(x, y);
        if (std::isfinite(z) != std::isfinite(d)) {
          out.max_relative_error = std::numeric_limits<double>::infinity();
          continue;
        }
        if (!std::isfinite(z)) continue;
        out.max_relative_error =
            std::max(out.max_relative_error, std::abs(d - cam.FocalLengthX() * baseline / z) / d);
        out.max_disparity = std::max(out.max_disparity, static_cast<double>(d));
        if (nonocc(x, y) == 0) continue;
        const Eigen::Vector2d uv = cam.CamFromImg(Eigen::Vector2d(x + 0.5, y + 0.5));
        const Eigen::Vector3d p = world_from_left * Eigen::Vector3d(uv.x() * z, uv.y() * z, z);
        const Eigen::Vector2d xr = cam.ImgFromCam(right->cam_from_world * p);
        out.max_column_error = std::max(out.max_column_error, std::abs(xr.x() - (x + 0.5 - d)));
        out.max_row_error = std::max(out.max_row_error, std::abs(xr.y() - (y + 0.5)));
        ++out.checked;
        if (xr.x() >= 1 && xr.x() < cam.width - 1) {
          const Eigen::Vector3f c = Bilinear(rimg, xr.x(), y + 0.5);
          for (int ch = 0; ch < 3; ++ch) color_sum += std::abs(c[ch] - limg(x, y, ch));
          color_n += 3;
        }
      }
    }
  }
  out.mean_abs_color_error = color_n ? color_sum / color_n : 0.0;
  return out;
}

double MaskCoverageOfObjectVertices(const std::string& dir, double* mask_fraction) {
  const Reconstruction rec = ReadColmapText(dir + "/gt");
  const PlyData mesh = ReadPly(dir + "/gt/object_mesh.ply");
  size_t inside = 0, covered = 0, mask_on = 0, mask_total = 0;
  for (const auto& [id, image] : rec.Images()) {
    const Camera& cam = rec.GetCamera(image.camera_id);
    const BitmapU8 mask = ReadBitmap(dir + "/masks/" + image.name, 1);
    for (uint8_t v : mask.data) mask_on += v == 255;
    mask_total += mask.data.size();
    for (size_t i = 0; i < mesh.vertices.size(); i += 7) {
      const Eigen::Vector3d pc = image.cam_from_world * mesh.vertices[i].cast<double>();
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d xy = cam.ImgFromCam(pc);
      const int px = static_cast<int>(std::floor(xy.x())),
                py = static_cast<int>(std::floor(xy.y()));
      if (px < 1 || py < 1 || px >= cam.width - 1 || py >= cam.height - 1) continue;
      ++inside;
      bool hit = false;
      for (int dy = -1; dy <= 1 && !hit; ++dy)
        for (int dx = -1; dx <= 1 && !hit; ++dx) hit = mask(px + dx, py + dy) == 255;
      covered += hit;
    }
  }
  if (mask_fraction) *mask_fraction = mask_total ? static_cast<double>(mask_on) / mask_total : 0.0;
  return inside ? static_cast<double>(covered) / inside : 0.0;
}

}  // namespace mvr::test
