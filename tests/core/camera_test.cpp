#include "mvr/core/camera.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"
#include "test_support.h"

namespace mvr {
namespace {

// A camera of each model with non-trivial, realistic parameters.
Camera MakeCamera(CameraModelId id) {
  Camera c = Camera::Create(1, id, 520.0, 640, 480);
  VisitCameraModel(id, [&](auto m) {
    using M = decltype(m);
    if (M::kFx != M::kFy) c.params[M::kFy] = 515.0;
    c.params[M::kCx] = 318.2;
    c.params[M::kCy] = 241.7;
    const double extra[] = {-0.12, 0.03, 0.0012, -0.0007};
    for (int k = 0; k < M::kNumExtraParams; ++k) c.params[M::kExtraIdx + k] = extra[k];
  });
  return c;
}

class CameraModelTest : public ::testing::TestWithParam<CameraModelId> {};

TEST_P(CameraModelTest, NamesAndParameterCountsFollowColmap) {
  const CameraModelId id = GetParam();
  EXPECT_EQ(CameraModelIdFromName(CameraModelName(id)), id);
  EXPECT_EQ(CameraModelIdFromInt(static_cast<int>(id)), id);
  const int expected[] = {3, 4, 4, 5, 8};
  EXPECT_EQ(CameraModelNumParams(id), expected[static_cast<int>(id)]);
}

TEST_P(CameraModelTest, UnprojectInvertsProjection) {
  const Camera cam = MakeCamera(GetParam());
  Rng rng(7);
  for (int i = 0; i < 2000; ++i) {
    // Pixels over the whole image, including the corners where distortion is strongest.
    const Eigen::Vector2d px(rng.Uniform(0, cam.width), rng.Uniform(0, cam.height));
    const Eigen::Vector2d uv = cam.CamFromImg(px);
    const Eigen::Vector2d back = cam.ImgFromCam(Eigen::Vector3d(uv.x(), uv.y(), 1.0));
    ASSERT_NEAR((back - px).norm(), 0.0, 1e-8) << "pixel " << px.transpose();
    // Depth does not matter.
    const Eigen::Vector2d back2 = cam.ImgFromCam(3.7 * Eigen::Vector3d(uv.x(), uv.y(), 1.0));
    ASSERT_NEAR((back2 - px).norm(), 0.0, 1e-8);
  }
}

TEST_P(CameraModelTest, PrincipalPointProjectsFromOpticalAxis) {
  const Camera cam = MakeCamera(GetParam());
  const Eigen::Vector2d px = cam.ImgFromCam(Eigen::Vector3d(0, 0, 2));
  EXPECT_DOUBLE_EQ(px.x(), cam.PrincipalPointX());
  EXPECT_DOUBLE_EQ(px.y(), cam.PrincipalPointY());
}

TEST_P(CameraModelTest, AnalyticJacobiansMatchNumeric) {
  const Camera cam = MakeCamera(GetParam());
  Rng rng(3);
  VisitCameraModel(cam.model_id, [&](auto m) {
    using M = decltype(m);
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Vector3d X(rng.Uniform(-1, 1), rng.Uniform(-0.8, 0.8), rng.Uniform(1.5, 4));
      double xy[2], Jp[6], Jk[2 * M::kNumParams];
      M::ImgFromCamJacobian(cam.params.data(), X.data(), xy, Jp, Jk);
      const Eigen::Vector2d ref = cam.ImgFromCam(X);
      EXPECT_NEAR(xy[0], ref.x(), 1e-9);
      EXPECT_NEAR(xy[1], ref.y(), 1e-9);

      const Eigen::MatrixXd Jp_num = test::NumericJacobian(
          [&](const Eigen::VectorXd& p) -> Eigen::VectorXd {
            return cam.ImgFromCam(Eigen::Vector3d(p[0], p[1], p[2]));
          },
          X);
      const Eigen::MatrixXd Jk_num = test::NumericJacobian(
          [&](const Eigen::VectorXd& k) -> Eigen::VectorXd {
            Camera c = cam;
            c.params.assign(k.data(), k.data() + k.size());
            return c.ImgFromCam(X);
          },
          Eigen::Map<const Eigen::VectorXd>(cam.params.data(), cam.params.size()));
      for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(Jp[3 * r + c], Jp_num(r, c), 1e-5 * (1 + std::abs(Jp_num(r, c))))
              << "d pixel / d point (" << r << "," << c << ")";
        }
        for (int c = 0; c < M::kNumParams; ++c) {
          EXPECT_NEAR(Jk[M::kNumParams * r + c], Jk_num(r, c), 1e-5 * (1 + std::abs(Jk_num(r, c))))
              << "d pixel / d param (" << r << "," << c << ")";
        }
      }
    }
  });
}

