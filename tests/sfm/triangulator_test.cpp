#include "mvr/sfm/triangulator.h"

#include <gtest/gtest.h>

#include "mvr/core/random.h"
#include "sfm_test_util.h"

namespace mvr {
namespace {

std::vector<TriangulationView> Views(const Camera& camera, const std::vector<Rigid3d>& poses,
                                     const Eigen::Vector3d& X) {
  std::vector<TriangulationView> views;
  for (const Rigid3d& pose : poses) {
    TriangulationView v;
    v.cam_from_world = pose.ToMatrix();
    v.center = pose.Center();
    v.camera = &camera;
    v.pixel = camera.ImgFromCam(pose * X);
    v.normalized = camera.CamFromImg(v.pixel);
    views.push_back(v);
  }
  return views;
}

std::vector<Rigid3d> Ring(int n, double radius, double step_rad) {
  std::vector<Rigid3d> poses;
  for (int i = 0; i < n; ++i) {
    const double a = step_rad * i;
    const Eigen::Vector3d c(radius * std::sin(a), 0, -radius * std::cos(a));
    const Eigen::Vector3d z = (-c).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;
    const Eigen::Quaterniond q(R);
    poses.emplace_back(q, -(q * c));
  }
  return poses;
}

TEST(TriangulateViews, ExactAndFlagsAnOutlierView) {
  const Camera camera = Camera::Create(1, CameraModelId::kSimpleRadial, 500, 640, 480);
  const Eigen::Vector3d X(0.2, -0.1, 0.3);
  std::vector<TriangulationView> views = Views(camera, Ring(6, 5, 0.2), X);
  TriangulationOptions o;
  Eigen::Vector3d est;
  std::vector<char> inliers;
  ASSERT_TRUE(TriangulateViews(views, o, &est, &inliers));
  EXPECT_LT((est - X).norm(), 1e-9);
  EXPECT_EQ(std::count(inliers.begin(), inliers.end(), 1), 6);
  // One view 25 px off: it is flagged, the point stays exact.
  views[2].pixel += Eigen::Vector2d(25, -10);
  views[2].normalized = camera.CamFromImg(views[2].pixel);
  ASSERT_TRUE(TriangulateViews(views, o, &est, &inliers));
  EXPECT_LT((est - X).norm(), 1e-8);
  EXPECT_EQ(inliers[2], 0);
  EXPECT_EQ(std::count(inliers.begin(), inliers.end(), 1), 5);
}

TEST(TriangulateViews, RejectsNarrowRaysAndPointsBehind) {
  const Camera camera = Camera::Create(1, CameraModelId::kSimplePinhole, 500, 640, 480);
  TriangulationOptions o;
  o.min_tri_angle_deg = 2.0;
  Eigen::Vector3d est;
  std::vector<char> inliers;
  // Two views 0.5 degrees apart.
  EXPECT_FALSE(TriangulateViews(
      Views(camera, Ring(2, 5, 0.5 * M_PI / 180), Eigen::Vector3d::Zero()), o, &est, &inliers));
  // Observations that only a point behind both cameras explains.
  std::vector<TriangulationView> views = Views(camera, Ring(2, 5, 0.3), Eigen::Vector3d::Zero());
  const Eigen::Vector3d behind = 2.0 * views[0].center;  // further out than the camera
  for (TriangulationView& v : views) {
    const Eigen::Vector3d p = v.cam_from_world * behind.homogeneous();
    v.normalized = p.hnormalized();
    v.pixel = camera.ImgFromCam(Eigen::Vector3d(v.normalized.x(), v.normalized.y(), 1.0));
  }
  EXPECT_FALSE(TriangulateViews(views, o, &est, &inliers));
  EXPECT_FALSE(TriangulateViews({views[0]}, o, &est, &inliers));
}

TEST(Triangulator, TriangulatesRegisteredImagesWithinTheNoise) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(8, 1500, 500, 640, 480, 1);
  test::GraphFixture f(gt);
  Triangulator triangulator(f.graph, &f.rec, {});
  TriangulationStats total;
  for (image_t id = 1; id <= 8; ++id) {
    f.RegisterAtTruth(id);
    total += triangulator.TriangulateImage(id);
  }
  f.rec.Validate();
  // A point for (almost) every track of three or more images (two-view tracks are left out).
  size_t long_tracks = 0;
  for (track_t t = 0; t < f.graph.tracks().NumTracks(); ++t) {
    long_tracks += f.graph.tracks().TrackLength(t) >= 3;
  }
  ASSERT_GT(long_tracks, 250u);
  EXPECT_GT(total.num_created, 0.95 * long_tracks);
  // Each point's observations lie in one track.
  for (const auto& [pid, point] : f.rec.Points3D()) {
    const track_t t = f.graph.tracks().TrackOf(point.track[0].image_id, point.track[0].point2D_idx);
    for (const TrackElement& el : point.track) {
      EXPECT_EQ(f.graph.tracks().TrackOf(el.image_id, el.point2D_idx), t);
    }
  }
  EXPECT_LT(f.rec.ComputeMeanReprojectionError(), 0.5);
  // Almost every point lies near the true surface (a ball of radius ~1.5).
  size_t near = 0;
  for (const auto& [pid, point] : f.rec.Points3D()) near += std::abs(point.xyz.norm() - 1.5) < 0.2;
  EXPECT_GT(near, 0.97 * f.rec.NumPoints3D());
  // Re-triangulation after the fact adds nothing new to a complete model.
  const size_t before = f.rec.NumPoints3D();
  const TriangulationStats again = triangulator.Retriangulate();
  EXPECT_LE(f.rec.NumPoints3D(), before + again.num_created);
  f.rec.Validate();
}

TEST(Triangulator, LeavesTwoViewTracksOutUnlessAsked) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(8, 1500, 500, 640, 480, 3);
  test::GraphFixture f(gt);
  const FeatureTracks& tracks = f.graph.tracks();
  size_t two_view = 0;
  for (track_t t = 0; t < tracks.NumTracks(); ++t) two_view += tracks.TrackLength(t) == 2;
  ASSERT_GT(two_view, 20u);  // the fixture has tracks that only two images see
  for (image_t id = 1; id <= 8; ++id) f.RegisterAtTruth(id);
  const auto count_two_view_points = [&](const Reconstruction& rec) {
    size_t n = 0;
    for (const auto& [pid, p] : rec.Points3D()) {
      n += tracks.TrackLength(tracks.TrackOf(p.track[0].image_id, p.track[0].point2D_idx)) == 2;
    }
    return n;
  };
  Reconstruction with = f.rec;
  Triangulator skipping(f.graph, &f.rec, {});
  for (image_t id = 1; id <= 8; ++id) skipping.TriangulateImage(id);
  skipping.Retriangulate();
  EXPECT_GT(f.rec.NumPoints3D(), 200u);
  EXPECT_EQ(count_two_view_points(f.rec), 0u);
  TriangulationOptions keep;
  keep.ignore_two_view_tracks = false;
  Triangulator keeping(f.graph, &with, keep);
  for (image_t id = 1; id <= 8; ++id) keeping.TriangulateImage(id);
  keeping.Retriangulate();
  EXPECT_GT(count_two_view_points(with), two_view / 2);
  EXPECT_EQ(with.NumPoints3D() - count_two_view_points(with), f.rec.NumPoints3D());
}

