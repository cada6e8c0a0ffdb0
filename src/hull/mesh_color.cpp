#include "mvr/hull/mesh_color.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/core/parallel.h"

namespace mvr {

void MeshColorOptions::Check() const {
  MVR_CHECK_OPTION(depth_tolerance > 0, "depth_tolerance", "must be > 0");
  MVR_CHECK_OPTION(splat_size >= 0, "splat_size", "must be >= 0");
  MVR_CHECK_OPTION(min_cosine >= 0 && min_cosine < 1, "min_cosine", "must be in [0, 1)");
}

size_t ColorMeshFromViews(const std::vector<HullView>& views, const std::vector<BitmapU8>& images,
                          const MeshColorOptions& options, PlyData* mesh) {
  options.Check();
  MVR_CHECK(views.size() == images.size());
  MVR_CHECK(mesh->normals.size() == mesh->vertices.size());
  const size_t nv = mesh->vertices.size();
  const size_t nviews = views.size();

  // Depth buffer of every usable view: nearest vertex depth per pixel.
  std::vector<std::vector<float>> depth(nviews);
  ParallelFor(
      0, static_cast<int64_t>(nviews),
      [&](int64_t vi) {
        const HullView& view = views[vi];
        const BitmapU8& img = images[vi];
        if (img.empty()) return;
        MVR_CHECK(img.width == view.camera.width && img.height == view.camera.height &&
                  img.channels == 3);
        const int W = img.width, H = img.height;
        std::vector<float>& zb = depth[vi];
        zb.assign(static_cast<size_t>(W) * H, std::numeric_limits<float>::infinity());
        const double f = view.camera.MeanFocalLength();
        for (size_t i = 0; i < nv; ++i) {
          const Eigen::Vector3d Xc = view.cam_from_world * mesh->vertices[i].cast<double>();
          if (!(Xc.z() > 0)) continue;
          const Eigen::Vector2d p = view.camera.ImgFromCam(Xc);
          if (!(p.x() >= 0 && p.y() >= 0 && p.x() < W && p.y() < H)) continue;
          const int r = static_cast<int>(std::ceil(0.5 * options.splat_size * f / Xc.z()));
          const int x = static_cast<int>(p.x()), y = static_cast<int>(p.y());
          const float z = static_cast<float>(Xc.z());
          for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy)
            for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) {
              float& d = zb[static_cast<size_t>(yy) * W + xx];
              d = std::min(d, z);
            }
        }
      },
      options.num_threads);

  mesh->colors.assign(nv, Eigen::Matrix<uint8_t, 3, 1>::Constant(options.unseen_grey));
  std::vector<uint8_t> seen(nv, 0);
  ParallelForRange(
      0, static_cast<int64_t>(nv), 4096,
      [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
          const Eigen::Vector3d X = mesh->vertices[i].cast<double>();
          const Eigen::Vector3d n = mesh->normals[i].cast<double>();
          Eigen::Vector3d sum = Eigen::Vector3d::Zero();
          double weight = 0;
          for (size_t vi = 0; vi < nviews; ++vi) {
            if (depth[vi].empty()) continue;
            const HullView& view = views[vi];
            const Eigen::Vector3d to_cam = view.cam_from_world.Center() - X;
            const double cosine = n.dot(to_cam.normalized());
            if (!(cosine > options.min_cosine)) continue;
            const Eigen::Vector3d Xc = view.cam_from_world * X;
            if (!(Xc.z() > 0)) continue;
            const Eigen::Vector2d p = view.camera.ImgFromCam(Xc);
            const BitmapU8& img = images[vi];
            if (!(p.x() >= 0 && p.y() >= 0 && p.x() < img.width && p.y() < img.height)) continue;
            const int x = static_cast<int>(p.x()), y = static_cast<int>(p.y());
            if (Xc.z() >
                depth[vi][static_cast<size_t>(y) * img.width + x] + options.depth_tolerance)
              continue;  // hidden
            // Bilinear colour (pixel centres at +0.5).
            const double u = std::clamp(p.x() - 0.5, 0.0, img.width - 1.0);
            const double w = std::clamp(p.y() - 0.5, 0.0, img.height - 1.0);
            const int x0 = std::min(static_cast<int>(u), img.width - 1);
            const int y0 = std::min(static_cast<int>(w), img.height - 1);
            const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
            const double a = u - x0, c = w - y0;
            Eigen::Vector3d rgb;
            for (int k = 0; k < 3; ++k) {
              rgb[k] = (1 - c) * ((1 - a) * img(x0, y0, k) + a * img(x1, y0, k)) +
                       c * ((1 - a) * img(x0, y1, k) + a * img(x1, y1, k));
            }
            sum += cosine * rgb;
            weight += cosine;
          }
          if (weight > 0) {
            const Eigen::Vector3d rgb = (sum / weight).array().round().min(255.0).max(0.0);
            mesh->colors[i] = rgb.cast<uint8_t>();
            seen[i] = 1;
          }
        }
      },
      options.num_threads);
  size_t unseen = 0;
  for (uint8_t s : seen) unseen += !s;
  return unseen;
}

}  // namespace mvr
