// Faults a batch tool meets, through the mvrecon binary: a second run on a workspace in use, a
// stale lock, a user's folder given as --out, an output that cannot be written, and outputs of
// finished stages that were deleted, truncated or edited afterwards.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "mvr/core/random.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/pipeline/workspace.h"
#include "test_support.h"

namespace mvr {
namespace {

namespace fs = std::filesystem;

std::string Mvrecon(const std::string& args) {
  return test::MvreconBinary() + " " + args + " 2>&1";
}

std::string SmokeScene() {
  return test::SourceDir() + "/datasets-synthetic/smoke.json";
}

std::string HostName() {
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  return host;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A few small textured images (sub-folders allowed in names): enough for the features stage.
void WriteImages(const std::string& dir, const std::vector<std::string>& names) {
  uint64_t state = 12345;
  for (const std::string& name : names) {
    BitmapU8 image(96, 80, 1, 0);
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        image(x, y, 0) = static_cast<uint8_t>(((x / 6 + y / 6) % 2) * 120 + (state >> 59) * 8);
      }
    }
    WriteBitmap(dir + "/" + name, image);
  }
}

TEST(Fault, ASecondRunOnAWorkspaceInUseExitsTwoNamingTheHolder) {
  test::TempDir dir;
  const std::string images = dir.File("images"), ws = dir.File("ws");
  WriteImages(images, {"a.png", "b.png"});
  std::string out;
  fs::create_directories(ws);
  {
    const WorkspaceLock held(ws);  // as a live run on this host holds it
    EXPECT_EQ(test::RunCommand(Mvrecon("reconstruct " + SmokeScene() + " --out " + ws), &out), 2)
        << out;
    EXPECT_NE(out.find("in use by another mvrecon run"), std::string::npos) << out;
    EXPECT_NE(out.find("pid " + std::to_string(getpid()) + " on host " + HostName()),
              std::string::npos)
        << out;
    EXPECT_EQ(test::RunCommand(Mvrecon("features --images " + images + " --out " + ws), &out), 2)
        << out;
    EXPECT_FALSE(fs::exists(ws + "/features")) << "the refused run wrote into the workspace";
  }
  // The lock of a process that died (kill -9 leaves the file): taken over with a warning.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  WriteStringAtomic(ws + "/.mvrecon.lock", "{\"pid\": " + std::to_string(child) + ", \"host\": \"" +
                                               HostName() +
                                               "\", \"since\": \"2026-12-20T20:00:00Z\"}\n");
  EXPECT_EQ(test::RunCommand(Mvrecon("features --images " + images + " --out " + ws), &out), 0)
      << out;
  EXPECT_NE(out.find("taking over the lock of pid " + std::to_string(child)), std::string::npos)
      << out;
  EXPECT_TRUE(fs::exists(ws + "/features/a.png.feat"));
  EXPECT_FALSE(fs::exists(ws + "/.mvrecon.lock"));  // released at the end
}

TEST(Fault, AUserFolderIsNotAWorkspace) {
  test::TempDir dir;
  const std::string images = dir.File("images"), user = dir.File("user");
  WriteImages(images, {"a.png", "b.png"});
  WriteStringAtomic(user + "/features/notes.txt", "mine");
  WriteStringAtomic(user + "/sparse/0/model.txt", "mine");
  WriteStringAtomic(user + "/thesis.tex", "mine");
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("features --images " + images + " --out " + user), &out), 2)
      << out;
  EXPECT_NE(out.find("mvrecon did not make"), std::string::npos) << out;
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(user + "/.mvrecon"));
  EXPECT_EQ(test::RunCommand(Mvrecon("reconstruct " + SmokeScene() + " --out / --force"), &out), 2)
      << out;
  EXPECT_NE(out.find("/ is the root of the file system"), std::string::npos) << out;
  // --force adopts it; mvrecon's files go in, the user's stay, also on a second run.
  for (int run = 0; run < 2; ++run) {
    EXPECT_EQ(test::RunCommand(
                  Mvrecon("features --images " + images + " --out " + user + " --force"), &out),
              0)
        << out;
  }
  EXPECT_TRUE(fs::exists(user + "/features/a.png.feat"));
  EXPECT_EQ(ReadText(user + "/features/notes.txt"), "mine");
  EXPECT_EQ(ReadText(user + "/sparse/0/model.txt"), "mine");
  EXPECT_EQ(ReadText(user + "/thesis.tex"), "mine");
}

