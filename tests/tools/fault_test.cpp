// Faults a batch tool meets, through the mvrecon binary: a second run on a workspace in use, a
// stale lock, a user's folder given as --out, an output that cannot be written, outputs of
// finished stages that were deleted, truncated or edited afterwards, SIGKILL at seeded points of
// a whole run, and a full disk or a read-only place (a tmpfs mounted by the test, as root).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "mvr/core/random.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/io/pfm.h"
#include "mvr/io/ply.h"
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

// The outputs two runs of the same input and seed must agree on byte for byte: everything but
// what records times or holds the run's own bookkeeping (summaries, stamps, reports, the lock).
std::map<std::string, std::string> DeterministicOutputs(const std::string& ws) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(ws)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), ws).string();
    const std::string ext = e.path().extension().string();
    if (ext == ".json" || ext == ".html" || ext == ".lock" || rel.rfind("report", 0) == 0 ||
        rel.rfind(".mvrecon", 0) == 0) {
      continue;
    }
    out[rel] = ReadText(e.path().string());
  }
  return out;
}

// Every file under a final name is whole: each kind is read back by its own reader (which checks
// sizes, checksums and counts). Returns the problems.
// The rerun's outputs (relative path -> bytes) are the uninterrupted run's: none missing, none
// different, none extra.
void ExpectSameOutputs(const std::map<std::string, std::string>& expected,
                       const std::map<std::string, std::string>& got) {
  for (const auto& [rel, bytes] : expected) {
    const auto it = got.find(rel);
    if (it == got.end()) {
      ADD_FAILURE() << rel << " missing after the rerun";
    } else if (it->second != bytes) {
      ADD_FAILURE() << rel << " differs from the uninterrupted run's";
    }
  }
  for (const auto& [rel, bytes] : got) {
    if (!expected.count(rel)) ADD_FAILURE() << rel << " is not in the uninterrupted run";
  }
}

std::vector<std::string> HalfWrittenFiles(const std::string& ws) {
  std::vector<std::string> bad;
  for (const auto& e : fs::recursive_directory_iterator(ws)) {
    if (!e.is_regular_file()) continue;
    const std::string path = e.path().string(), ext = e.path().extension().string();
    try {
      if (ext == ".feat") ReadFeatureFile(path);
      if (ext == ".bin" && e.path().filename() == "matches.bin") ReadMatchFile(path);
      if (ext == ".ply") ReadPly(path);
      if (ext == ".pfm") ReadPfm(path);
      if (e.path().filename() == "points3D.txt") ReadColmapModel(e.path().parent_path().string());
    } catch (const std::exception& x) {
      bad.push_back(path + ": " + x.what());
    }
  }
  return bad;
}

// Starts `command` (exec'd by sh, so the pid is mvrecon's), kills it with SIGKILL after
// `seconds` unless it finished; returns whether it was still running.
bool RunAndKill(const std::string& command, double seconds) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + command + " >/dev/null 2>&1").c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::microseconds(int64_t(seconds * 1e6));
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return true;
}

// The smoke scene rendered into dir/scene without its gt/ (so that no stage spends its time
// scoring): a folder input; returns its path.
std::string RenderSmokeWithoutTruth(const test::TempDir& dir) {
  const std::string scene = dir.File("scene");
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("-q render " + SmokeScene() + " --out " + scene), &out), 0)
      << out;
  fs::remove_all(scene + "/gt");
  return scene;
}

