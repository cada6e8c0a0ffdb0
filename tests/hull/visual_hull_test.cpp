#include "mvr/hull/visual_hull.h"

#include <cstdio>
#include <limits>

#include <gtest/gtest.h>

#include "analytic_scenes.h"
#include "mvr/eval/mesh_metrics.h"
#include "mvr/hull/marching_cubes.h"
#include "mvr/hull/silhouette_check.h"

namespace mvr {
namespace {

using test::Icosphere;
using test::MakeViews;
using test::SphereShape;

Camera TestCamera(int size = 200, double focal = 260) {
  return Camera::Create(1, CameraModelId::kSimplePinhole, focal, size, size);
}

struct SphereResult {
  MeshComparison cmp;
  MeshTopology topo;
  VisualHullReport report;
};

SphereResult HullOfSphere(int num_views, int resolution, const Camera& camera) {
  const std::vector<HullView> views = MakeViews(num_views, 4.0, SphereShape(1.0), camera);
  VisualHullOptions options;
  options.resolution = resolution;
  SphereResult r;
  const VisualHull hull = CarveVisualHull(views, options, &r.report);
  const PlyData mesh = ExtractHullSurface(hull);
  r.topo = AnalyzeMeshTopology(mesh);
  MeshComparisonOptions eval;
  eval.voxel_size = hull.voxel_size();
  eval.num_samples = 50000;
  r.cmp = CompareMeshes(mesh, Icosphere(1.0, 5), eval);
  return r;
}

TEST(VisualHull, SphereConvergesWithMoreViews) {
  const Camera camera = TestCamera();
  double last_iou = 0, last_chamfer = 1e9;
  // Measured (96^3, 200x200 px masks): IoU 0.9717 / 0.9904 / 0.9948 and Chamfer 0.274% / 0.096% /
  // 0.051% of the diagonal for 8 / 16 / 32 views. Thresholds leave ~25% of margin.
  const struct {
    int views;
    double min_iou, max_chamfer_rel;
  } cases[] = {{8, 0.96, 0.0035}, {16, 0.985, 0.0013}, {32, 0.992, 0.0007}};
  for (const auto& c : cases) {
    const SphereResult r = HullOfSphere(c.views, 96, camera);
    SCOPED_TRACE("views " + std::to_string(c.views));
    std::printf(
        "sphere, %d views, 96^3: IoU %.4f, Chamfer %.4f%% of the diagonal, containment %.4f%%\n",
        c.views, r.cmp.iou, 100 * r.cmp.chamfer_mean_rel, 100 * r.cmp.containment);
    EXPECT_TRUE(r.topo.IsWatertight());
    EXPECT_GT(r.cmp.iou, last_iou);
    EXPECT_LT(r.cmp.chamfer_mean_rel, last_chamfer);
    EXPECT_GT(r.cmp.iou, c.min_iou);
    EXPECT_LT(r.cmp.chamfer_mean_rel, c.max_chamfer_rel);
    last_iou = r.cmp.iou;
    last_chamfer = r.cmp.chamfer_mean_rel;
    // The hull contains the sphere whatever the number of views.
    EXPECT_GE(r.cmp.containment, 0.999);
    EXPECT_GT(r.cmp.truth_volume_covered, 0.995);
  }
}

TEST(VisualHull, MeshIsWatertightManifoldAndOutward) {
  const SphereResult r = HullOfSphere(24, 64, TestCamera());
  EXPECT_FALSE(r.report.empty);
  EXPECT_TRUE(r.topo.IsWatertight());
  EXPECT_TRUE(r.topo.IsManifold());
  EXPECT_TRUE(r.topo.IsConsistentlyOriented());
  EXPECT_EQ(r.topo.duplicate_vertices, 0u);
  EXPECT_EQ(r.topo.num_components, 1u);
  EXPECT_EQ(r.topo.euler_characteristic, 2);          // a sphere
  EXPECT_GT(r.topo.signed_volume, 4.0 / 3.0 * M_PI);  // outward, and a hull: at least the sphere
}

TEST(VisualHull, ContainsTheSphere) {
  const SphereResult r = HullOfSphere(24, 128, TestCamera());
  EXPECT_GE(r.cmp.containment, 0.999);
  // The surface follows the silhouettes' outlines to sub-pixel precision, so it may cut into the
  // sphere by up to half a pixel (here 0.4 voxel) where it touches it: measured 99.74% of the
  // sphere's voxels inside the hull mesh.
  EXPECT_GT(r.cmp.truth_volume_covered, 0.995);
}

TEST(VisualHull, ProjectsOntoItsSilhouettes) {
  // Consistent silhouettes: the rasterised hull covers each mask and barely leaves it.
  const std::vector<HullView> views = MakeViews(12, 4.0, SphereShape(1.0), TestCamera());
  VisualHullOptions options;
  options.resolution = 96;
  const PlyData mesh = ExtractHullSurface(CarveVisualHull(views, options));
  std::vector<BitmapU8> projections;
  const auto agreement = CompareWithSilhouettes(mesh, views, -1, &projections);
  ASSERT_EQ(agreement.size(), views.size());
  ASSERT_EQ(projections.size(), views.size());
  for (const auto& a : agreement) {
    EXPECT_GT(a.iou, 0.97) << a.name;
    EXPECT_LT(a.projection_outside, 0.02) << a.name;
    EXPECT_LT(a.mask_uncovered, 0.02) << a.name;
  }
  // A silhouette that disagrees (the sphere's mask of one view shrunk by a ring of pixels, so
  // the others cannot carve the ring away from the rest) shows up as mask_uncovered elsewhere.
  std::vector<HullView> shrunk = views;
  BitmapU8& m = shrunk[0].silhouette;
  BitmapU8 eroded = m;
  for (int y = 1; y + 1 < m.height; ++y)
    for (int x = 1; x + 1 < m.width; ++x)
      for (int d = 1; d <= 6 && eroded(x, y); ++d)
        if (!m(std::max(0, x - d), y) || !m(std::min(m.width - 1, x + d), y) ||
            !m(x, std::max(0, y - d)) || !m(x, std::min(m.height - 1, y + d)))
          eroded(x, y) = 0;
  m = eroded;
  const auto bad =
      CompareWithSilhouettes(ExtractHullSurface(CarveVisualHull(shrunk, options)), views);
  double worst = 1.0;
  for (const auto& a : bad) worst = std::min(worst, a.iou);
  EXPECT_LT(worst, 0.95);
}

TEST(VisualHull, CarvingNeverRemovesTheObject) {
  // Every voxel whose centre lies inside the sphere must survive the carving (not kEmpty), and
  // the field must be positive at every voxel that lies deeper than one voxel inside.
  const std::vector<HullView> views = MakeViews(20, 4.0, SphereShape(1.0), TestCamera());
  VisualHullOptions options;
  options.resolution = 64;
  const VisualHull hull = CarveVisualHull(views, options);
  const Eigen::Vector3i d = hull.dims();
  size_t inside = 0, wrongly_empty = 0, wrong_sign = 0;
  for (int k = 0; k < d.z(); ++k)
    for (int j = 0; j < d.y(); ++j)
      for (int i = 0; i < d.x(); ++i) {
        const double r = hull.VoxelCenter(i, j, k).norm();
        if (r >= 1.0) continue;
        ++inside;
        wrongly_empty += hull.VoxelState(i, j, k) == VisualHull::State::kEmpty;
        wrong_sign += r < 1.0 - hull.voxel_size() && hull.Field(i, j, k) <= 0;
      }
  EXPECT_GT(inside, 1000u);
  EXPECT_EQ(wrongly_empty, 0u);
  EXPECT_EQ(wrong_sign, 0u);
}

TEST(VisualHull, ConcavityStaysFilled) {
  const std::vector<HullView> views =
      MakeViews(24, 5.0, test::PittedBoxShape(), TestCamera(200, 200));
  VisualHullOptions options;
  options.resolution = 64;
  VisualHullReport report;
  const VisualHull hull = CarveVisualHull(views, options, &report);
  ASSERT_FALSE(hull.IsEmpty());
  // Every point of the pit (well inside it) is in the hull: silhouettes cannot see a concavity.
  size_t pit = 0, pit_in_hull = 0;
  for (double x = -0.4; x <= 0.4; x += 0.1)
    for (double y = -0.4; y <= 0.4; y += 0.1)
      for (double z = 0.3; z <= 0.9; z += 0.1) {
        ++pit;
        pit_in_hull += hull.Contains(Eigen::Vector3d(x, y, z));
      }
  EXPECT_EQ(pit_in_hull, pit);
  // The hull holds at least the full box [-1, 1]^3 (volume 8), pit included (the pitted box has
  // 7.2); a finite set of views leaves it a little larger than the box (measured 8.41).
  EXPECT_GT(report.volume, 7.95);
  EXPECT_LT(report.volume, 8.8);
  const PlyData mesh = ExtractHullSurface(hull);
  const MeshTopology topo = AnalyzeMeshTopology(mesh);
  EXPECT_TRUE(topo.IsWatertight());
  EXPECT_TRUE(topo.IsManifold());
  EXPECT_NEAR(topo.signed_volume, report.volume, 0.02 * report.volume);
}

TEST(VisualHull, TorusKeepsItsHole) {
  // Views from all around see through the hole: the hull is a single closed surface of genus 1
  // (Euler characteristic 0) and the hole's centre stays empty.
  const std::vector<HullView> views = MakeViews(24, 4.0, test::TorusShape(1.0, 0.35), TestCamera());
  VisualHullOptions options;
  options.resolution = 80;
  const VisualHull hull = CarveVisualHull(views, options);
  EXPECT_FALSE(hull.Contains(Eigen::Vector3d::Zero()));
  EXPECT_FALSE(hull.Contains(Eigen::Vector3d(0.4, 0.0, 0.0)));
  EXPECT_TRUE(hull.Contains(Eigen::Vector3d(1.0, 0.0, 0.0)));
  EXPECT_TRUE(hull.Contains(Eigen::Vector3d(0.0, -1.2, 0.1)));
  const MeshTopology t = AnalyzeMeshTopology(ExtractHullSurface(hull));
  EXPECT_TRUE(t.IsWatertight());
  EXPECT_TRUE(t.IsManifold());
  EXPECT_EQ(t.num_components, 1u);
  EXPECT_EQ(t.euler_characteristic, 0);
  // Volume of the torus: 2 pi^2 R r^2 = 2.418; the hull is a little larger.
  EXPECT_GT(t.signed_volume, 2.0 * M_PI * M_PI * 0.35 * 0.35);
  EXPECT_LT(t.signed_volume, 1.25 * 2.0 * M_PI * M_PI * 0.35 * 0.35);
}

TEST(VisualHull, EmptyMaskGivesEmptyHullWithWarning) {
  std::vector<HullView> views = MakeViews(8, 4.0, SphereShape(1.0), TestCamera(120, 150));
  std::fill(views[3].silhouette.data.begin(), views[3].silhouette.data.end(), 0);
  VisualHullOptions options;
  options.resolution = 32;
  VisualHullReport report;
  const VisualHull hull = CarveVisualHull(views, options, &report);
  EXPECT_TRUE(hull.IsEmpty());
  EXPECT_TRUE(report.empty);
  ASSERT_FALSE(report.warnings.empty());
  EXPECT_NE(report.warnings[0].find("view3.png"), std::string::npos) << report.warnings[0];
  EXPECT_NE(report.warnings[0].find("empty"), std::string::npos);
  const PlyData mesh = ExtractHullSurface(hull);
  EXPECT_TRUE(mesh.vertices.empty());
  EXPECT_TRUE(mesh.faces.empty());
}

TEST(VisualHull, NoViewsGivesEmptyHullWithWarning) {
  VisualHullReport report;
  const VisualHull hull = CarveVisualHull({}, VisualHullOptions(), &report);
  EXPECT_TRUE(hull.IsEmpty());
  EXPECT_FALSE(report.warnings.empty());
}

TEST(VisualHull, DistortedCamerasAreHandled) {
  // The silhouettes are rendered through strongly distorted cameras; the hull must still contain
  // the sphere and be as accurate as with pinhole cameras.
  Camera cam = Camera::Create(1, CameraModelId::kOpenCV, 240, 200, 200);
  cam.params[4] = -0.25;   // k1
  cam.params[5] = 0.05;    // k2
  cam.params[6] = 0.002;   // p1
  cam.params[7] = -0.001;  // p2
  const std::vector<HullView> views = MakeViews(24, 4.0, SphereShape(1.0), cam);
  VisualHullOptions options;
  options.resolution = 64;
  const VisualHull hull = CarveVisualHull(views, options);
  const PlyData mesh = ExtractHullSurface(hull);
  EXPECT_TRUE(AnalyzeMeshTopology(mesh).IsWatertight());
  MeshComparisonOptions eval;
  eval.voxel_size = hull.voxel_size();
  eval.num_samples = 30000;
  const MeshComparison c = CompareMeshes(mesh, Icosphere(1.0, 5), eval);
  EXPECT_GE(c.containment, 0.999);
  EXPECT_GT(c.iou, 0.90);
  EXPECT_LT(c.chamfer_mean_rel, 0.01);
}

TEST(VisualHull, ObjectCutByTheImageBorderIsKeptWhenOutsideIsUnknown) {
  // Narrow cameras close to the sphere: in every view the sphere fills the image and overflows
  // it. Treating the outside of the images as unknown (the default) keeps the sphere; treating it
  // as background carves away whatever some image does not show.
  const Camera narrow = TestCamera(120, 150);  // half-angle 21.8 deg < the sphere's 30 deg at 2.0
  const std::vector<HullView> views = MakeViews(16, 2.0, SphereShape(1.0), narrow);
  VisualHullOptions options;
  options.resolution = 48;
  options.use_bounding_box = true;
  options.bounding_box =
      Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1.1), Eigen::Vector3d::Constant(1.1));
  const VisualHull unknown = CarveVisualHull(views, options);
  options.outside_image = OutsideImage::kBackground;
  const VisualHull background = CarveVisualHull(views, options);
  size_t inside = 0, kept_unknown = 0, kept_background = 0;
  for (int k = 0; k < unknown.dims().z(); ++k)
    for (int j = 0; j < unknown.dims().y(); ++j)
      for (int i = 0; i < unknown.dims().x(); ++i) {
        if (unknown.VoxelCenter(i, j, k).norm() >= 1.0) continue;
        ++inside;
        kept_unknown += unknown.VoxelState(i, j, k) != VisualHull::State::kEmpty;
        kept_background += background.VoxelState(i, j, k) != VisualHull::State::kEmpty;
      }
  EXPECT_EQ(kept_unknown, inside);
  EXPECT_LT(kept_background, inside * 9 / 10);
}

