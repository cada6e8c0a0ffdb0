#include "mvr/io/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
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
  EXPECT_TRUE(IsStaleTemporaryName(".scene.tmp-6510-0", true));         // a killed render's
  EXPECT_FALSE(IsStaleTemporaryName("scene.tmp-6510-0", true));         // no leading dot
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
  WriteStringAtomic(root + "/.scene.tmp-12-0/images/0000.png", "half");
  WriteStringAtomic(root + "/notes.tmp-12", "a user's file");
  std::vector<std::string> removed = RemoveStaleTemporaries(root);
  std::sort(removed.begin(), removed.end());
  ASSERT_EQ(removed.size(), 4u);
  EXPECT_EQ(removed[0], root + "/.scene.tmp-12-0");
  EXPECT_EQ(removed[1], root + "/.sparse.tmp-12");
  EXPECT_EQ(removed[2], root + "/features/b.feat.tmp-12-3");
  EXPECT_EQ(removed[3], root + "/stereo.old-12");
  EXPECT_TRUE(fs::exists(root + "/features/a.feat"));
  EXPECT_TRUE(fs::exists(root + "/notes.tmp-12"));
  EXPECT_FALSE(fs::exists(root + "/.sparse.tmp-12"));
  EXPECT_TRUE(RemoveStaleTemporaries(root).empty());
}

size_t FilesBelow(const std::string& dir) {
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) files += e.is_regular_file();
  return files;
}

// A file size limit (RLIMIT_FSIZE) makes write(2) fail with EFBIG where a full disk gives ENOSPC:
// the same path through the writer, without a mount. Restores the limit when it goes.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);  // the error, not the signal's default kill
    rlimit limit = old_;
    limit.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};

TEST(AtomicFile, AFailedWriteSaysWhyNamesTheTargetAndLeavesItAlone) {
  test::TempDir dir;
  const std::string path = dir.File("a.bin");
  WriteStringAtomic(path, "first");
  const std::string why = std::strerror(EFBIG);
  // One large write and many small ones (the buffered path) both fail past the limit.
  const std::string big(300000, 'x');
  for (bool small_writes : {false, true}) {
    SCOPED_TRACE(small_writes ? "small writes" : "one large write");
    std::string message;
    {
      const FileSizeLimit limit(100000);
      try {
        WriteFileAtomic(path, [&](std::ostream& out) {
          if (small_writes) {
            for (int i = 0; i < 100000; ++i) out << "abc";
          } else {
            out.write(big.data(), big.size());
          }
        });
      } catch (const WriteError& e) {
        message = e.what();
        EXPECT_EQ(e.path(), path);
      }
    }
    EXPECT_EQ(message, path + ": cannot write: " + why);
    EXPECT_EQ(ReadFileToString(path), "first");
    EXPECT_EQ(FilesBelow(dir.path()), 1u);  // no temporary left
  }
  // Below the limit the same writer goes through, byte for byte.
  {
    const FileSizeLimit limit(400000);
    WriteStringAtomic(path, big);
  }
  EXPECT_EQ(ReadFileToString(path), big);
}

TEST(AtomicFile, AFolderWrittenAsAWholeIsMergedOrLeftAsItWas) {
  test::TempDir dir;
  const std::string root = dir.File("sparse");
  WriteStringAtomic(root + "/0/images.txt", "old model");
  WriteStringAtomic(root + "/notes.txt", "a user's file");
  // A writer that fails half-way, on a real write error: the temporary folder goes (its space
  // is free again), the error names the file's final place, and the folder is as it was.
  std::string message;
  {
    const FileSizeLimit limit(1000);
    try {
      WriteDirMerged(root, [&](const std::string& temp) {
        WriteStringAtomic(temp + "/0/cameras.txt", "new cameras");
        WriteStringAtomic(temp + "/0/images.txt", std::string(5000, 'x'));
      });
    } catch (const WriteError& e) {
      message = e.what();
      EXPECT_EQ(e.path(), root + "/0/images.txt");
    }
  }
  EXPECT_EQ(message, root + "/0/images.txt: cannot write: " + std::strerror(EFBIG));
  EXPECT_FALSE(fs::exists(TempDirFor(root)));
  EXPECT_EQ(ReadFileToString(root + "/0/images.txt"), "old model");
  EXPECT_FALSE(fs::exists(root + "/0/cameras.txt"));
  EXPECT_EQ(FilesBelow(dir.path()), 2u);
  // Another exception passes unchanged, and also removes the temporary folder.
  EXPECT_THROW(WriteDirMerged(root,
                              [&](const std::string& temp) {
                                WriteStringAtomic(temp + "/0/images.txt", "half");
                                throw std::runtime_error("the model is bad");
                              }),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(TempDirFor(root)));
  EXPECT_EQ(ReadFileToString(root + "/0/images.txt"), "old model");
  // A writer that succeeds: its files replace theirs, the user's file stays.
  WriteDirMerged(root, [&](const std::string& temp) {
    WriteStringAtomic(temp + "/0/images.txt", "new model");
  });
  EXPECT_EQ(ReadFileToString(root + "/0/images.txt"), "new model");
  EXPECT_EQ(ReadFileToString(root + "/notes.txt"), "a user's file");
  EXPECT_FALSE(fs::exists(TempDirFor(root)));
}

}  // namespace
}  // namespace mvr
