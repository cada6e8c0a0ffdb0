// mvrecon reconstruct under mpirun: the features (by image) and matching (by blocks of pairs)
// stages spread over three ranks give the same feature and match files, byte for byte, as one
// rank, and a model within the accuracy tolerance; a rank killed mid-stage, the same command
// again, the same files.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "mvr/dist/communicator.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"
#include "test_support.h"

namespace mvr {
namespace {

namespace fs = std::filesystem;

// mpirun's environment for a run as root (CI runs as root on this machine) and oversubscribed
// ranks (three on two cores).
std::string Mpirun(int ranks) {
  return "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
         "OMPI_MCA_rmaps_base_oversubscribe=1 "
         "mpirun --oversubscribe -np " +
         std::to_string(ranks) + " ";
}

bool HaveMpirun() {
  std::string out;
  return test::RunCommand("command -v mpirun >/dev/null 2>&1", &out) == 0;
}

#define MVR_SKIP_WITHOUT_MPI()                                               \
  do {                                                                       \
    if (!BuiltWithMpi()) GTEST_SKIP() << "built without MPI (MVR_WITH_MPI)"; \
    if (!HaveMpirun()) GTEST_SKIP() << "no mpirun in PATH (openmpi-bin)";    \
  } while (0)

// The smoke scene rendered once into dir/scene (with its ground truth): a folder input.
std::string RenderSmoke(const test::TempDir& dir) {
  const std::string scene = dir.File("scene");
  std::string out;
  EXPECT_EQ(test::RunCommand(test::MvreconBinary() + " -q render " + test::SourceDir() +
                                 "/datasets-synthetic/smoke.json --out " + scene + " 2>&1",
                             &out),
            0)
      << out;
  return scene;
}

std::string Reconstruct(const std::string& scene, const std::string& ws, const std::string& more) {
  return test::MvreconBinary() + " reconstruct " + scene + " --out " + ws + " --threads 1 " + more;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

size_t CountFeatureFiles(const std::string& ws) {
  size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(ws + "/features")) {
    n += e.path().extension() == ".feat";
  }
  return n;
}

// The feature files and the match file of a workspace, with their bytes.
std::map<std::string, std::string> FeaturesAndMatches(const std::string& ws) {
  std::map<std::string, std::string> files;
  for (const char* sub : {"features", "matches"}) {
    if (!fs::exists(ws + "/" + sub)) continue;
    for (const auto& e : fs::recursive_directory_iterator(ws + "/" + sub)) {
      if (e.path().extension() == ".feat" || e.path().filename() == "matches.bin") {
        files[fs::relative(e.path(), ws).string()] = ReadText(e.path().string());
      }
    }
  }
  return files;
}

void ExpectSameFiles(const std::map<std::string, std::string>& expected,
                     const std::map<std::string, std::string>& got) {
  ASSERT_EQ(expected.size(), got.size());
  for (const auto& [rel, bytes] : expected) {
    ASSERT_TRUE(got.count(rel)) << rel << " missing";
    EXPECT_TRUE(got.at(rel) == bytes) << rel << " differs";
  }
}

// The sparse stage's errors against the truth, from report.json.
nlohmann::json SparseErrors(const std::string& ws) {
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(ws + "/report.json"));
  for (const nlohmann::json& s : report.at("stages")) {
    if (s.value("name", "") == "sparse") return s.value("errors", nlohmann::json::object());
  }
  return nlohmann::json::object();
}

TEST(Mpi, ThreeRanksGiveTheFeaturesAndMatchesOfOneAndAModelWithinTolerance) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  const std::string one = dir.File("one"), three = dir.File("three");
  std::string out;
  ASSERT_EQ(
      test::RunCommand(Mpirun(1) + Reconstruct(scene, one, "--skip stereo,hull") + " 2>&1", &out),
      0)
      << out;
  ASSERT_EQ(
      test::RunCommand(Mpirun(3) + Reconstruct(scene, three, "--skip stereo,hull") + " 2>&1", &out),
      0)
      << out;
  // Only rank 0 prints the run's table.
  size_t tables = 0;
  for (size_t at = out.find("total "); at != std::string::npos; at = out.find("total ", at + 1)) {
    ++tables;
  }
  EXPECT_EQ(tables, 1u) << out;
  const std::map<std::string, std::string> expected = FeaturesAndMatches(one);
  EXPECT_EQ(expected.size(), 17u);  // 16 feature files and the match file
  ExpectSameFiles(expected, FeaturesAndMatches(three));
  // The blocks of pairs are gone once the match file is written.
  EXPECT_FALSE(fs::exists(three + "/matches/parts"));
  for (const std::string& ws : {one, three}) {
    const nlohmann::json e = SparseErrors(ws);
    ASSERT_TRUE(e.contains("rotation_error_deg_median")) << ws << ": " << e.dump();
    EXPECT_EQ(e.at("registered_share").get<double>(), 1.0) << ws;
    EXPECT_LT(e.at("rotation_error_deg_median").get<double>(), 0.5) << ws;
  }
  // A second run of the same command finds every stage up to date.
  ASSERT_EQ(
      test::RunCommand(Mpirun(3) + Reconstruct(scene, three, "--skip stereo,hull") + " 2>&1", &out),
      0)
      << out;
  EXPECT_NE(out.find("stage matching: cached"), std::string::npos) << out;
  EXPECT_NE(out.find("stage sparse: cached"), std::string::npos) << out;
}