TEST(VisualHull, BoundingBoxFromSilhouettesContainsTheObject) {
  const std::vector<HullView> views = MakeViews(12, 4.0, SphereShape(1.0), TestCamera());
  Eigen::AlignedBox3d box;
  bool bounded = false;
  ASSERT_TRUE(ComputeSilhouetteBoundingBox(views, OutsideImage::kUnknown, &box, &bounded));
  EXPECT_TRUE(bounded);
  EXPECT_TRUE(box.contains(
      Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1))));
  // ... and is tight: at most ~15% larger than the sphere's box on each side.
  EXPECT_LT(box.sizes().maxCoeff(), 2.0 * 1.15);
  // Views that all see the object from the same side leave the depth unbounded.
  std::vector<HullView> one = {views[0]};
  ASSERT_TRUE(ComputeSilhouetteBoundingBox(one, OutsideImage::kUnknown, &box, &bounded));
  EXPECT_FALSE(bounded);
}

TEST(VisualHull, GivenBoundingBoxIsUsed) {
  const std::vector<HullView> views = MakeViews(16, 4.0, SphereShape(1.0), TestCamera());
  VisualHullOptions options;
  options.resolution = 40;
  options.use_bounding_box = true;
  // A box that cuts the sphere at z = 0.5: the hull is clipped there, and still closed.
  options.bounding_box =
      Eigen::AlignedBox3d(Eigen::Vector3d(-2, -2, -2), Eigen::Vector3d(2, 2, 0.5));
  VisualHullReport report;
  const VisualHull hull = CarveVisualHull(views, options, &report);
  EXPECT_FALSE(report.bounding_box_from_silhouettes);
  EXPECT_NEAR(report.voxel_size, 0.1, 1e-12);
  EXPECT_EQ(report.dims, Eigen::Vector3i(40, 40, 25));
  const PlyData mesh = ExtractHullSurface(hull);
  const MeshTopology topo = AnalyzeMeshTopology(mesh);
  EXPECT_TRUE(topo.IsWatertight());
  EXPECT_TRUE(topo.IsManifold());
  Eigen::AlignedBox3d mbox;
  for (const auto& v : mesh.vertices) mbox.extend(v.cast<double>());
  EXPECT_LE(mbox.max().z(), 0.5 + 1e-6);
  EXPECT_GT(mbox.max().z(), 0.35);
}