TEST(Fault, AFeatureFileThatCannotBeWrittenFailsTheStage) {
  test::TempDir dir;
  const std::string images = dir.File("images"), ws = dir.File("ws");
  WriteImages(images, {"c.png", "sub/a.png", "sub/b.png"});
  std::string out;
  const std::string features = "features --images " + images + " --out " + ws;
  ASSERT_EQ(test::RunCommand(Mvrecon(features), &out), 0) << out;
  // A file where the stage needs a folder (chmod would not stop a test run as root).
  fs::remove_all(ws + "/features/sub");
  WriteStringAtomic(ws + "/features/sub", "in the way");
  EXPECT_EQ(test::RunCommand(Mvrecon(features + " --force"), &out), 1) << out;
  EXPECT_NE(out.find(ws + "/features/sub/a.png.feat"), std::string::npos) << out;
  EXPECT_NE(out.find("2 of 3 images could not be written"), std::string::npos) << out;
  ASSERT_EQ(test::RunCommand(Mvrecon("plan " + images + " --out " + ws), &out), 0) << out;
  EXPECT_NE(out.find("features     run      not finished by an earlier run"), std::string::npos)
      << out;
  fs::remove(ws + "/features/sub");
  EXPECT_EQ(test::RunCommand(Mvrecon(features), &out), 0) << out;
  EXPECT_TRUE(fs::exists(ws + "/features/sub/a.png.feat"));
}

// The smoke scene to a sparse model, then outputs of finished stages damaged one at a time: each
// is named in `plan`, recomputed with a warning, and the model is whole again.
TEST(Fault, DamagedOutputsOfFinishedStagesAreRecomputed) {
  test::TempDir dir;
  const std::string ws = dir.File("ws");
  const std::string args = SmokeScene() + " --out " + ws + " --skip stereo,hull --threads 2";
  std::string out;
  ASSERT_EQ(test::RunCommand(Mvrecon("reconstruct " + args), &out), 0) << out;
  ASSERT_NE(out.find("registered=16"), std::string::npos) << out;

  // A deleted feature file, rerun from matching: not an image fewer, the features stage again.
  fs::remove(ws + "/features/0003.png.feat");
  ASSERT_EQ(test::RunCommand(Mvrecon("plan " + args + " --from matching"), &out), 0) << out;
  EXPECT_NE(out.find("features     run      output damaged: features/0003.png.feat is missing"),
            std::string::npos)
      << out;
  ASSERT_EQ(test::RunCommand(Mvrecon("reconstruct " + args + " --from matching"), &out), 0) << out;
  EXPECT_NE(out.find("[warning] stage features: output damaged: features/0003.png.feat"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("registered=16"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(ws + "/features/0003.png.feat"));

  // A deleted model: not "cached (up to date)".
  fs::remove_all(ws + "/sparse/0");
  ASSERT_EQ(test::RunCommand(Mvrecon("plan " + args), &out), 0) << out;
  EXPECT_NE(out.find("sparse       run      output damaged: sparse/0/"), std::string::npos) << out;
  ASSERT_EQ(test::RunCommand(Mvrecon("reconstruct " + args), &out), 0) << out;
  EXPECT_NE(out.find("registered=16"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(ws + "/sparse/0/images.txt"));

  // An edited byte of the model, then a truncated match file.
  std::string points = ReadText(ws + "/sparse/0/points3D.txt");
  points[points.size() - 2] = points[points.size() - 2] == '1' ? '2' : '1';
  WriteStringAtomic(ws + "/sparse/0/points3D.txt", points);
  ASSERT_EQ(test::RunCommand(Mvrecon("plan " + args), &out), 0) << out;
  EXPECT_NE(out.find("sparse       run      output damaged: sparse/0/points3D.txt was changed "
                     "after the stage wrote it"),
            std::string::npos)
      << out;
  fs::resize_file(ws + "/matches/matches.bin", 1000);
  ASSERT_EQ(test::RunCommand(Mvrecon("plan " + args), &out), 0) << out;
  EXPECT_NE(out.find("matching     run      output damaged: matches/matches.bin has 1000 bytes"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("features     cached"), std::string::npos) << out;
  ASSERT_EQ(test::RunCommand(Mvrecon("reconstruct " + args), &out), 0) << out;
  EXPECT_NE(out.find("registered=16"), std::string::npos) << out;
  ASSERT_EQ(test::RunCommand(Mvrecon("plan " + args), &out), 0) << out;
  EXPECT_EQ(out.find("run  "), std::string::npos) << out;  // everything up to date again
}

}  // namespace
}  // namespace mvr