TEST(Triangulator, MergesDuplicatesOfOnePointOnly) {
  const Reconstruction gt = test::MakeOrbitGroundTruth(12, 1500, 500, 640, 480, 2);
  test::GraphFixture f(gt);
  for (image_t id = 1; id <= 12; ++id) f.RegisterAtTruth(id);
  Triangulator triangulator(f.graph, &f.rec, {});
  for (image_t id = 1; id <= 12; ++id) triangulator.TriangulateImage(id);
  // Split points with four or more observations into two halves: two duplicates each.
  std::vector<std::pair<point3D_t, point3D_t>> split;
  std::vector<point3D_t> ids;
  for (const auto& [pid, p] : f.rec.Points3D()) {
    if (p.track.size() >= 4) ids.push_back(pid);
  }
  for (point3D_t pid : ids) {
    const Point3D p = f.rec.GetPoint3D(pid);
    Track second(p.track.begin() + 2, p.track.end());
    for (const TrackElement& el : second) f.rec.DeleteObservation(el.image_id, el.point2D_idx);
    const point3D_t b = f.rec.AddPoint3D(p.xyz + Eigen::Vector3d(1e-4, 0, 0), second);
    split.emplace_back(pid, b);
  }
  ASSERT_GT(split.size(), 20u);
  const size_t before = f.rec.NumPoints3D();
  // Two different points (no common image) do not merge: no single point fits both tracks.
  point3D_t p = kInvalidPoint3DId, q = kInvalidPoint3DId;
  for (const auto& [pid, pt] : f.rec.Points3D()) {
    if (p == kInvalidPoint3DId) {
      p = pid;
      continue;
    }
    bool common = false;
    for (const TrackElement& a : f.rec.GetPoint3D(p).track) {
      for (const TrackElement& b : pt.track) common |= a.image_id == b.image_id;
    }
    if (!common && (pt.xyz - f.rec.GetPoint3D(p).xyz).norm() > 0.5) {
      q = pid;
      break;
    }
  }
  ASSERT_NE(q, kInvalidPoint3DId);
  EXPECT_EQ(triangulator.TryMerge(p, q, 4.0), kInvalidPoint3DId);
  EXPECT_TRUE(f.rec.HasPoint3D(p) && f.rec.HasPoint3D(q));
  std::vector<point3D_t> firsts;
  for (const auto& s : split) firsts.push_back(s.first);
  const TriangulationStats stats = triangulator.MergeTracks(firsts);
  EXPECT_EQ(stats.num_merged, split.size());
  EXPECT_EQ(f.rec.NumPoints3D(), before - split.size());
  f.rec.Validate();
}

}  // namespace
}  // namespace mvr