// The poses of a workspace's model 0, by image name.
std::map<std::string, Rigid3d> ModelPoses(const std::string& ws) {
  std::map<std::string, Rigid3d> poses;
  const Reconstruction model = ReadColmapText(ws + "/sparse/0");
  for (const auto& [id, image] : model.Images()) {
    if (image.registered) poses[image.name] = image.cam_from_world;
  }
  return poses;
}

// The flags of a partitioned mapping of the smoke scene: three clusters of 12-13 of the 16
// views. One of them comes out of its mapper wrong (83 deg: the global mapper on an arc of the
// ring); the merge starts from the model the others confirm and refuses it (merging from the
// largest model gave a model 64 deg off).
std::string PartitionFlags(const test::TempDir& dir) {
  const std::string config = dir.File("partition.json");
  WriteStringAtomic(config,
                    R"({"sparse": {"partition": "on", "partition_max_cluster_views": 6,
                                   "partition_overlap_views": 4}})");
  return "--skip stereo,hull --config " + config;
}

// Model 0 of both workspaces registers the same images at the same poses (to 1e-9).
void ExpectSamePoses(const std::string& expected_ws, const std::string& ws) {
  const std::map<std::string, Rigid3d> expected = ModelPoses(expected_ws), got = ModelPoses(ws);
  ASSERT_EQ(got.size(), expected.size());
  for (const auto& [name, pose] : expected) {
    ASSERT_TRUE(got.count(name)) << name;
    EXPECT_LT(got.at(name).rotation.angularDistance(pose.rotation), 1e-9) << name;
    EXPECT_LT((got.at(name).translation - pose.translation).norm(), 1e-9) << name;
  }
}

// A partitioned mapping on three ranks: cluster c mapped on rank c mod 3, the cluster models
// passed through the workspace, merged on rank 0 into the model one rank makes (the same
// clusters, mapped by the same code with the same seeds), and the cluster files gone after.
TEST(Mpi, PartitionedMappingWithClustersOnTheirOwnRanksGivesTheModelOfOneRank) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  const std::string one = dir.File("one"), three = dir.File("three");
  std::string out;
  const std::string flags = PartitionFlags(dir);
  ASSERT_EQ(test::RunCommand(Mpirun(1) + Reconstruct(scene, one, flags) + " 2>&1", &out), 0) << out;
  // The same features and matches, the sparse stage again on three ranks.
  fs::copy(one, three, fs::copy_options::recursive);
  ASSERT_EQ(test::RunCommand(
                Mpirun(3) + Reconstruct(scene, three, flags + " --from sparse") + " 2>&1", &out),
            0)
      << out;
  EXPECT_NE(out.find("rank 1: partitioned mapper: cluster 2 of"), std::string::npos) << out;
  EXPECT_NE(out.find("rank 2: partitioned mapper: cluster 3 of"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(three + "/sparse/clusters"));
  const nlohmann::json summary =
      nlohmann::json::parse(ReadFileToString(three + "/sparse/summary.json"));
  ASSERT_TRUE(summary.contains("partition")) << summary.dump();
  EXPECT_EQ(summary.at("partition").at("clusters").size(), 3u) << summary.dump();
  EXPECT_EQ(ModelPoses(one).size(), 16u);
  ExpectSamePoses(one, three);
  for (const std::string& ws : {one, three}) {
    const nlohmann::json e = SparseErrors(ws);
    ASSERT_TRUE(e.contains("rotation_error_deg_median")) << ws << ": " << e.dump();
    EXPECT_EQ(e.at("registered_share").get<double>(), 1.0) << ws;
    EXPECT_LT(e.at("rotation_error_deg_median").get<double>(), 0.5) << ws;
  }
}

