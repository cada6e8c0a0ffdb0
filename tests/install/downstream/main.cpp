// Uses mvrecon as an installed library: a two-camera synthetic scene, its points moved off their
// true positions, bundle adjustment (mvr::sfm, through Ceres) to bring them back, and the model
// written and read again as a COLMAP binary model (mvr::io). Exits non-zero on a wrong result.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "mvr/core/reconstruction.h"
#include "mvr/io/colmap_model.h"
#include "mvr/sfm/bundle_adjustment.h"

namespace {

int Fail(const char* what, double value) {
  std::fprintf(stderr, "downstream: FAILED %s (%g)\n", what, value);
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: downstream OUT_DIR\n");
    return 2;
  }
  mvr::Reconstruction rec;
  rec.AddCamera(mvr::Camera::Create(1, mvr::CameraModelId::kPinhole, 500.0, 640, 480));
  const mvr::Rigid3d poses[2] = {
      mvr::Rigid3d(),
      mvr::Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY())),
                   Eigen::Vector3d(-1.0, 0.0, 0.0))};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<Eigen::Vector3d> truth;
  for (int i = 0; i < 40; ++i) truth.emplace_back(uniform(rng), uniform(rng), 5.0 + uniform(rng));
  for (mvr::image_t id = 1; id <= 2; ++id) {
    mvr::Image image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = "view" + std::to_string(id) + ".png";
    for (const Eigen::Vector3d& x : truth) {
      mvr::Point2D p;
      p.xy = rec.GetCamera(1).ImgFromCam(poses[id - 1] * x);
      image.points2D.push_back(p);
    }
    rec.AddImage(image);
    rec.RegisterImage(id, poses[id - 1]);
  }
  std::normal_distribution<double> noise(0.0, 0.05);
  for (mvr::point2D_t i = 0; i < truth.size(); ++i) {
    const Eigen::Vector3d moved = truth[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    rec.AddPoint3D(moved, {{1, i}, {2, i}});
  }
  const double before = rec.ComputeMeanReprojectionError();
  if (!(before > 1.0))
    return Fail("the moved points should reproject off their observations", before);

  mvr::BundleAdjustmentConfig config;
  config.images = {1, 2};
  config.constant_poses = {1, 2};  // both poses held: the points alone are solved for
  const mvr::BundleAdjustmentSummary summary =
      mvr::RunBundleAdjustment(mvr::BundleAdjustmentOptions(), config, &rec);
  if (!summary.success) return Fail("bundle adjustment did not succeed", 0);
  const double after = rec.ComputeMeanReprojectionError();
  if (!(after < 1e-6)) return Fail("mean reprojection error after bundle adjustment, px", after);
  double worst = 0.0;
  for (const auto& [id, point] : rec.Points3D()) {
    const mvr::point2D_t idx = point.track.front().point2D_idx;
    worst = std::max(worst, (point.xyz - truth[idx]).norm());
  }
  if (!(worst < 1e-6)) return Fail("largest distance of a point from its true position", worst);

  const std::string dir = std::string(argv[1]) + "/model";
  std::filesystem::create_directories(dir);
  mvr::WriteColmapBinary(dir, rec);
  const mvr::Reconstruction back = mvr::ReadColmapModel(dir);
  if (back.NumRegImages() != 2 || back.NumPoints3D() != truth.size())
    return Fail("images + points of the model read back", back.NumRegImages() + back.NumPoints3D());
  const double moved = (back.GetImage(2).ProjectionCenter() - poses[1].Center()).norm();
  if (!(moved < 1e-12)) return Fail("camera centre of image 2 read back", moved);
  std::printf("downstream: ok: %zu points, reprojection error %.3g -> %.3g px\n", truth.size(),
              before, after);
  return 0;
}