TEST(Fault, KilledAtTwentyPointsEveryRerunGivesTheUninterruptedOutputs) {
  test::TempDir dir;
  std::string out;
  // The input once (rendering is not a stage of a folder's run), then an uninterrupted run of
  // every stage: features, matching, sparse, stereo (two pairs of the model) and the hull. One
  // thread: the sparse stage's multi-threaded sums (bundle adjustment) run in a thread-dependent
  // order, and two-thread runs differ from each other in the last digits of the poses.
  const std::string scene = RenderSmokeWithoutTruth(dir);
  const std::string config = dir.File("config.json");
  WriteStringAtomic(
      config, R"({"stereo": {"pairs": "model", "max_pairs": 2}, "hull": {"resolution": 64}})");
  auto args = [&](const std::string& ws) {
    return "-q reconstruct " + scene + " --out " + ws + " --threads 1 --config " + config;
  };
  const std::string ref = dir.File("ref");
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(test::RunCommand(Mvrecon(args(ref)), &out), 0) << out;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::map<std::string, std::string> expected = DeterministicOutputs(ref);
  for (const char* must : {"features/0003.png.feat", "matches/matches.bin", "sparse/0/points3D.txt",
                           "hull/hull.ply"}) {
    ASSERT_TRUE(expected.count(must)) << must << "\n" << out;
  }
  bool stereo = false;
  for (const auto& [rel, bytes] : expected) stereo |= rel.rfind("stereo/", 0) == 0;
  ASSERT_TRUE(stereo) << "no stereo output to check";

  // Twenty kill points spread over the run (one in each twentieth, seeded), each in a workspace
  // of its own; then the same command again, to the end.
  constexpr int kPoints = 20;
  Rng rng(20261221);
  int killed = 0;
  for (int k = 0; k < kPoints; ++k) {
    const double at = seconds * (k + rng.Uniform()) / kPoints;
    const std::string ws = dir.File("ws" + std::to_string(k));
    SCOPED_TRACE("killed after " + std::to_string(at) + " s of " + std::to_string(seconds));
    killed += RunAndKill(test::MvreconBinary() + " " + args(ws), at);
    if (fs::exists(ws)) {
      for (const std::string& b : HalfWrittenFiles(ws)) ADD_FAILURE() << "half-written: " << b;
    }
    ASSERT_EQ(test::RunCommand(Mvrecon(args(ws)), &out), 0) << out;
    ExpectSameOutputs(expected, DeterministicOutputs(ws));
  }
  // Most points fell inside the run (a faster rerun may finish before the last ones).
  EXPECT_GE(killed, kPoints / 2);
}

// Determinism across thread counts (the documented exception): one and two threads give the same
// feature and match files byte for byte, and the same model up to the last digits (bundle
// adjustment sums in a thread-dependent order): the same images, the same number of points, and
// poses and points within 1e-6 of the scene's size (bundle adjustment stops at a relative cost
// change, so the last digits can move that far; the errors that matter are 1e-3 and up).
TEST(Fault, OneAndTwoThreadsGiveTheSameFeaturesMatchesAndModel) {
  test::TempDir dir;
  std::string out;
  const std::string scene = RenderSmokeWithoutTruth(dir);
  const std::string one = dir.File("one"), two = dir.File("two");
  for (const auto& [ws, threads] : {std::pair<std::string, int>{one, 1}, {two, 2}}) {
    ASSERT_EQ(test::RunCommand(Mvrecon("-q reconstruct " + scene + " --out " + ws +
                                       " --skip stereo,hull --threads " + std::to_string(threads)),
                               &out),
              0)
        << out;
  }
  size_t compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(one)) {
    const std::string rel = fs::relative(e.path(), one).string();
    if (e.path().extension() != ".feat" && e.path().filename() != "matches.bin") continue;
    EXPECT_EQ(ReadText(e.path().string()), ReadText(two + "/" + rel)) << rel;
    ++compared;
  }
  EXPECT_EQ(compared, 17u);  // 16 feature files and the match file
  const Reconstruction a = ReadColmapModel(one + "/sparse/0");
  const Reconstruction b = ReadColmapModel(two + "/sparse/0");
  ASSERT_EQ(a.RegImageIds(), b.RegImageIds());
  ASSERT_EQ(a.NumPoints3D(), b.NumPoints3D());
  double size = 0;
  for (image_t id : a.RegImageIds()) {
    size = std::max(size, a.GetImage(id).ProjectionCenter().norm());
  }
  for (image_t id : a.RegImageIds()) {
    const Image& ia = a.GetImage(id);
    const Image& ib = b.GetImage(id);
    EXPECT_LT(ia.cam_from_world.rotation.angularDistance(ib.cam_from_world.rotation), 1e-7)
        << ia.name;
    EXPECT_LT((ia.ProjectionCenter() - ib.ProjectionCenter()).norm(), 1e-6 * size) << ia.name;
  }
  for (const auto& [id, p] : a.Points3D()) {
    ASSERT_TRUE(b.HasPoint3D(id));
    EXPECT_LT((p.xyz - b.GetPoint3D(id).xyz).norm(), 1e-6 * size) << "point " << id;
  }
}

