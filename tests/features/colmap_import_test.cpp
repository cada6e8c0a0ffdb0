// COLMAP reads our exported features: `colmap feature_importer` takes the text files, and the
// keypoints in its database (read back with SQLite) are ours, in the same pixel convention.
#include <gtest/gtest.h>

#include <filesystem>

#include "feature_test_images.h"
#include "mvr/features/extraction.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/colmap_features.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(FeatureColmap, FeatureImporterReadsOurExport) {
  std::string out;
  ASSERT_EQ(test::RunCommand("QT_QPA_PLATFORM=offscreen colmap help", &out), 0)
      << "the colmap command is required for this test (scripts/setup.sh installs it)";
  test::TempDir dir;
  std::filesystem::create_directories(dir.File("images"));
  WriteBitmap(dir.File("images/a.png"), test::MakeBlobTexture(200, 150, 1));
  WriteBitmap(dir.File("images/b.png"), test::MakeBlobTexture(200, 150, 2));
  for (const std::string name : {"a.png", "b.png"}) {
    const FeatureSet f = ExtractFeatures(ReadBitmap(dir.File("images/" + name), 1), {});
    ASSERT_GT(f.keypoints.size(), 20u) << name;
    WriteColmapFeatureText(dir.File("colmap/" + name + ".txt"), f);
  }
  ASSERT_EQ(test::RunCommand("QT_QPA_PLATFORM=offscreen colmap feature_importer --database_path " +
                                 dir.File("db.db") + " --image_path " + dir.File("images") +
                                 " --import_path " + dir.File("colmap") + " 2>&1",
                             &out),
            0)
      << out;
  const std::map<std::string, FeatureSet> db = ReadColmapDatabaseFeatures(dir.File("db.db"));
  ASSERT_EQ(db.size(), 2u);
  for (const std::string name : {"a.png", "b.png"}) {
    const FeatureSet exported = ReadColmapFeatureText(dir.File("colmap/" + name + ".txt"));
    const FeatureSet& in_db = db.at(name);
    ASSERT_EQ(in_db.keypoints.size(), exported.keypoints.size()) << name;
    ASSERT_GT(in_db.keypoints.size(), 20u);
    for (size_t i = 0; i < in_db.keypoints.size(); ++i) {
      EXPECT_NEAR(in_db.keypoints[i].x, exported.keypoints[i].x, 1e-4);
      EXPECT_NEAR(in_db.keypoints[i].y, exported.keypoints[i].y, 1e-4);
      EXPECT_NEAR(in_db.keypoints[i].scale, exported.keypoints[i].scale, 1e-3);
      EXPECT_NEAR(std::remainder(in_db.keypoints[i].orientation - exported.keypoints[i].orientation,
                                 2 * M_PI),
                  0.0, 1e-4);
    }
    EXPECT_EQ(in_db.descriptors, exported.descriptors);
  }
}

}  // namespace
}  // namespace mvr
