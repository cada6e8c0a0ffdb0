#include "mvr/core/reconstruction.h"

#include <gtest/gtest.h>

#include "mvr/core/error.h"

namespace mvr {
namespace {

// Two images of one camera looking down +z from x = -1 and x = +1, each with four 2-D points.
Reconstruction TwoViewModel() {
  Reconstruction rec;
  rec.AddCamera(Camera::Create(1, CameraModelId::kSimplePinhole, 100, 200, 200));
  for (image_t id : {1u, 2u}) {
    Image image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = "im" + std::to_string(id) + ".png";
    image.points2D.resize(4);
    rec.AddImage(image);
    const Eigen::Vector3d center(id == 1 ? -1.0 : 1.0, 0, 0);
    rec.RegisterImage(id, Rigid3d(Eigen::Quaterniond::Identity(), -center));
  }
  // Fill in the true observations of four points.
  const Eigen::Vector3d pts[] = {{0, 0, 5}, {0.5, 0.5, 6}, {-0.5, 0.2, 4}, {0.1, -0.3, 5}};
  for (int k = 0; k < 4; ++k) {
    for (image_t id : {1u, 2u}) {
      Image& image = rec.GetImage(id);
      image.points2D[k].xy = rec.GetCamera(1).ImgFromCam(image.cam_from_world * pts[k]);
    }
    rec.AddPoint3D(pts[k], {{1, static_cast<point2D_t>(k)}, {2, static_cast<point2D_t>(k)}});
  }
  return rec;
}

TEST(Reconstruction, LinksBothWaysAndValidates) {
  Reconstruction rec = TwoViewModel();
  EXPECT_EQ(rec.NumPoints3D(), 4u);
  EXPECT_EQ(rec.ComputeNumObservations(), 8u);
  EXPECT_EQ(rec.GetImage(1).NumPoints3D(), 4u);
  EXPECT_NO_THROW(rec.Validate());
  EXPECT_NEAR(rec.ComputeMeanReprojectionError(), 0.0, 1e-9);
}

TEST(Reconstruction, DeletingAnObservationOfATwoViewPointDeletesThePoint) {
  Reconstruction rec = TwoViewModel();
  const point3D_t id = rec.GetImage(1).points2D[0].point3D_id;
  rec.DeleteObservation(1, 0);
  EXPECT_FALSE(rec.HasPoint3D(id));
  EXPECT_FALSE(rec.GetImage(2).points2D[0].HasPoint3D());
  EXPECT_NO_THROW(rec.Validate());
}

TEST(Reconstruction, MergeAndDeregister) {
  Reconstruction rec = TwoViewModel();
  // Give each image a fifth point observing separate 3-D points, then merge them.
  for (image_t id : {1u, 2u}) rec.GetImage(id).points2D.emplace_back();
  Image im3;
  im3.image_id = 3;
  im3.camera_id = 1;
  im3.name = "im3.png";
  im3.points2D.resize(2);
  rec.AddImage(im3);
  rec.RegisterImage(3, Rigid3d());
  const point3D_t a = rec.AddPoint3D(Eigen::Vector3d(0, 0, 4), {{1, 4}, {3, 0}});
  const point3D_t b = rec.AddPoint3D(Eigen::Vector3d(0, 0, 6), {{2, 4}, {3, 1}});
  rec.MergePoints3D(a, b);
  EXPECT_FALSE(rec.HasPoint3D(b));
  EXPECT_EQ(rec.GetPoint3D(a).track.size(), 4u);
  EXPECT_NEAR(rec.GetPoint3D(a).xyz.z(), 5.0, 1e-12);
  EXPECT_NO_THROW(rec.Validate());
  rec.DeRegisterImage(3);
  EXPECT_EQ(rec.GetPoint3D(a).track.size(), 2u);
  EXPECT_EQ(rec.NumRegImages(), 2u);
  EXPECT_NO_THROW(rec.Validate());
}

TEST(Reconstruction, TransformKeepsReprojectionErrors) {
  Reconstruction rec = TwoViewModel();
  rec.Transform(Sim3d(4.0, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d(1, 2, 3)));
  EXPECT_NEAR(rec.ComputeMeanReprojectionError(), 0.0, 1e-9);
}

TEST(Reconstruction, MisuseIsAnInternalError) {
  Reconstruction rec = TwoViewModel();
  EXPECT_THROW(rec.AddCamera(Camera::Create(1, CameraModelId::kPinhole, 1, 1, 1)), InternalError);
  EXPECT_THROW(rec.GetImage(99), InternalError);
  EXPECT_THROW(rec.AddPoint3D(Eigen::Vector3d::Zero(), {{1, 0}, {2, 0}}), InternalError)
      << "2-D points already observe a point";
}

}  // namespace
}  // namespace mvr
