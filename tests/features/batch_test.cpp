#include "mvr/features/batch.h"

#include <gtest/gtest.h>

#include <fstream>

#include "mvr/io/colmap_features.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(FeatureBatch, ColmapTextRejectsMalformedFiles) {
  test::TempDir dir;
  std::ofstream(dir.File("bad.txt")) << "2 64\n";
  EXPECT_THROW(ReadColmapFeatureText(dir.File("bad.txt")), InputError);
  std::ofstream(dir.File("short.txt")) << "1 128\n1 2 3 4 5\n";
  EXPECT_THROW(ReadColmapFeatureText(dir.File("short.txt")), InputError);
}

}  // namespace
}  // namespace mvr
