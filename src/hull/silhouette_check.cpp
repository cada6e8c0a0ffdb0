#include "mvr/hull/silhouette_check.h"

#include <algorithm>
#include <cmath>

#include "mvr/core/parallel.h"

namespace mvr {

std::vector<SilhouetteAgreement> CompareWithSilhouettes(const PlyData& mesh,
                                                        const std::vector<HullView>& views,
                                                        int num_threads,
                                                        std::vector<BitmapU8>* projections) {
  std::vector<SilhouetteAgreement> out(views.size());
  if (projections) projections->assign(views.size(), BitmapU8());
  ParallelFor(
      0, static_cast<int64_t>(views.size()),
      [&](int64_t vi) {
        const HullView& view = views[vi];
        const int W = view.camera.width, H = view.camera.height;
        BitmapU8 cover(W, H, 1, 0);
        std::vector<Eigen::Vector2d> px(mesh.vertices.size());
        std::vector<uint8_t> ok(mesh.vertices.size());
        for (size_t i = 0; i < mesh.vertices.size(); ++i) {
          const Eigen::Vector3d Xc = view.cam_from_world * mesh.vertices[i].cast<double>();
          ok[i] = Xc.z() > 0;
          if (ok[i]) px[i] = view.camera.ImgFromCam(Xc);
        }
        for (const auto& f : mesh.faces) {
          if (!ok[f[0]] || !ok[f[1]] || !ok[f[2]]) continue;
          const Eigen::Vector2d &a = px[f[0]], &b = px[f[1]], &c = px[f[2]];
          // Pixel centres (x + 0.5, y + 0.5) inside the triangle's bounding box.
          const double xmin = std::min({a.x(), b.x(), c.x()}),
                       xmax = std::max({a.x(), b.x(), c.x()});
          const double ymin = std::min({a.y(), b.y(), c.y()}),
                       ymax = std::max({a.y(), b.y(), c.y()});
          if (!(xmax >= 0.5 && ymax >= 0.5 && xmin < W && ymin < H)) continue;
          const int x0 = std::max(0, static_cast<int>(std::ceil(xmin - 0.5)));
          const int x1 = std::min(W - 1, static_cast<int>(std::floor(xmax - 0.5)));
          const int y0 = std::max(0, static_cast<int>(std::ceil(ymin - 0.5)));
          const int y1 = std::min(H - 1, static_cast<int>(std::floor(ymax - 0.5)));
          if (x0 > x1 || y0 > y1) continue;  // covers no pixel centre
          const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
          if (area == 0) continue;
          const double s = area > 0 ? 1.0 : -1.0;
          // Edge functions e(p) = s * cross(v - u, p - u), stepped along x.
          auto coeffs = [&](const Eigen::Vector2d& u, const Eigen::Vector2d& v, double* A,
                            double* B, double* C) {
            *A = -s * (v.y() - u.y());
            *B = s * (v.x() - u.x());
            *C = -(*A) * u.x() - (*B) * u.y();
          };
          double A0, B0, C0, A1, B1, C1, A2, B2, C2;
          coeffs(a, b, &A0, &B0, &C0);
          coeffs(b, c, &A1, &B1, &C1);
          coeffs(c, a, &A2, &B2, &C2);
          for (int y = y0; y <= y1; ++y) {
            const double py = y + 0.5;
            uint8_t* row = cover.Row(y);
            for (int x = x0; x <= x1; ++x) {
              const double pxc = x + 0.5;
              if (A0 * pxc + B0 * py + C0 >= 0 && A1 * pxc + B1 * py + C1 >= 0 &&
                  A2 * pxc + B2 * py + C2 >= 0)
                row[x] = 255;
            }
          }
        }
        size_t both = 0, proj = 0, mask = 0;
        for (size_t i = 0; i < cover.data.size(); ++i) {
          const bool p = cover.data[i] != 0, m = view.silhouette.data[i] != 0;
          both += p && m;
          proj += p;
          mask += m;
        }
        SilhouetteAgreement& r = out[vi];
        r.name = view.name;
        const size_t uni = proj + mask - both;
        r.iou = uni > 0 ? static_cast<double>(both) / uni : 1.0;
        r.projection_outside = proj > 0 ? static_cast<double>(proj - both) / proj : 0.0;
        r.mask_uncovered = mask > 0 ? static_cast<double>(mask - both) / mask : 0.0;
        if (projections) (*projections)[vi] = std::move(cover);
      },
      num_threads);
  return out;
}

}  // namespace mvr