// The pairs are selected once, on rank 0, and sent to the others: by retrieval (with the loop
// expansion's rounds after it) the match file of three ranks is the one of one rank; a pair list
// that names an unknown image is read by rank 0 alone, whose error (file, line, field) ends the
// stage on every rank instead of leaving the others waiting.
TEST(Mpi, PairsSelectedOnRankZeroGiveTheMatchesOfOneRankAndItsErrorStopsEveryRank) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  const std::string config = dir.File("retrieval.json");
  WriteStringAtomic(config, R"({"matching": {"pairs": "retrieval"}})");
  const std::string flags = "--only features,matching --config " + config;
  const std::string one = dir.File("one"), three = dir.File("three");
  std::string out;
  ASSERT_EQ(test::RunCommand(Mpirun(1) + Reconstruct(scene, one, flags) + " 2>&1", &out), 0) << out;
  ASSERT_EQ(test::RunCommand(Mpirun(3) + Reconstruct(scene, three, flags) + " 2>&1", &out), 0)
      << out;
  ExpectSameFiles(FeaturesAndMatches(one), FeaturesAndMatches(three));
  nlohmann::json selections[2];
  for (int k = 0; k < 2; ++k) {
    selections[k] =
        nlohmann::json::parse(ReadFileToString((k == 0 ? one : three) + "/matches/summary.json"))
            .at("pair_selection");
  }
  EXPECT_EQ(selections[0].at("mode"), "retrieval");
  EXPECT_GT(selections[0].at("num_retrieval").get<int>(), 0);
  for (const char* field : {"num_pairs", "num_retrieval", "num_loop_candidates", "num_expanded"}) {
    EXPECT_EQ(selections[0].at(field), selections[1].at(field)) << field;
  }

  const std::string pairs = dir.File("pairs.txt");
  WriteStringAtomic(pairs, "0001.png 0002.png\nnot-an-image.png 0003.png\n");
  WriteStringAtomic(config, R"({"matching": {"pairs": ")" + pairs + R"("}})");
  const int rc = test::RunCommand(
      "timeout 120 " + Mpirun(3) + Reconstruct(scene, dir.File("bad"), flags) + " 2>&1", &out);
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(rc, 124) << "a rank was left waiting\n" << out;
  EXPECT_NE(out.find("stage matching failed: " + pairs + ":2: NAME1: unknown image"),
            std::string::npos)
      << out;
}

// An image that cannot be read, on rank 2 (images r, r + 3, ... are rank r's): that rank says so,
// the run goes on, and rank 0's report lists it as a one-process run does.
TEST(Mpi, AnImageARankCannotReadIsReportedAndTheOthersGoOn) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  WriteStringAtomic(scene + "/images/0005.png", "not a png");
  const std::string ws = dir.File("ws");
  std::string out;
  ASSERT_EQ(test::RunCommand(Mpirun(3) + Reconstruct(scene, ws, "--only features") + " 2>&1", &out),
            0)
      << out;
  EXPECT_NE(out.find("rank 2: features: skipping image 0005.png"), std::string::npos) << out;
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(ws + "/report.json"));
  const nlohmann::json& features = report.at("stages").at(1);
  ASSERT_EQ(features.at("name"), "features");
  EXPECT_EQ(features.at("counts").at("images"), 15);
  EXPECT_EQ(features.at("counts").at("failed_images"), 1);
  ASSERT_EQ(features.at("warnings").size(), 1u);
  EXPECT_EQ(features.at("warnings").at(0).get<std::string>().rfind("0005.png: ", 0), 0u);
  EXPECT_EQ(CountFeatureFiles(ws), 15u);
}

// The pids of the processes mpirun started (its children).
std::vector<pid_t> Children(pid_t parent) {
  std::vector<pid_t> pids;
  std::istringstream in(ReadText("/proc/" + std::to_string(parent) + "/task/" +
                                 std::to_string(parent) + "/children"));
  for (pid_t p; in >> p;) pids.push_back(p);
  return pids;
}

