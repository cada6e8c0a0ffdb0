#include "mvr/stereo/rectification.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <vector>

#include "mvr/core/error.h"
#include "mvr/core/random.h"
#include "mvr/stereo/stereo_output.h"
#include "test_support.h"

namespace mvr {
namespace {

Rigid3d Pose(double rx_deg, double ry_deg, double rz_deg, const Eigen::Vector3d& center) {
  const double k = M_PI / 180.0;
  const Eigen::Quaterniond q = Eigen::AngleAxisd(rz_deg * k, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(ry_deg * k, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(rx_deg * k, Eigen::Vector3d::UnitX());
  return Rigid3d(q, -(q * center));
}

struct Rig {
  Camera cam1, cam2;
  Rigid3d pose1, pose2;
  std::vector<Eigen::Vector3d> points;
};

// Two distorted cameras, the second to the right of (or, swapped, left of) the first, slightly
// rotated, looking at points 3 to 8 units away.
Rig MakeRig(bool second_on_the_left) {
  Rig r;
  r.cam1 = Camera::Create(1, CameraModelId::kOpenCV, 400, 320, 240);
  r.cam1.params[4] = -0.08;  // k1
  r.cam1.params[5] = 0.01;   // k2
  r.cam1.params[6] = 0.001;  // p1
  r.cam2 = Camera::Create(2, CameraModelId::kSimpleRadial, 420, 320, 240);
  r.cam2.params[3] = -0.05;
  r.pose1 = Pose(2, -3, 1, Eigen::Vector3d(0.1, 0.0, 0.0));
  const double side = second_on_the_left ? -1 : 1;
  r.pose2 = Pose(-1, 4 * side, -2, Eigen::Vector3d(0.1 + 0.4 * side, 0.03, 0.05));
  Rng rng(3);
  for (int i = 0; i < 400; ++i) {
    const double z = rng.Uniform(3, 8);
    r.points.emplace_back(rng.Uniform(-0.35, 0.35) * z, rng.Uniform(-0.25, 0.25) * z, z);
  }
  return r;
}

bool Project(const Camera& cam, const Rigid3d& pose, const Eigen::Vector3d& x, Eigen::Vector2d* p) {
  const Eigen::Vector3d c = pose * x;
  if (c.z() <= 0) return false;
  *p = cam.ImgFromCam(c);
  return p->x() >= 0 && p->y() >= 0 && p->x() <= cam.width && p->y() <= cam.height;
}

TEST(Rectification, CorrespondingPointsShareRowsAndGiveTheirDepth) {
  for (bool swapped : {false, true}) {
    const Rig rig = MakeRig(swapped);
    const RectifiedStereoPair r =
        RectifyStereoPair(rig.cam1, rig.pose1, BitmapU8(), rig.cam2, rig.pose2, BitmapU8());
    ASSERT_TRUE(r.success) << r.message;
    EXPECT_EQ(r.swapped, swapped);
    EXPECT_NEAR(r.calibration.baseline, (rig.pose2.Center() - rig.pose1.Center()).norm(), 1e-12);
    // The view that became the left one.
    const Camera& cl = swapped ? rig.cam2 : rig.cam1;
    const Camera& cr = swapped ? rig.cam1 : rig.cam2;
    const Rigid3d& pl = swapped ? rig.pose2 : rig.pose1;
    const Rigid3d& pr = swapped ? rig.pose1 : rig.pose2;
    int checked = 0;
    double max_dy = 0, max_depth_err = 0;
    for (const Eigen::Vector3d& x : rig.points) {
      Eigen::Vector2d a, b, ra, rb;
      if (!Project(cl, pl, x, &a) || !Project(cr, pr, x, &b)) continue;
      ASSERT_TRUE(r.RectifiedFromOriginal(0, a, &ra));
      ASSERT_TRUE(r.RectifiedFromOriginal(1, b, &rb));
      max_dy = std::max(max_dy, std::abs(ra.y() - rb.y()));
      // Disparity to depth in the rectified left camera.
      const double d = ra.x() - rb.x();
      const double z = r.calibration.focal * r.calibration.baseline / (d + r.calibration.doffs);
      const double z_true = (r.left_from_world * x).z();
      max_depth_err = std::max(max_depth_err, std::abs(z - z_true) / z_true);
      EXPECT_GT(d + r.calibration.doffs, 0);
      ++checked;
    }
    EXPECT_GT(checked, 100);
    EXPECT_LT(max_dy, 1e-6);
    EXPECT_LT(max_depth_err, 1e-6);
  }
}

// Bright Gaussian dots at the projections of the points, in both images; after rectification the
// dots of one point lie on one row.
TEST(Rectification, RectifiedImagesShareRowsWithinATenthOfAPixel) {
  const Rig rig = MakeRig(false);
  auto render = [&](const Camera& cam, const Rigid3d& pose, std::vector<Eigen::Vector2d>* where,
                    std::vector<bool>* seen) {
    BitmapF acc(cam.width, cam.height, 1, 0.0f);
    for (size_t i = 0; i < rig.points.size(); i += 8) {
      Eigen::Vector2d p;
      const bool ok = Project(cam, pose, rig.points[i], &p) && p.x() > 12 && p.y() > 12 &&
                      p.x() < cam.width - 12 && p.y() < cam.height - 12;
      where->push_back(p);
      seen->push_back(ok);
      if (!ok) continue;
      for (int y = static_cast<int>(p.y()) - 6; y <= static_cast<int>(p.y()) + 6; ++y) {
        for (int x = static_cast<int>(p.x()) - 6; x <= static_cast<int>(p.x()) + 6; ++x) {
          const double dx = x + 0.5 - p.x(), dy = y + 0.5 - p.y();
          acc(x, y) += static_cast<float>(230 * std::exp(-(dx * dx + dy * dy) / (2 * 1.5 * 1.5)));
        }
      }
    }
    BitmapU8 img(cam.width, cam.height, 1);
    for (size_t i = 0; i < acc.data.size(); ++i) {
      img.data[i] = static_cast<uint8_t>(std::min(255.0f, std::round(acc.data[i])));
    }
    return img;
  };
  std::vector<Eigen::Vector2d> w1, w2;
  std::vector<bool> s1, s2;
  const BitmapU8 img1 = render(rig.cam1, rig.pose1, &w1, &s1);
  const BitmapU8 img2 = render(rig.cam2, rig.pose2, &w2, &s2);
  const RectifiedStereoPair r =
      RectifyStereoPair(rig.cam1, rig.pose1, img1, rig.cam2, rig.pose2, img2);
  ASSERT_TRUE(r.success);
  ASSERT_EQ(r.left.width, 320);
  auto centroid = [](const BitmapU8& img, const Eigen::Vector2d& near, Eigen::Vector2d* c) {
    double sx = 0, sy = 0, sw = 0;
    for (int y = static_cast<int>(near.y()) - 5; y <= static_cast<int>(near.y()) + 5; ++y) {
      for (int x = static_cast<int>(near.x()) - 5; x <= static_cast<int>(near.x()) + 5; ++x) {
        if (x < 0 || y < 0 || x >= img.width || y >= img.height) return false;
        const double v = img(x, y);
        sx += v * (x + 0.5);
        sy += v * (y + 0.5);
        sw += v;
      }
    }
    if (sw < 500) return false;
    *c = Eigen::Vector2d(sx / sw, sy / sw);
    return true;
  };
  int checked = 0;
  for (size_t i = 0; i < w1.size(); ++i) {
    if (!s1[i] || !s2[i]) continue;
    Eigen::Vector2d a, b, ca, cb;
    ASSERT_TRUE(r.RectifiedFromOriginal(0, w1[i], &a));
    ASSERT_TRUE(r.RectifiedFromOriginal(1, w2[i], &b));
    // Only dots with no other dot nearby in either original image (overlaps bias the centroid).
    bool isolated = true;
    for (size_t j = 0; j < w1.size(); ++j) {
      if (j != i && ((w1[j] - w1[i]).norm() < 16 || (w2[j] - w2[i]).norm() < 16)) isolated = false;
    }
    if (!isolated || !centroid(r.left, a, &ca) || !centroid(r.right, b, &cb)) continue;
    EXPECT_LT(std::abs(ca.y() - cb.y()), 0.1) << i;
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(Rectification, CoincidentCentresCannotBeRectified) {
  const Camera cam = Camera::Create(1, CameraModelId::kPinhole, 300, 200, 100);
  const RectifiedStereoPair r =
      RectifyStereoPair(cam, Pose(0, 0, 0, Eigen::Vector3d(1, 2, 3)), BitmapU8(), cam,
                        Pose(0, 10, 0, Eigen::Vector3d(1, 2, 3)), BitmapU8());
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.message.empty());
}

TEST(Rectification, DisparityRangeCoversTheSceneWithAMargin) {
  const Rig rig = MakeRig(false);
  const RectifiedStereoPair r =
      RectifyStereoPair(rig.cam1, rig.pose1, BitmapU8(), rig.cam2, rig.pose2, BitmapU8());
  ASSERT_TRUE(r.success);
  DisparityRangeOptions o;
  o.quantile = 0;
  const DisparityRange range = DisparityRangeFromPoints(
      rig.points, r.left_camera, r.left_from_world, r.right_camera, r.right_from_world, o);
  ASSERT_TRUE(range.valid);
  EXPECT_GT(range.num_points, 100u);
  for (const Eigen::Vector3d& x : rig.points) {
    const Eigen::Vector3d a = r.left_from_world * x, b = r.right_from_world * x;
    const Eigen::Vector2d pa = r.left_camera.ImgFromCam(a), pb = r.right_camera.ImgFromCam(b);
    if (pa.x() < 0 || pa.x() > 320 || pb.x() < 0 || pb.x() > 320 || pa.y() < 0 || pa.y() > 240 ||
        pb.y() < 0 || pb.y() > 240) {
      continue;
    }
    const double d = pa.x() - pb.x();
    EXPECT_GE(d, range.min_disparity + o.margin_pixels - 1);
    EXPECT_LE(d, range.min_disparity + range.num_disparities - 1 - o.margin_pixels + 1);
  }
  // Too few points: no range.
  const DisparityRange none = DisparityRangeFromPoints(
      {rig.points[0]}, r.left_camera, r.left_from_world, r.right_camera, r.right_from_world);
  EXPECT_FALSE(none.valid);
}

TEST(Rectification, ReadsMiddleburyAndKeyValueCalibrations) {
  test::TempDir dir;
  std::ofstream(dir.File("calib.txt"))
      << "cam0=[1000 0 300.5; 0 1000 200; 0 0 1]\ncam1=[1000 0 310.5; 0 1000 200; 0 0 1]\n"
         "doffs=10\nbaseline=170.5\nwidth=640\nheight=480\nndisp=96\n";
  int ndisp = 0;
  const StereoCalibration c = ReadStereoCalibration(dir.File("calib.txt"), &ndisp);
  EXPECT_EQ(c.focal, 1000);
  EXPECT_EQ(c.cx, 301);  // Middlebury's first pixel centre is 0, COLMAP's 0.5
  EXPECT_EQ(c.cy, 200.5);
  EXPECT_EQ(c.baseline, 170.5);
  EXPECT_EQ(c.doffs, 10);
  EXPECT_EQ(ndisp, 96);
  std::ofstream(dir.File("kv.txt")) << "# rectified rig\nfocal 500\nbaseline 0.12\ncx 320\n";
  const StereoCalibration k = ReadStereoCalibration(dir.File("kv.txt"));
  EXPECT_EQ(k.focal, 500);
  EXPECT_EQ(k.baseline, 0.12);
  EXPECT_EQ(k.cx, 320);
  EXPECT_TRUE(std::isnan(k.cy));
  std::ofstream(dir.File("bad.txt")) << "focal 500\n";
  try {
    ReadStereoCalibration(dir.File("bad.txt"));
    FAIL() << "no error for a missing baseline";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt"), std::string::npos);
    EXPECT_EQ(e.field(), "baseline");
  }
}

}  // namespace
}  // namespace mvr