// A tmpfs mounted for one test (mount(2) needs root or CAP_SYS_ADMIN: without it, Mount says why
// and the test skips); unmounted when it goes.
class TmpfsMount {
 public:
  explicit TmpfsMount(std::string dir) : dir_(std::move(dir)) { fs::create_directories(dir_); }
  ~TmpfsMount() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
  }
  // "" when mounted, else the reason.
  std::string Mount(const std::string& options) {
    if (mount("tmpfs", dir_.c_str(), "tmpfs", 0, options.c_str()) != 0) {
      return "cannot mount a tmpfs at " + dir_ + " (" + std::strerror(errno) + ")";
    }
    mounted_ = true;
    return "";
  }
  // A new size ("size=123k") or read-only / writable again (MS_RDONLY in flags or not).
  void Remount(unsigned long flags, const std::string& options) {
    ASSERT_EQ(mount("tmpfs", dir_.c_str(), "tmpfs", MS_REMOUNT | flags, options.c_str()), 0)
        << dir_ << " " << options << ": " << std::strerror(errno);
  }
  uint64_t UsedBytes() const {
    struct statvfs st {};
    statvfs(dir_.c_str(), &st);
    return static_cast<uint64_t>(st.f_blocks - st.f_bfree) * st.f_frsize;
  }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  bool mounted_ = false;
};

// A read-only bind mount of a folder onto itself (root ignores chmod 0555); unmounted when it
// goes.
class ReadOnlyBind {
 public:
  explicit ReadOnlyBind(std::string dir) : dir_(std::move(dir)) {
    fs::create_directories(dir_);
    if (mount(dir_.c_str(), dir_.c_str(), nullptr, MS_BIND, nullptr) != 0) {
      problem_ = "cannot bind-mount " + dir_ + " (" + std::strerror(errno) + ")";
      return;
    }
    mounted_ = true;
    if (mount(nullptr, dir_.c_str(), nullptr, MS_REMOUNT | MS_BIND | MS_RDONLY, nullptr) != 0) {
      problem_ = "cannot remount " + dir_ + " read-only (" + std::strerror(errno) + ")";
    }
  }
  ~ReadOnlyBind() { Release(); }
  void Release() {
    if (mounted_) umount2(dir_.c_str(), MNT_DETACH);
    mounted_ = false;
  }
  const std::string& problem() const { return problem_; }

 private:
  std::string dir_;
  std::string problem_;
  bool mounted_ = false;
};

// Every file below ws/DIR for each DIR, with its bytes (stamps included).
std::map<std::string, std::string> FilesOf(const std::string& ws,
                                           const std::vector<std::string>& dirs) {
  std::map<std::string, std::string> out;
  for (const std::string& d : dirs) {
    if (!fs::exists(ws + "/" + d)) continue;
    for (const auto& e : fs::recursive_directory_iterator(ws + "/" + d)) {
      if (e.is_regular_file()) out[fs::relative(e.path(), ws).string()] = ReadText(e.path());
    }
  }
  return out;
}

// The files and folders named as the atomic writers name their temporaries.
std::vector<std::string> Temporaries(const std::string& ws) {
  std::vector<std::string> found;
  for (const auto& e : fs::recursive_directory_iterator(ws)) {
    if (IsStaleTemporaryName(e.path().filename().string(), e.is_directory())) {
      found.push_back(e.path().string());
    }
  }
  return found;
}

// The lines of a run's output that report an error ("[error] ..." from the log, "error: ..." from
// the binary's last word).
std::vector<std::string> ErrorLines(const std::string& out) {
  std::vector<std::string> lines;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("[error]", 0) == 0 || line.rfind("error:", 0) == 0) lines.push_back(line);
  }
  return lines;
}

// The stages of a whole run in order, with their folders; the smoke scene rendered once without
// its truth and an uninterrupted run of it, shared by the tests of full disks and read-only places.
const std::vector<std::pair<std::string, std::string>> kStageDirs = {{"features", "features"},
                                                                     {"matching", "matches"},
                                                                     {"sparse", "sparse"},
                                                                     {"stereo", "stereo"},
                                                                     {"hull", "hull"}};