// Starts `command` (through sh), waits until `ready` says so (at most 60 s), kills one of
// mpirun's ranks with SIGKILL and waits for mpirun. Returns whether a rank was killed.
bool KillARankWhen(const std::string& command, const std::function<bool()>& ready) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    execl("/bin/sh", "sh", "-c", ("exec " + command + " >/dev/null 2>&1").c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  bool killed = false;
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < std::chrono::seconds(60)) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return false;  // finished first
    if (ready()) {
      const std::vector<pid_t> ranks = Children(pid);
      if (ranks.size() >= 2) {
        killed = ::kill(ranks[1], SIGKILL) == 0;
        break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return killed;
}

size_t CountFiles(const std::string& dir, const std::string& extension) {
  size_t n = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == extension) ++n;
  }
  return n;
}

TEST(Mpi, ARankKilledMidStageThenTheSameCommandGivesTheSameFiles) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  const std::string ref = dir.File("ref");
  std::string out;
  const std::string only = "--only features,matching";
  ASSERT_EQ(test::RunCommand(Mpirun(1) + Reconstruct(scene, ref, only) + " 2>&1", &out), 0) << out;
  const std::map<std::string, std::string> expected = FeaturesAndMatches(ref);
  ASSERT_EQ(expected.size(), 17u);

  // Killed in the features stage (some images done), then in the matching stage (some blocks of
  // pairs written); each time the same command again.
  const std::string ws = dir.File("ws");
  const std::string command = Mpirun(3) + Reconstruct(scene, ws, only);
  ASSERT_TRUE(KillARankWhen(command, [&] { return CountFiles(ws + "/features", ".feat") >= 4; }));
  ASSERT_LT(CountFiles(ws + "/features", ".feat"), 16u) << "the features stage had finished";
  ASSERT_EQ(test::RunCommand(command + " 2>&1", &out), 0) << out;
  EXPECT_NE(out.find("features: keeping the feature files of"), std::string::npos) << out;
  ExpectSameFiles(expected, FeaturesAndMatches(ws));

  const std::string ws2 = dir.File("ws2");
  const std::string command2 = Mpirun(3) + Reconstruct(scene, ws2, only);
  ASSERT_TRUE(
      KillARankWhen(command2, [&] { return CountFiles(ws2 + "/matches/parts", ".part") >= 3; }));
  ASSERT_FALSE(fs::exists(ws2 + "/matches/matches.bin")) << "the matching stage had finished";
  ASSERT_EQ(test::RunCommand(command2 + " 2>&1", &out), 0) << out;
  EXPECT_NE(out.find("matching: kept"), std::string::npos) << out;
  ExpectSameFiles(expected, FeaturesAndMatches(ws2));
}

// A rank killed while the clusters of a partitioned mapping are mapped: the same command again
// keeps the cluster models that were written and gives the model of one rank.
TEST(Mpi, ARankKilledWhileMappingClustersThenTheSameCommandKeepsTheFinishedClusters) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  const std::string one = dir.File("one"), ws = dir.File("ws");
  std::string out;
  const std::string flags = PartitionFlags(dir);
  ASSERT_EQ(test::RunCommand(Mpirun(1) + Reconstruct(scene, one, flags) + " 2>&1", &out), 0) << out;
  fs::copy(one, ws, fs::copy_options::recursive);
  const std::string command = Mpirun(3) + Reconstruct(scene, ws, flags + " --from sparse");
  auto a_cluster_written = [&] {
    std::error_code ec;
    for (fs::directory_iterator it(ws + "/sparse/clusters", ec), end; !ec && it != end;
         it.increment(ec)) {
      if (fs::exists(it->path() / "cluster.json")) return true;
    }
    return false;
  };
  ASSERT_TRUE(KillARankWhen(command, a_cluster_written));
  ASSERT_TRUE(fs::exists(ws + "/sparse/clusters")) << "the sparse stage had finished";
  ASSERT_EQ(test::RunCommand(command + " 2>&1", &out), 0) << out;
  EXPECT_NE(out.find("cluster models from an unfinished run"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(ws + "/sparse/clusters"));
  ExpectSamePoses(one, ws);
}