TEST_P(CameraModelTest, TemplatedProjectionAgreesWithDouble) {
  // The templated projection (used with Ceres jets) on float gives the same pixel as on double.
  const Camera cam = MakeCamera(GetParam());
  std::vector<float> pf(cam.params.begin(), cam.params.end());
  VisitCameraModel(cam.model_id, [&](auto m) {
    float x, y;
    decltype(m)::ImgFromCam(pf.data(), 0.3f, -0.2f, 1.5f, &x, &y);
    const Eigen::Vector2d ref = cam.ImgFromCam(Eigen::Vector3d(0.3, -0.2, 1.5));
    EXPECT_NEAR(x, ref.x(), 1e-3);
    EXPECT_NEAR(y, ref.y(), 1e-3);
  });
}

INSTANTIATE_TEST_SUITE_P(AllModels, CameraModelTest, ::testing::ValuesIn(kAllCameraModels),
                         [](const auto& info) { return std::string(CameraModelName(info.param)); });

TEST(Camera, VerifyParamsNamesTheProblem) {
  Camera c = Camera::Create(1, CameraModelId::kPinhole, 500, 640, 480);
  std::string why;
  EXPECT_TRUE(c.VerifyParams(&why));
  c.params.pop_back();
  EXPECT_FALSE(c.VerifyParams(&why));
  EXPECT_NE(why.find("PINHOLE takes 4 parameters"), std::string::npos) << why;
  c = Camera::Create(1, CameraModelId::kPinhole, -1, 640, 480);
  EXPECT_FALSE(c.VerifyParams(&why));
  EXPECT_NE(why.find("focal"), std::string::npos);
}

TEST(Camera, CreatePutsPrincipalPointAtImageCentre) {
  // COLMAP convention: the image spans [0, width] x [0, height].
  const Camera c = Camera::Create(1, CameraModelId::kSimpleRadial, 400, 320, 240);
  EXPECT_EQ(c.PrincipalPointX(), 160.0);
  EXPECT_EQ(c.PrincipalPointY(), 120.0);
  EXPECT_FALSE(c.HasDistortion());
}

TEST(Camera, GivenIntrinsicsHoldForOneImageSize) {
  const std::vector<std::string> names = {"a.jpg", "b.jpg", "c.jpg", "d.jpg"};
  // One size (an unknown one skipped): nothing to say.
  EXPECT_EQ(ImagesOfAnotherSize(Camera(), names, {640, 640, 0, 640}, {480, 480, 0, 480}), "");
  // A portrait photo among landscape ones: named, with both sizes and their counts.
  const std::string why =
      ImagesOfAnotherSize(Camera(), names, {640, 640, 480, 640}, {480, 480, 640, 480});
  EXPECT_NE(why.find("c.jpg is 480x640 (1 image)"), std::string::npos) << why;
  EXPECT_NE(why.find("640x480 images like a.jpg (3 images)"), std::string::npos) << why;
  // A camera with a size: every image must have it.
  const Camera sized = Camera::Create(1, CameraModelId::kPinhole, 500, 320, 240);
  EXPECT_EQ(ImagesOfAnotherSize(sized, names, {320, 320, 320, 320}, {240, 240, 240, 240}), "");
  const std::string half =
      ImagesOfAnotherSize(sized, names, {640, 640, 640, 640}, {480, 480, 480, 480});
  EXPECT_NE(half.find("a.jpg is 640x480 (4 images) but the given intrinsics are of a 320x240 "
                      "camera"),
            std::string::npos)
      << half;
}

TEST(Camera, ParamsStringRoundTrip) {
  Camera c = MakeCamera(CameraModelId::kOpenCV);
  const std::vector<double> before = c.params;
  ASSERT_TRUE(c.SetParamsFromString(c.ParamsToString()));
  EXPECT_EQ(c.params, before);
  EXPECT_FALSE(c.SetParamsFromString("1,2,x"));
  // An empty field is named, not skipped (which would report "got 3" for four fields).
  std::string why;
  EXPECT_FALSE(c.SetParamsFromString("500,,240,0", &why));
  EXPECT_EQ(why, "field 2 of \"500,,240,0\" is empty");
  EXPECT_EQ(c.params, before);
  EXPECT_FALSE(c.SetParamsFromString("500,320,240,", &why));
  EXPECT_EQ(why, "field 4 of \"500,320,240,\" is empty");
  ASSERT_TRUE(c.SetParamsFromString("500, 320 240,0"));
  EXPECT_EQ(c.params, (std::vector<double>{500, 320, 240, 0}));
}

}  // namespace
}  // namespace mvr
