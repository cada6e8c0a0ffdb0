#include "synth/ground_truth.h"

#include <cmath>
#include <limits>

#include "mvr/core/parallel.h"
#include "synth/noise.h"

namespace mvr::synth {
namespace {

// The last part of a visibility ray that is not tested, relative to its length: keeps the
// surface the point lies on from occluding it.
constexpr double kVisibilityEpsilon = 1e-4;
// A surface seen at more than ~87 degrees from its normal does not count as seen.
constexpr double kMinCosine = 0.05;

struct Candidate {
  Eigen::Vector3d xyz;
  Color color;
  std::vector<std::pair<int, Eigen::Vector2d>> observations;  // (view, pixel)
};

}  // namespace

bool ObservePoint(const SceneDescription& scene, const RayScene& rays, const ViewRenderer& renderer,
                  const Eigen::Vector3d& p, const Eigen::Vector3d& n, int view,
                  Eigen::Vector2d* pixel) {
  const Rigid3d& cam_from_world = scene.views[view].cam_from_world;
  const Eigen::Vector3d pc = cam_from_world * p;
  if (pc.z() <= 1e-9) return false;
  if (std::hypot(pc.x() / pc.z(), pc.y() / pc.z()) > 1.01 * renderer.max_normalized_radius())
    return false;
  const Camera& cam = scene.camera;
  *pixel = cam.ImgFromCam(pc);
  if (!(pixel->x() >= 0 && pixel->y() >= 0 && pixel->x() < cam.width && pixel->y() < cam.height))
    return false;
  const Eigen::Vector3d center = cam_from_world.Center();
  const Eigen::Vector3d to_camera = center - p;
  const double dist = to_camera.norm();
  if (n.dot(to_camera) <= kMinCosine * dist) return false;
  const Eigen::Vector3f dir = (p - center).cast<float>();
  return !rays.Occluded(center.cast<float>(), dir, 0.0f,
                        static_cast<float>(1.0 - kVisibilityEpsilon));
}

Reconstruction BuildGroundTruthModel(const SceneDescription& scene, const RayScene& rays,
                                     const ViewRenderer& renderer,
                                     const std::vector<BitmapU8>& images, int points_per_image,
                                     uint64_t seed, int num_threads) {
  const Camera& cam = scene.camera;
  const int num_views = static_cast<int>(scene.views.size());
  std::vector<std::vector<Candidate>> per_view(num_views);
  // Stratified sample positions: one jittered sample per cell of a grid with the image's aspect.
  const int gx = std::max(1, static_cast<int>(std::lround(std::sqrt(
                                 points_per_image * static_cast<double>(cam.width) / cam.height))));
  const int gy = std::max(1, (points_per_image + gx - 1) / gx);
  if (points_per_image > 0) {
    ParallelFor(
        0, num_views,
        [&](int64_t i) {
          const SceneView& view = scene.views[i];
          const Eigen::Matrix3d world_from_cam =
              view.cam_from_world.rotation.conjugate().toRotationMatrix();
          const Eigen::Vector3d center = view.cam_from_world.Center();
          StreamRng rng(StreamKey(seed, static_cast<uint64_t>(i), 0x6774707473ull));
          for (int cy = 0; cy < gy; ++cy) {
            for (int cx = 0; cx < gx; ++cx) {
              const double x = (cx + rng.Uniform()) * cam.width / gx;
              const double y = (cy + rng.Uniform()) * cam.height / gy;
              const Eigen::Vector2d uv = cam.CamFromImg(Eigen::Vector2d(x, y));
              const Eigen::Vector3d dir = world_from_cam * Eigen::Vector3d(uv.x(), uv.y(), 1.0);
              const RayHit hit = rays.Intersect(center.cast<float>(), dir.cast<float>());
              if (!hit.hit) continue;
              const double t = rays.RefineT(hit, center, dir);
              Candidate c;
              c.xyz = center + t * dir;
              Eigen::Vector3d n = rays.FaceNormal(hit.object, hit.prim);
              if (n.dot(dir) > 0) n = -n;
              const BitmapU8& img = images[i];
              const int px = std::min(cam.width - 1, static_cast<int>(x));
              const int py = std::min(cam.height - 1, static_cast<int>(y));
              c.color = Color(img(px, py, 0), img(px, py, 1), img(px, py, 2));
              for (int j = 0; j < num_views; ++j) {
                Eigen::Vector2d pixel;
                if (ObservePoint(scene, rays, renderer, c.xyz, n, j, &pixel))
                  c.observations.emplace_back(j, pixel);
              }
              if (c.observations.size() >= 2) per_view[i].push_back(std::move(c));
            }
          }
        },
        num_threads);
  }

  Reconstruction rec;
  Camera camera = cam;
  camera.camera_id = 1;
  rec.AddCamera(camera);
  std::vector<Image> imgs(num_views);
  for (int i = 0; i < num_views; ++i) {
    imgs[i].image_id = static_cast<image_t>(i + 1);
    imgs[i].camera_id = 1;
    imgs[i].name = scene.views[i].name;
    imgs[i].registered = true;
    imgs[i].cam_from_world = scene.views[i].cam_from_world;
  }
  std::vector<std::pair<Track, const Candidate*>> tracks;
  for (const std::vector<Candidate>& candidates : per_view) {
    for (const Candidate& c : candidates) {
      Track track;
      for (const auto& [view, pixel] : c.observations) {
        Point2D p2;
        p2.xy = pixel;
        track.push_back(
            {static_cast<image_t>(view + 1), static_cast<point2D_t>(imgs[view].points2D.size())});
        imgs[view].points2D.push_back(p2);
      }
      tracks.emplace_back(std::move(track), &c);
    }
  }
  for (Image& image : imgs) rec.AddImage(std::move(image));
  for (auto& [track, c] : tracks) {
    const point3D_t id = rec.AddPoint3D(c->xyz, std::move(track), c->color);
    rec.GetPoint3D(id).error = 0.0;
  }
  return rec;
}

BitmapF DisparityFromDepth(const BitmapF& depth, double fx, double baseline) {
  BitmapF d(depth.width, depth.height, 1);
  for (size_t i = 0; i < depth.data.size(); ++i) {
    const float z = depth.data[i];
    d.data[i] = std::isfinite(z) && z > 0 ? static_cast<float>(fx * baseline / z)
                                          : std::numeric_limits<float>::infinity();
  }
  return d;
}

BitmapU8 NonOccludedMask(const SceneDescription& scene, const RayScene& rays,
                         const ViewRenderer& renderer, const StereoPair& pair,
                         const BitmapF& left_depth, int num_threads) {
  const Camera& cam = scene.camera;
  BitmapU8 mask(cam.width, cam.height, 1, 0);
  const Rigid3d& left = scene.views[pair.left_view].cam_from_world;
  const Rigid3d& right = scene.views[pair.right_view].cam_from_world;
  const Eigen::Matrix3d world_from_left = left.rotation.conjugate().toRotationMatrix();
  const Eigen::Vector3d left_center = left.Center();
  const Eigen::Vector3d right_center = right.Center();
  ParallelForRange(
      0, cam.height, 8,
      [&](int64_t y0, int64_t y1) {
        for (int y = static_cast<int>(y0); y < y1; ++y) {
          for (int x = 0; x < cam.width; ++x) {
            const float z = left_depth(x, y);
            if (!std::isfinite(z)) continue;
            const Eigen::Vector2d& uv = renderer.PixelCentreRay(x, y);
            const Eigen::Vector3d p =
                left_center +
                static_cast<double>(z) * (world_from_left * Eigen::Vector3d(uv.x(), uv.y(), 1.0));
            const Eigen::Vector3d pc = right * p;
            if (pc.z() <= 1e-9) continue;
            const Eigen::Vector2d px = cam.ImgFromCam(pc);
            if (!(px.x() >= 0 && px.y() >= 0 && px.x() < cam.width && px.y() < cam.height))
              continue;
            const Eigen::Vector3f dir = (p - right_center).cast<float>();
            if (!rays.Occluded(right_center.cast<float>(), dir, 0.0f,
                               static_cast<float>(1.0 - kVisibilityEpsilon)))
              mask(x, y) = 255;
          }
        }
      },
      num_threads);
  return mask;
}

}  // namespace mvr::synth