TEST(VisualHull, ClipBoxCutsTheDerivedBox) {
  // A ground plane at z = -0.5: the hull stops there, keeps its resolution along the longest side
  // of the clipped box, and stays closed.
  const std::vector<HullView> views = MakeViews(16, 4.0, SphereShape(1.0), TestCamera());
  VisualHullOptions options;
  options.resolution = 48;
  options.use_clip_box = true;
  const double inf = std::numeric_limits<double>::infinity();
  options.clip_box =
      Eigen::AlignedBox3d(Eigen::Vector3d(-inf, -inf, -0.5), Eigen::Vector3d::Constant(inf));
  VisualHullReport report;
  const VisualHull hull = CarveVisualHull(views, options, &report);
  EXPECT_TRUE(report.bounding_box_from_silhouettes);
  EXPECT_DOUBLE_EQ(report.bounding_box.min().z(), -0.5);
  EXPECT_GT(report.bounding_box.max().z(), 1.0);
  const PlyData mesh = ExtractHullSurface(hull);
  EXPECT_TRUE(AnalyzeMeshTopology(mesh).IsWatertight());
  float zmin = 1e9f;
  for (const auto& v : mesh.vertices) zmin = std::min(zmin, v.z());
  EXPECT_GE(zmin, -0.5f - 1e-5f);
  EXPECT_LT(zmin, -0.5f + hull.voxel_size());
  // A clip box that misses the objects gives an empty hull with a warning.
  options.clip_box = Eigen::AlignedBox3d(Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6));
  CarveVisualHull(views, options, &report);
  EXPECT_TRUE(report.empty);
  EXPECT_FALSE(report.warnings.empty());
}

