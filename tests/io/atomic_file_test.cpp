#include "mvr/io/atomic_file.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

TEST(AtomicFile, WriteLeavesNoTemporaryAndFailuresLeaveTheTargetAlone) {
  test::TempDir dir;
  const std::string path = dir.File("sub/a.txt");
  WriteStringAtomic(path, "first");
  EXPECT_EQ(ReadFileToString(path), "first");
  EXPECT_THROW(WriteFileAtomic(path,
                               [](std::ostream& out) {
                                 out << "half";
                                 throw std::runtime_error("writer failed");
                               }),
               std::runtime_error);
  EXPECT_EQ(ReadFileToString(path), "first");
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
}

TEST(AtomicFile, StaleTemporaryNamesAreTheWritersOwnOnly) {
  EXPECT_TRUE(IsStaleTemporaryName("0002.png.feat.tmp-6510-7", false));
  EXPECT_TRUE(IsStaleTemporaryName(".sparse.tmp-6510", true));
  EXPECT_TRUE(IsStaleTemporaryName("sparse.old-6510", true));
  EXPECT_FALSE(IsStaleTemporaryName("0002.png.feat.tmp-6510", false));  // no counter
  EXPECT_FALSE(IsStaleTemporaryName("notes.tmp-a-7", false));
  EXPECT_FALSE(IsStaleTemporaryName("data.tmp-1-2x", false));
  EXPECT_FALSE(IsStaleTemporaryName(".sparse.tmp-6510", false));  // a file, not a folder
  EXPECT_FALSE(IsStaleTemporaryName("sparse.tmp-6510", true));    // no leading dot
  EXPECT_FALSE(IsStaleTemporaryName("photo.old-1.jpg", false));
}

TEST(AtomicFile, RemoveStaleTemporariesRemovesWhatAKilledWriterLeftAndNothingElse) {
  test::TempDir dir;
  const std::string root = dir.File("ws");
  WriteStringAtomic(root + "/features/a.feat", "a");
  WriteStringAtomic(root + "/features/b.feat.tmp-12-3", "half");
  WriteStringAtomic(root + "/.sparse.tmp-12/0/images.txt", "half");
  WriteStringAtomic(root + "/stereo.old-12/x.pfm", "old");
  WriteStringAtomic(root + "/notes.tmp-12", "a user's file");
  std::vector<std::string> removed = RemoveStaleTemporaries(root);
  std::sort(removed.begin(), removed.end());
  ASSERT_EQ(removed.size(), 3u);
  EXPECT_EQ(removed[0], root + "/.sparse.tmp-12");
  EXPECT_EQ(removed[1], root + "/features/b.feat.tmp-12-3");
  EXPECT_EQ(removed[2], root + "/stereo.old-12");
  EXPECT_TRUE(fs::exists(root + "/features/a.feat"));
  EXPECT_TRUE(fs::exists(root + "/notes.tmp-12"));
  EXPECT_FALSE(fs::exists(root + "/.sparse.tmp-12"));
  EXPECT_TRUE(RemoveStaleTemporaries(root).empty());
}

}  // namespace
}  // namespace mvr