// The stereo stage of the smoke scene, pairs of its SfM model, slowed down so that a rank can be
// killed in it (a fixed range of 256 disparities and 8 paths: about 0.3 s a pair).
std::string StereoFlags(const test::TempDir& dir) {
  const std::string config = dir.File("stereo.json");
  WriteStringAtomic(config, R"({"stereo": {"pairs": "model", "range_from_scene": false,
                                          "min_disparity": -64, "num_disparities": 256,
                                          "num_paths": 8}})");
  return "--skip hull --config " + config;
}

// The files of the stereo stage that do not hold timings: each pair's depth and disparity maps
// and the fused cloud, with their bytes.
std::map<std::string, std::string> StereoFiles(const std::string& ws) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(ws + "/stereo")) {
    const std::string name = e.path().filename().string();
    if (name == "depth.pfm" || name == "disparity.pfm" || name == "fused.ply") {
      files[fs::relative(e.path(), ws).string()] = ReadText(e.path().string());
    }
  }
  return files;
}

// One rank's workspace up to the sparse model, and its stereo outputs as the reference.
std::string StereoReference(const test::TempDir& dir, const std::string& scene,
                            std::map<std::string, std::string>* expected) {
  const std::string one = dir.File("one");
  std::string out;
  EXPECT_EQ(test::RunCommand(Mpirun(1) + Reconstruct(scene, one, StereoFlags(dir)) + " 2>&1", &out),
            0)
      << out;
  *expected = StereoFiles(one);
  return one;
}

// Stereo by pair: pair j matched on rank j mod 3, rank 0 fusing every rank's depth maps into the
// cloud one rank makes, byte for byte.
TEST(Mpi, StereoPairsOnThreeRanksGiveTheDepthMapsAndCloudOfOne) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  std::map<std::string, std::string> expected;
  const std::string one = StereoReference(dir, scene, &expected);
  ASSERT_GE(expected.size(), 2u * 4 + 1) << "at least 4 pairs and the fused cloud";
  const std::string ws = dir.File("three");
  fs::copy(one, ws, fs::copy_options::recursive);
  fs::remove_all(ws + "/stereo");
  std::string out;
  ASSERT_EQ(
      test::RunCommand(
          Mpirun(3) + Reconstruct(scene, ws, StereoFlags(dir) + " --from stereo") + " 2>&1", &out),
      0)
      << out;
  EXPECT_NE(out.find("on 3 ranks"), std::string::npos) << out;
  ExpectSameFiles(expected, StereoFiles(ws));
  const nlohmann::json a = nlohmann::json::parse(ReadFileToString(one + "/stereo/stereo.json"));
  const nlohmann::json b = nlohmann::json::parse(ReadFileToString(ws + "/stereo/stereo.json"));
  ASSERT_EQ(a.at("pairs").size(), b.at("pairs").size());
  for (size_t i = 0; i < a.at("pairs").size(); ++i) {
    EXPECT_EQ(a["pairs"][i].at("name"), b["pairs"][i].at("name"));
    EXPECT_EQ(a["pairs"][i].at("valid_fraction"), b["pairs"][i].at("valid_fraction"));
  }
  EXPECT_EQ(a.at("fused").at("output_points"), b.at("fused").at("output_points"));
}

// A rank killed in the stereo stage: the same command again keeps the pairs that were finished
// and gives the files of one rank.
TEST(Mpi, ARankKilledInStereoThenTheSameCommandKeepsTheFinishedPairs) {
  MVR_SKIP_WITHOUT_MPI();
  test::TempDir dir;
  const std::string scene = RenderSmoke(dir);
  std::map<std::string, std::string> expected;
  const std::string one = StereoReference(dir, scene, &expected);
  const std::string ws = dir.File("ws");
  fs::copy(one, ws, fs::copy_options::recursive);
  fs::remove_all(ws + "/stereo");
  const std::string command =
      Mpirun(3) + Reconstruct(scene, ws, StereoFlags(dir) + " --from stereo");
  ASSERT_TRUE(KillARankWhen(command, [&] { return CountFiles(ws + "/stereo", ".pfm") >= 4; }));
  ASSERT_FALSE(fs::exists(ws + "/stereo/fused.ply")) << "the stereo stage had finished";
  std::string out;
  ASSERT_EQ(test::RunCommand(command + " 2>&1", &out), 0) << out;
  EXPECT_NE(out.find("stereo: kept"), std::string::npos) << out;
  ExpectSameFiles(expected, StereoFiles(ws));
}

}  // namespace
}  // namespace mvr
