// The stereo and eval-stereo subcommands end to end.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mvr/core/cpu.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/pfm.h"
#include "mvr/stereo/synthetic_pair.h"
#include "test_support.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string Mvrecon(const std::string& args) {
  return test::MvreconBinary() + " " + args;
}

SyntheticStereoPair Scene(int w, int h) {
  SyntheticStereoOptions o = ClutteredStereoScene(w, h, 32, 5);
  return MakeSyntheticStereoPair(o);
}

// --isa caps the kernels: each path runs (stereo.json names it) and gives the same disparities.
TEST(StereoCli, EveryKernelPathGivesTheSameDisparities) {
  test::TempDir dir;
  const SyntheticStereoPair p = Scene(160, 96);
  WriteBitmap(dir.File("l.png"), p.left);
  WriteBitmap(dir.File("r.png"), p.right);
  std::vector<std::string> pfms;
  for (const std::string isa : {"avx512", "avx2", "scalar"}) {
    const std::string o = dir.File("out-" + isa);
    std::string out;
    ASSERT_EQ(test::RunCommand(
                  Mvrecon("-q --isa " + isa + " stereo --left " + dir.File("l.png") + " --right " +
                          dir.File("r.png") + " --out " + o + " --num-disparities 48 --threads 2"),
                  &out),
              0)
        << out;
    const nlohmann::json j = nlohmann::json::parse(ReadFileToString(o + "/stereo.json"));
    Isa cap = Isa::kScalar;
    ASSERT_TRUE(IsaFromName(isa, &cap));
    // The path taken: the cap, or what the CPU runs where that is narrower (the SGM kernels' own
    // AVX-512 build also needs VPOPCNTDQ).
    const std::string want =
        static_cast<int>(cap) <= static_cast<int>(CpuIsa()) ? isa : IsaName(CpuIsa());
    const std::string simd = j.at("sgm").at("simd");
    if (want == "avx512" && !CpuHasAvx512Popcnt()) {
      EXPECT_EQ(simd, "avx2");
    } else {
      EXPECT_EQ(simd, want);
    }
    pfms.push_back(ReadFileToString(o + "/disparity.pfm"));
  }
  EXPECT_GT(pfms[0].size(), 160u * 96u * 4u);
  EXPECT_EQ(pfms[0], pfms[1]) << "avx2 differs from the widest path";
  EXPECT_EQ(pfms[0], pfms[2]) << "scalar differs from the widest path";
  std::string out;
  EXPECT_NE(test::RunCommand(Mvrecon("--isa sse2 stereo --left " + dir.File("l.png") + " --right " +
                                     dir.File("r.png") + " --out " + dir.File("bad") + " 2>&1"),
                             &out),
            0);
  EXPECT_NE(out.find("--isa"), std::string::npos) << out;
}

TEST(StereoCli, PairModeWritesTheOutputs) {
  test::TempDir dir;
  const SyntheticStereoPair p = Scene(128, 96);
  WriteBitmap(dir.File("l.png"), p.left);
  WriteBitmap(dir.File("r.png"), p.right);
  std::string out;
  for (const std::string method : {"sgm", "opencv-sgbm", "opencv-bm"}) {
    const std::string o = dir.File("out-" + method);
    ASSERT_EQ(test::RunCommand(Mvrecon("-q stereo --left " + dir.File("l.png") + " --right " +
                                       dir.File("r.png") + " --out " + o +
                                       " --num-disparities 32 --threads 2 --num-paths 8 --method " +
                                       method + " --focal 100 --baseline 0.1"),
                               &out),
              0)
        << out;
    const nlohmann::json j = nlohmann::json::parse(ReadFileToString(o + "/stereo.json"));
    EXPECT_EQ(j["method"], method);
    EXPECT_TRUE(j["success"].get<bool>()) << "stereo.json written before the result was final";
    EXPECT_EQ(j["max_disparity"], 32);
    EXPECT_GE(j["compute_ms"].get<double>(), 0.0);
    EXPECT_EQ(ReadPfm(o + "/disparity.pfm").width, 128);
    EXPECT_TRUE(fs::exists(o + "/depth.pfm"));
    EXPECT_TRUE(fs::exists(o + "/points.ply"));
    EXPECT_TRUE(fs::exists(o + "/disparity.png"));
  }
  // Without calibration: disparity only.
  ASSERT_EQ(test::RunCommand(
                Mvrecon("-q stereo --left " + dir.File("l.png") + " --right " + dir.File("r.png") +
                        " --out " + dir.File("nocal") + " --num-disparities 32"),
                &out),
            0)
      << out;
  EXPECT_TRUE(fs::exists(dir.File("nocal/disparity.pfm")));
  EXPECT_FALSE(fs::exists(dir.File("nocal/depth.pfm")));
}

TEST(StereoCli, ErrorsNameTheFilesOrOptions) {
  test::TempDir dir;
  WriteBitmap(dir.File("a.png"), Scene(64, 48).left);
  WriteBitmap(dir.File("b.png"), Scene(60, 48).right);
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("stereo --left " + dir.File("a.png") + " --right " +
                                     dir.File("b.png") + " --out " + dir.File("o")),
                             &out),
            1);
  EXPECT_NE(out.find("a.png"), std::string::npos) << out;
  EXPECT_NE(out.find("b.png"), std::string::npos) << out;
  EXPECT_EQ(
      test::RunCommand(Mvrecon("stereo --left " + dir.File("a.png") + " --right " +
                               dir.File("a.png") + " --out " + dir.File("o") + " --num-paths 5"),
                       &out),
      2);
  EXPECT_NE(out.find("num_paths"), std::string::npos) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon("stereo --left " + dir.File("a.png")), &out), 2) << out;
}

TEST(StereoCli, EvalStereoComparesTheMethods) {
  test::TempDir dir;
  const SyntheticStereoPair p = Scene(160, 120);
  fs::create_directories(dir.File("images"));
  fs::create_directories(dir.File("gt/disparity"));
  WriteBitmap(dir.File("images/0000.png"), p.left);
  WriteBitmap(dir.File("images/0001.png"), p.right);
  WritePfm(dir.File("gt/disparity/0000.pfm"), p.disparity);
  std::ofstream(dir.File("stereo_pairs.txt")) << "0000.png 0001.png 0.1\n";
  std::string out;
  ASSERT_EQ(test::RunCommand(Mvrecon("-q eval-stereo " + dir.path() +
                                     " --max-disparity 32 --threads 1 --repetitions 1 --json-out " +
                                     dir.File("e.json") + " --methods sgm,opencv-sgbm,opencv-bm"),
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("opencv-sgbm"), std::string::npos) << out;
  EXPECT_NE(out.find("bad2%"), std::string::npos) << out;
  const nlohmann::json j = nlohmann::json::parse(ReadFileToString(dir.File("e.json")));
  ASSERT_EQ(j["pairs"].size(), 1u);
  const auto& results = j["pairs"][0]["results"];
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0]["label"], "sgm");
  // On this textured scene the census SGM must beat block matching clearly.
  EXPECT_LT(results[0]["bad2"].get<double>(), results[2]["bad2"].get<double>());
  EXPECT_LT(results[0]["bad2"].get<double>(), 0.05);
}

}  // namespace
}  // namespace mvr
