#include "mvr/synth/random_model.h"

#include "mvr/core/error.h"
#include "mvr/core/random.h"

namespace mvr {

void RandomModelOptions::Check() const {
  MVR_CHECK_OPTION(num_cameras >= 1 && num_cameras <= num_images, "num_cameras",
                   "must be in 1..num_images");
  MVR_CHECK_OPTION(num_images >= 1, "num_images", "must be >= 1");
  MVR_CHECK_OPTION(num_points3D >= 0, "num_points3D", "must be >= 0");
  MVR_CHECK_OPTION(width > 0 && height > 0, "width/height", "must be > 0");
  MVR_CHECK_OPTION(focal > 0, "focal", "must be > 0");
  MVR_CHECK_OPTION(camera_model != CameraModelId::kInvalid, "camera_model", "invalid");
  MVR_CHECK_OPTION(ring_radius > points_half_extent * 1.8, "ring_radius",
                   "cameras must be outside the point cube");
  MVR_CHECK_OPTION(pixel_noise >= 0, "pixel_noise", "must be >= 0");
}

Reconstruction SynthesizeRandomModel(const RandomModelOptions& o) {
  o.Check();
  Rng rng(o.random_seed);
  Reconstruction rec;
  for (int c = 0; c < o.num_cameras; ++c) {
    Camera camera = Camera::Create(c + 1, o.camera_model, o.focal, o.width, o.height);
    VisitCameraModel(o.camera_model, [&](auto m) {
      using M = decltype(m);
      if (M::kNumExtraParams > 0) camera.params[M::kExtraIdx] = o.distortion;
    });
    camera.has_prior_focal_length = true;
    rec.AddCamera(camera);
  }
  for (int i = 0; i < o.num_images; ++i) {
    const double phi = 2.0 * M_PI * i / o.num_images;
    const Eigen::Vector3d center(o.ring_radius * std::cos(phi), o.ring_radius * std::sin(phi),
                                 rng.Uniform(-o.ring_height_jitter, o.ring_height_jitter));
    // Look at the origin (with a little jitter) with the camera's y axis pointing down (-z world).
    const double j = o.ring_radius / 25.0;  // 0.2 at the default radius; any coordinate scale
    const Eigen::Vector3d target(rng.Uniform(-j, j), rng.Uniform(-j, j), rng.Uniform(-j, j));
    const Eigen::Vector3d z = (target - center).normalized();
    Eigen::Vector3d x = z.cross(Eigen::Vector3d(0, 0, -1));
    if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
    x.normalize();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;  // rows: camera axes in world coordinates
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;
    Image image;
    image.image_id = i + 1;
    image.camera_id = 1 + (o.num_cameras == 1 ? 0 : i % o.num_cameras);
    char name[32];
    std::snprintf(name, sizeof(name), "image%04d.png", i);
    image.name = name;
    const Eigen::Quaterniond q(R);
    image.cam_from_world = Rigid3d(q.normalized(), -(q.normalized() * center));
    image.registered = true;
    rec.AddImage(image);
  }
  for (int p = 0; p < o.num_points3D; ++p) {
    const Eigen::Vector3d X(rng.Uniform(-o.points_half_extent, o.points_half_extent),
                            rng.Uniform(-o.points_half_extent, o.points_half_extent),
                            rng.Uniform(-o.points_half_extent, o.points_half_extent));
    Track track;
    std::vector<Eigen::Vector2d> obs;
    for (const auto& [id, image] : rec.Images()) {
      const Eigen::Vector3d pc = image.cam_from_world * X;
      if (pc.z() < 0.02 * o.ring_radius) continue;  // near plane, relative: any coordinate scale
      const Camera& camera = rec.GetCamera(image.camera_id);
      Eigen::Vector2d xy = camera.ImgFromCam(pc);
      if (o.pixel_noise > 0)
        xy += Eigen::Vector2d(rng.Normal(0, o.pixel_noise), rng.Normal(0, o.pixel_noise));
      if (xy.x() < 0 || xy.y() < 0 || xy.x() >= o.width || xy.y() >= o.height) continue;
      track.push_back({id, kInvalidPoint2DIdx});
      obs.push_back(xy);
    }
    if (track.size() < 2) continue;
    for (size_t k = 0; k < track.size(); ++k) {
      Image& image = rec.GetImage(track[k].image_id);
      track[k].point2D_idx = static_cast<point2D_t>(image.points2D.size());
      Point2D pt;
      pt.xy = obs[k];
      image.points2D.push_back(pt);
    }
    const Color color(static_cast<uint8_t>(rng.UniformInt(0, 255)),
                      static_cast<uint8_t>(rng.UniformInt(0, 255)),
                      static_cast<uint8_t>(rng.UniformInt(0, 255)));
    rec.AddPoint3D(X, std::move(track), color);
  }
  return rec;
}

}  // namespace mvr