TEST(VisualHull, SameInputSameOutput) {
  const std::vector<HullView> views = MakeViews(10, 4.0, SphereShape(1.0), TestCamera(120, 150));
  VisualHullOptions options;
  options.resolution = 48;
  options.num_threads = 1;
  const PlyData a = ExtractHullSurface(CarveVisualHull(views, options));
  options.num_threads = 4;
  const PlyData b = ExtractHullSurface(CarveVisualHull(views, options));
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.faces.size(), b.faces.size());
  EXPECT_TRUE(std::equal(a.vertices.begin(), a.vertices.end(), b.vertices.begin()));
  EXPECT_TRUE(std::equal(a.faces.begin(), a.faces.end(), b.faces.begin()));
}

TEST(VisualHull, LevelStatisticsAddUp) {
  const std::vector<HullView> views = MakeViews(12, 4.0, SphereShape(1.0), TestCamera());
  VisualHullOptions options;
  options.resolution = 64;
  VisualHullReport report;
  CarveVisualHull(views, options, &report);
  ASSERT_GE(report.levels.size(), 4u);
  EXPECT_EQ(report.levels.back().cell_size, 1);
  for (size_t l = 0; l < report.levels.size(); ++l) {
    const CarveLevelStats& s = report.levels[l];
    EXPECT_EQ(s.tested, s.empty + s.full + s.split) << "level " << l;
    if (l + 1 < report.levels.size()) {
      // Children of split cells are tested at the next level (those inside the grid).
      EXPECT_LE(report.levels[l + 1].tested, 8 * s.split);
    }
  }
  EXPECT_EQ(report.levels.back().split, report.num_surface_voxels);
}

TEST(VisualHullOptions, CheckNamesTheField) {
  VisualHullOptions o;
  o.resolution = 0;
  try {
    o.Check();
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "resolution");
  }
}

}  // namespace
}  // namespace mvr
