#include "mvr/sfm/focal_estimation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "mvr/core/random.h"
#include "mvr/core/rigid3.h"
#include "mvr/estimators/fundamental_matrix.h"
#include "mvr/sfm/view_graph_calibration.h"

namespace mvr {
namespace {

struct View {
  int camera = 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // cam_from_world
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

Eigen::Matrix3d Calibration(double f, const FocalCamera& c) {
  Eigen::Matrix3d K;
  K << f, 0, c.principal_point.x(), 0, f, c.principal_point.y(), 0, 0, 1;
  return K;
}

FocalCamera MakeCamera(int width, int height) {
  FocalCamera c;
  c.width = width;
  c.height = height;
  c.principal_point = Eigen::Vector2d(0.5 * width, 0.5 * height);
  return c;
}

// A camera at `center` looking at `target` (y of the image roughly along -up).
View LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target, int camera) {
  const Eigen::Vector3d z = (target - center).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  View v;
  v.camera = camera;
  v.R.row(0) = x.transpose();
  v.R.row(1) = y.transpose();
  v.R.row(2) = z.transpose();
  v.t = -v.R * center;
  return v;
}

// Noisy projections (pixels) of random scene points seen by both views.
void Correspondences(const View& a, const View& b, const Eigen::Matrix3d& Ka,
                     const Eigen::Matrix3d& Kb, const FocalCamera& ca, const FocalCamera& cb,
                     double noise_px, Rng* rng, std::vector<Eigen::Vector2d>* x1_out,
                     std::vector<Eigen::Vector2d>* x2_out) {
  std::vector<Eigen::Vector2d>& x1 = *x1_out;
  std::vector<Eigen::Vector2d>& x2 = *x2_out;
  while (x1.size() < 200) {
    const Eigen::Vector3d X(rng->Uniform(-2, 2), rng->Uniform(-2, 2), rng->Uniform(-2, 2));
    const Eigen::Vector3d pa = Ka * (a.R * X + a.t), pb = Kb * (b.R * X + b.t);
    if (pa.z() <= 0 || pb.z() <= 0) continue;
    const Eigen::Vector2d ua = pa.hnormalized(), ub = pb.hnormalized();
    if (ua.x() < 0 || ua.y() < 0 || ua.x() > ca.width || ua.y() > ca.height) continue;
    if (ub.x() < 0 || ub.y() < 0 || ub.x() > cb.width || ub.y() > cb.height) continue;
    x1.push_back(ua + noise_px * Eigen::Vector2d(rng->Normal(), rng->Normal()));
    x2.push_back(ub + noise_px * Eigen::Vector2d(rng->Normal(), rng->Normal()));
  }
}

// F of a pair from the eight-point algorithm on noisy projections of random scene points.
Eigen::Matrix3d NoisyF(const View& a, const View& b, const Eigen::Matrix3d& Ka,
                       const Eigen::Matrix3d& Kb, const FocalCamera& ca, const FocalCamera& cb,
                       double noise_px, Rng* rng) {
  std::vector<Eigen::Vector2d> x1, x2;
  Correspondences(a, b, Ka, Kb, ca, cb, noise_px, rng, &x1, &x2);
  std::vector<Eigen::Matrix3d> models;
  FundamentalMatrixEightPointEstimator::Estimate(x1, x2, &models);
  EXPECT_EQ(models.size(), 1u);
  return models.empty() ? Eigen::Matrix3d::Zero() : models[0];
}

// Views around the origin at random positions on a sphere of radius 8, each looking at a
// random point near the origin (so that the optical axes do not meet), pairs of neighbours.
std::vector<View> GenericViews(int num_views, int num_cameras, Rng* rng_ptr) {
  Rng& rng = *rng_ptr;
  std::vector<View> views;
  for (int i = 0; i < num_views; ++i) {
    const double az = 0.25 * i + rng.Uniform(-0.05, 0.05), el = rng.Uniform(-0.3, 0.3);
    const Eigen::Vector3d c = 8 * Eigen::Vector3d(std::sin(az) * std::cos(el), std::sin(el),
                                                  -std::cos(az) * std::cos(el));
    const Eigen::Vector3d target(rng.Uniform(-1.5, 1.5), rng.Uniform(-1.5, 1.5),
                                 rng.Uniform(-1.5, 1.5));
    views.push_back(LookAt(c, target, i % num_cameras));
  }
  return views;
}

std::vector<FocalPair> GenericPairs(const std::vector<FocalCamera>& cameras,
                                    const std::vector<double>& focal, int num_views,
                                    double noise_px, double outlier_share, uint64_t seed) {
  Rng rng(seed);
  const std::vector<View> views = GenericViews(num_views, static_cast<int>(cameras.size()), &rng);
  std::vector<FocalPair> pairs;
  for (int i = 0; i < num_views; ++i) {
    for (int j = i + 1; j < std::min(num_views, i + 4); ++j) {
      FocalPair p;
      p.camera1 = views[i].camera;
      p.camera2 = views[j].camera;
      const FocalCamera& ca = cameras[p.camera1];
      const FocalCamera& cb = cameras[p.camera2];
      if (rng.Uniform() < outlier_share) {  // a wrong geometry: a random rank-2 matrix
        Eigen::Matrix3d M = Eigen::Matrix3d::Random();
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Eigen::Vector3d s = svd.singularValues();
        s(2) = 0;
        p.F = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
      } else {
        p.F = NoisyF(views[i], views[j], Calibration(focal[p.camera1], ca),
                     Calibration(focal[p.camera2], cb), ca, cb, noise_px, &rng);
      }
      pairs.push_back(p);
    }
  }
  return pairs;
}

TEST(FocalEstimation, PairCostIsZeroAtTheTrueFocalLength) {
  const FocalCamera cam = MakeCamera(1000, 750);
  Rng rng(3);
  const View a = LookAt(Eigen::Vector3d(0, 0, -8), Eigen::Vector3d(0.5, 0.2, 0), 0);
  const View b = LookAt(Eigen::Vector3d(2, 1, -7.5), Eigen::Vector3d(-0.4, 0.3, 0.5), 0);
  const Eigen::Matrix3d K = Calibration(900, cam);
  const Eigen::Matrix3d F = NoisyF(a, b, K, K, cam, cam, 0.0, &rng);
  EXPECT_LT(FocalPairCost(F, 900, cam.principal_point, 900, cam.principal_point), 1e-6);
  EXPECT_GT(FocalPairCost(F, 600, cam.principal_point, 600, cam.principal_point), 0.01);
  EXPECT_GT(FocalPairCost(F, 1400, cam.principal_point, 1400, cam.principal_point), 0.01);
}

TEST(FocalEstimation, OneCameraFromNoisyPairsWithOutliers) {
  const std::vector<FocalCamera> cameras = {MakeCamera(1000, 750)};
  for (double outliers : {0.0, 0.3}) {
    const std::vector<FocalPair> pairs = GenericPairs(cameras, {700}, 24, 0.5, outliers, 11);
    const FocalEstimate e = EstimateFocalLengths(cameras, pairs, {});
    ASSERT_EQ(e.cameras.size(), 1u);
    EXPECT_NEAR(e.cameras[0].focal, 700, 0.03 * 700) << "outliers " << outliers;
    EXPECT_TRUE(e.cameras[0].reliable) << e.cameras[0].reason;
    EXPECT_TRUE(e.AllReliable());
  }
}

TEST(FocalEstimation, TwoCamerasOfDifferentSizesAndFocalLengths) {
  const std::vector<FocalCamera> cameras = {MakeCamera(1000, 750), MakeCamera(1600, 1200)};
  const std::vector<FocalPair> pairs = GenericPairs(cameras, {800, 2600}, 30, 0.5, 0.1, 5);
  const FocalEstimate e = EstimateFocalLengths(cameras, pairs, {});
  ASSERT_EQ(e.cameras.size(), 2u);
  EXPECT_NEAR(e.cameras[0].focal, 800, 0.04 * 800);
  EXPECT_NEAR(e.cameras[1].focal, 2600, 0.04 * 2600);
  EXPECT_TRUE(e.AllReliable());
}

TEST(FocalEstimation, ARingLookingAtItsCentreIsNotTrusted) {
  // Optical axes that all meet at one point equidistant from the cameras: the focal length is
  // not determined by the fundamental matrices.
  const std::vector<FocalCamera> cameras = {MakeCamera(1000, 750)};
  Rng rng(7);
  std::vector<View> views;
  for (int i = 0; i < 16; ++i) {
    const double az = 2 * M_PI * i / 16;
    views.push_back(
        LookAt(8 * Eigen::Vector3d(std::sin(az), 0, -std::cos(az)), Eigen::Vector3d::Zero(), 0));
  }
  const Eigen::Matrix3d K = Calibration(700, cameras[0]);
  std::vector<FocalPair> pairs;
  for (int i = 0; i < 16; ++i) {
    for (int d = 1; d <= 2; ++d) {
      FocalPair p;
      p.F = NoisyF(views[i], views[(i + d) % 16], K, K, cameras[0], cameras[0], 0.5, &rng);
      pairs.push_back(p);
    }
  }
  const FocalEstimate e = EstimateFocalLengths(cameras, pairs, {});
  EXPECT_FALSE(e.cameras[0].reliable) << "focal " << e.cameras[0].focal;
  EXPECT_FALSE(e.cameras[0].reason.empty());
}

TEST(FocalEstimation, CamerasWithoutPairsKeepTheirStart) {
  std::vector<FocalCamera> cameras = {MakeCamera(1000, 750), MakeCamera(640, 480)};
  cameras[1].initial_focal = 555;
  const std::vector<FocalPair> pairs = GenericPairs({cameras[0]}, {700}, 12, 0.3, 0.0, 2);
  const FocalEstimate e = EstimateFocalLengths(cameras, pairs, {});
  EXPECT_NEAR(e.cameras[0].focal, 700, 0.03 * 700);
  EXPECT_DOUBLE_EQ(e.cameras[1].focal, 555);
  EXPECT_FALSE(e.cameras[1].reliable);
  EXPECT_EQ(e.cameras[1].num_pairs, 0);
  EXPECT_FALSE(e.AllReliable());
}

TEST(ViewGraphCalibration, FocalLengthAndRelativePosesFromFundamentalMatrices) {
  const FocalCamera fc = MakeCamera(1000, 750);
  const double true_focal = 650;  // the size-based guess, 1200, is 1.85 times too long
  const Eigen::Matrix3d K = Calibration(true_focal, fc);
  Rng rng(21);
  const std::vector<View> views = GenericViews(14, 1, &rng);
  Reconstruction input;
  input.AddCamera(Camera::Create(1, CameraModelId::kSimplePinhole, 1200, 1000, 750));
  for (size_t i = 0; i < views.size(); ++i) {
    Image image;
    image.image_id = static_cast<image_t>(i + 1);
    image.camera_id = 1;
    image.name = std::to_string(i) + ".png";
    input.AddImage(image);
  }
  std::vector<ImagePairMatches> pairs;
  std::vector<Rigid3d> truth;
  for (size_t i = 0; i < views.size(); ++i) {
    for (size_t j = i + 1; j < std::min(views.size(), i + 4); ++j) {
      std::vector<Eigen::Vector2d> x1, x2;
      Correspondences(views[i], views[j], K, K, fc, fc, 0.5, &rng, &x1, &x2);
      ImagePairMatches p;
      p.image_id1 = static_cast<image_t>(i + 1);
      p.image_id2 = static_cast<image_t>(j + 1);
      Image& im1 = input.GetImage(p.image_id1);
      Image& im2 = input.GetImage(p.image_id2);
      for (size_t k = 0; k < x1.size(); ++k) {
        FeatureMatch m;
        m.idx1 = static_cast<point2D_t>(im1.points2D.size());
        m.idx2 = static_cast<point2D_t>(im2.points2D.size());
        im1.points2D.emplace_back().xy = x1[k];
        im2.points2D.emplace_back().xy = x2[k];
        p.geometry.inlier_matches.push_back(m);
      }
      std::vector<Eigen::Matrix3d> models;
      FundamentalMatrixEightPointEstimator::Estimate(x1, x2, &models);
      ASSERT_EQ(models.size(), 1u);
      p.geometry.F = models[0];
      p.geometry.config = TwoViewConfig::kUncalibrated;
      pairs.push_back(p);  // cam2_from_cam1 left at identity: wrong on purpose
      const Eigen::Matrix3d R = views[j].R * views[i].R.transpose();
      truth.emplace_back(Eigen::Quaterniond(R), views[j].t - R * views[i].t);
    }
  }
  const ViewGraphCalibrationReport r = CalibrateFromViewGraph({}, &input, &pairs);
  EXPECT_TRUE(r.all_calibrated) << r.Brief();
  EXPECT_EQ(r.num_cameras_calibrated, 1);
  EXPECT_EQ(r.num_pairs_used, static_cast<int>(pairs.size()));
  EXPECT_NEAR(input.GetCamera(1).MeanFocalLength(), true_focal, 0.03 * true_focal) << r.Brief();
  EXPECT_FALSE(input.GetCamera(1).has_prior_focal_length);  // still refined by the mapper
  EXPECT_EQ(r.num_pairs_reposed, static_cast<int>(pairs.size()));
  // The remaining focal error (a few percent) tilts the relative rotations a little.
  std::vector<double> errors;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const Rigid3d& pose = pairs[k].geometry.cam2_from_cam1;
    errors.push_back(RotationDistanceDeg(pose.rotation, truth[k].rotation));
    EXPECT_LT(errors.back(), 2.0) << "pair " << k;
    const double cos_t = pose.translation.normalized().dot(truth[k].translation.normalized());
    EXPECT_GT(cos_t, std::cos(3.0 * M_PI / 180)) << "pair " << k;
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.5);
}

TEST(ViewGraphCalibration, KnownIntrinsicsAreLeftAlone) {
  Reconstruction input;
  Camera camera = Camera::Create(1, CameraModelId::kSimplePinhole, 800, 1000, 750);
  camera.has_prior_focal_length = true;
  input.AddCamera(camera);
  std::vector<ImagePairMatches> pairs;
  const ViewGraphCalibrationReport r = CalibrateFromViewGraph({}, &input, &pairs);
  EXPECT_TRUE(r.all_calibrated);
  EXPECT_EQ(r.num_cameras_estimated, 0);
  EXPECT_DOUBLE_EQ(input.GetCamera(1).MeanFocalLength(), 800);
}

TEST(FocalEstimation, BadOptionsAreRefused) {
  FocalEstimationOptions o;
  o.max_focal_factor = 0.1;
  EXPECT_THROW(EstimateFocalLengths({MakeCamera(10, 10)}, {}, o), std::exception);
}

}  // namespace
}  // namespace mvr
