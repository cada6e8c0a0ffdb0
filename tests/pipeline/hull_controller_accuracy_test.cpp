// The visual hull of every rendered scene with masks (datasets-synthetic/, rendered once into
// build/fixtures/synth) against its true object mesh: the hull must contain the objects, be a
// closed manifold, agree with the masks, and tighten as views are added (nested view subsets).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <ostream>

#include "mvr/pipeline/hull_controller.h"
#include "mvr/synth/renderer.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string Rendered(const std::string& name) {
  return EnsureSceneRendered(test::SourceDir() + "/datasets-synthetic/" + name + ".json", 0,
                             test::FixtureCacheDir() + "/synth");
}

struct SceneCase {
  const char* name;
  std::vector<int> view_counts;  // nested subsets: each count divides the next
  // Thresholds for the full view set at 128^3, from measured values (in brackets) with margin.
  double min_iou;
  double max_chamfer_rel;
};

void PrintTo(const SceneCase& c, std::ostream* os) {
  *os << c.name;
}

class HullAccuracy : public ::testing::TestWithParam<SceneCase> {};

TEST_P(HullAccuracy, ContainsTheObjectsAndTightensWithViews) {
  const SceneCase& sc = GetParam();
  const std::string dir = Rendered(sc.name);
  ASSERT_TRUE(fs::is_directory(dir + "/masks")) << sc.name << " has no masks";
  test::TempDir out;
  double last_iou = 0, last_chamfer = 1e9;
  for (int n : sc.view_counts) {
    SCOPED_TRACE(std::string(sc.name) + ", " + std::to_string(n) + " views");
    HullRunOptions o;
    o.model_dir = dir + "/gt";
    o.masks_dir = dir + "/masks";
    o.out_dir = out.File(std::to_string(n));
    o.truth_mesh = dir + "/gt/object_mesh.ply";
    o.carving.resolution = 128;
    o.max_views = n;
    o.evaluation.num_samples = 50000;
    const HullRunSummary s = RunHull(o);
    ASSERT_TRUE(s.evaluated);
    const MeshComparison& c = s.evaluation;
    std::printf(
        "%s, %d views, 128^3: IoU %.4f, Chamfer %.3f%% of the diagonal, containment "
        "%.4f%%, silhouette IoU %.4f\n",
        sc.name, n, c.iou, 100 * c.chamfer_mean_rel, 100 * c.containment, s.silhouette_mean_iou);
    EXPECT_EQ(s.num_views, static_cast<size_t>(n));
    EXPECT_TRUE(s.topology.IsWatertight());
    EXPECT_TRUE(s.topology.IsManifold());
    EXPECT_TRUE(s.topology.IsConsistentlyOriented());
    EXPECT_GE(c.containment, 0.999);
    EXPECT_GT(c.truth_volume_covered, 0.99);
    // The rasterised hull matches the masks (not checked for the sparsest subsets, whose boxes
    // are long and whose voxels are coarse: smoke with 2 views gives 0.959).
    if (n == sc.view_counts.back()) {
      EXPECT_GT(s.silhouette_mean_iou, 0.98);
    }
    // Nested view sets: the hull can only shrink towards the objects.
    EXPECT_GE(c.iou, last_iou - 0.002);
    EXPECT_LE(c.chamfer_mean_rel, last_chamfer + 0.0002);
    last_iou = c.iou;
    last_chamfer = c.chamfer_mean_rel;
  }
  EXPECT_GT(last_iou, sc.min_iou);
  EXPECT_LT(last_chamfer, sc.max_chamfer_rel);
}

// Measured (128^3, full view sets): smoke IoU 0.866, Chamfer 0.61%; turntable 0.825, 1.24%;
// default 0.649, 0.69%.
INSTANTIATE_TEST_SUITE_P(Scenes, HullAccuracy,
                         ::testing::Values(SceneCase{"smoke", {2, 4, 8}, 0.84, 0.0075},
                                           SceneCase{"turntable", {5, 10, 30}, 0.80, 0.0145},
                                           SceneCase{"default", {6, 12, 24}, 0.62, 0.0085}),
                         [](const ::testing::TestParamInfo<SceneCase>& info) {
                           return std::string(info.param.name);
                         });

}  // namespace
}  // namespace mvr