class FaultDisk : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    scene_ = RenderSmokeWithoutTruth(*dir_);
    config_ = dir_->File("config.json");
    WriteStringAtomic(
        config_, R"({"stereo": {"pairs": "model", "max_pairs": 2}, "hull": {"resolution": 64}})");
    ref_ = dir_->File("ref");
    std::string out;
    ASSERT_EQ(test::RunCommand(Mvrecon(Args(ref_)), &out), 0) << out;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // One thread: byte-identical models run to run (see the kill test).
  static std::string Args(const std::string& ws) {
    return "-q reconstruct " + scene_ + " --out " + ws + " --threads 1 --config " + config_;
  }
  // The rerun after the fault: it says the stages before `first_rerun` are cached and gives the
  // uninterrupted run's outputs.
  static void ExpectResumes(const std::string& ws, size_t first_rerun) {
    std::string out;
    ASSERT_EQ(test::RunCommand(Mvrecon(Args(ws).substr(3)), &out), 0) << out;
    for (size_t s = 0; s < first_rerun; ++s) {
      EXPECT_NE(out.find("stage " + kStageDirs[s].first + ": cached"), std::string::npos)
          << kStageDirs[s].first << " not cached\n"
          << out;
    }
    EXPECT_NE(out.find("stage " + kStageDirs[first_rerun].first + ": running"), std::string::npos)
        << out;
    ExpectSameOutputs(DeterministicOutputs(ref_), DeterministicOutputs(ws));
  }
  // The stages before `stage` as a --only list ("" for the first).
  static std::string StagesBefore(size_t stage) {
    std::string only;
    for (size_t s = 0; s < stage; ++s) only += (s ? "," : "") + kStageDirs[s].first;
    return only;
  }
  static std::vector<std::string> DirsBefore(size_t stage) {
    std::vector<std::string> dirs;
    for (size_t s = 0; s < stage; ++s) dirs.push_back(kStageDirs[s].second);
    return dirs;
  }

  static test::TempDir* dir_;
  static std::string scene_, config_, ref_;
};
test::TempDir* FaultDisk::dir_ = nullptr;
std::string FaultDisk::scene_, FaultDisk::config_, FaultDisk::ref_;

// For each stage: the stages before it run on a tmpfs, which is then shrunk to what they use
// plus half of what the stage writes. The whole run fails in that stage with one error naming
// the file and the reason, the earlier stages' files and stamps are as they were, no file under a
// final name is half-written and no temporary is left; after the tmpfs is made bigger, the next
// run takes the earlier stages as cached and ends with the uninterrupted run's outputs.
TEST_F(FaultDisk, AFullDiskFailsTheStageThatDoesNotFitAndTheNextRunResumes) {
  for (size_t stage = 0; stage < kStageDirs.size(); ++stage) {
    const auto& [name, folder] = kStageDirs[stage];
    SCOPED_TRACE("full in stage " + name);
    TmpfsMount disk(dir_->File("disk-" + name));
    const std::string problem = disk.Mount("size=64m");
    if (!problem.empty()) GTEST_SKIP() << problem;
    const std::string ws = disk.dir() + "/ws";
    std::string out;
    if (stage > 0) {
      ASSERT_EQ(test::RunCommand(Mvrecon(Args(ws) + " --only " + StagesBefore(stage)), &out), 0)
          << out;
    }
    const std::map<std::string, std::string> before = FilesOf(ws, DirsBefore(stage));
    uint64_t stage_bytes = 0;
    for (const auto& e : fs::recursive_directory_iterator(ref_ + "/" + folder)) {
      if (e.is_regular_file()) stage_bytes += e.file_size();
    }
    ASSERT_GT(stage_bytes, 64u * 1024) << name << " writes too little to fill a disk with";
    disk.Remount(0, "size=" + std::to_string((disk.UsedBytes() + stage_bytes / 2) / 1024) + "k");

    EXPECT_EQ(test::RunCommand(Mvrecon(Args(ws)), &out), 1) << out;
    // One line for the stage, naming the file and the reason (a later stage that does not need
    // it, the hull after stereo, may find the disk full too: a line of its own).
    const std::vector<std::string> errors = ErrorLines(out);
    ASSERT_GE(errors.size(), 1u) << out;
    EXPECT_EQ(errors[0].find("[error] stage " + name + " failed: "), 0u) << errors[0];
    EXPECT_NE(errors[0].find(" " + ws + "/" + folder + "/"), std::string::npos) << errors[0];
    for (const std::string& e : errors) {
      EXPECT_EQ(e.find("[error] stage "), 0u) << "not a stage's error: " << e;
      EXPECT_NE(e.find(std::strerror(ENOSPC)), std::string::npos) << e;
      EXPECT_EQ(e.find(".tmp-"), std::string::npos) << "names a temporary: " << e;
    }
    EXPECT_LE(errors.size(), stage == 3 ? 2u : 1u) << out;
    EXPECT_TRUE(FilesOf(ws, DirsBefore(stage)) == before) << "an earlier stage's files changed";
    for (const std::string& b : HalfWrittenFiles(ws)) ADD_FAILURE() << "half-written: " << b;
    for (const std::string& t : Temporaries(ws)) ADD_FAILURE() << "temporary left: " << t;
    EXPECT_FALSE(fs::exists(ws + "/" + folder + "/stamp.json") &&
                 ReadText(ws + "/" + folder + "/stamp.json").find("\"key\"") != std::string::npos)
        << name << " is stamped finished";

    disk.Remount(0, "size=64m");
    ExpectResumes(ws, stage);
  }
}

// A workspace on a file system made read-only after its first stages, and a stage's folder that
// is read-only (a bind mount): one error naming the path, nothing changed, and once writable
// again the next run resumes.
TEST_F(FaultDisk, AReadOnlyWorkspaceOrStageFolderFailsNamingItAndTheNextRunResumes) {
  std::string out;
  {
    SCOPED_TRACE("a read-only workspace");
    TmpfsMount disk(dir_->File("ro"));
    const std::string problem = disk.Mount("size=64m");
    if (!problem.empty()) GTEST_SKIP() << problem;
    const std::string ws = disk.dir() + "/ws";
    ASSERT_EQ(test::RunCommand(Mvrecon(Args(ws) + " --only " + StagesBefore(2)), &out), 0) << out;
    const std::map<std::string, std::string> before = FilesOf(ws, {"."});
    disk.Remount(MS_RDONLY, "");
    EXPECT_EQ(test::RunCommand(Mvrecon(Args(ws)), &out), 1) << out;
    const std::vector<std::string> errors = ErrorLines(out);
    ASSERT_EQ(errors.size(), 1u) << out;
    EXPECT_NE(errors[0].find(ws + "/"), std::string::npos) << errors[0];
    EXPECT_NE(errors[0].find(std::strerror(EROFS)), std::string::npos) << errors[0];
    disk.Remount(0, "");
    EXPECT_TRUE(FilesOf(ws, {"."}) == before) << "the workspace changed";
    ExpectResumes(ws, 2);
  }
  {
    SCOPED_TRACE("a read-only stage folder");
    const std::string ws = dir_->File("ro-stage");
    ASSERT_EQ(test::RunCommand(Mvrecon(Args(ws) + " --only " + StagesBefore(3)), &out), 0) << out;
    const std::map<std::string, std::string> before = FilesOf(ws, DirsBefore(3));
    ReadOnlyBind stereo(ws + "/stereo");
    if (!stereo.problem().empty()) GTEST_SKIP() << stereo.problem();
    EXPECT_EQ(test::RunCommand(Mvrecon(Args(ws)), &out), 1) << out;
    const std::vector<std::string> errors = ErrorLines(out);
    ASSERT_EQ(errors.size(), 1u) << out;
    EXPECT_NE(errors[0].find("stage stereo failed: " + ws + "/stereo/"), std::string::npos)
        << errors[0];
    EXPECT_NE(errors[0].find(std::strerror(EROFS)), std::string::npos) << errors[0];
    EXPECT_TRUE(FilesOf(ws, DirsBefore(3)) == before) << "an earlier stage's files changed";
    stereo.Release();
    // The hull does not need stereo and ran; the rerun does the stereo stage only.
    ExpectResumes(ws, 3);
  }
}

}  // namespace
}  // namespace mvr
