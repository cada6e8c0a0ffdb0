#include <gtest/gtest.h>

#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/pipeline/stage_options.h"
#include "mvr/synth/random_model.h"
#include "test_support.h"

namespace mvr {
namespace {

std::string Mvrecon(const std::string& args) {
  return test::MvreconBinary() + " " + args;
}

TEST(Cli, HelpAndUsageErrors) {
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("--help"), &out), 0);
  EXPECT_NE(out.find("compare-models"), std::string::npos) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon("compare-models --help"), &out), 0);
  EXPECT_NE(out.find("GT_DIR"), std::string::npos) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon(""), &out), 2) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon("no-such-command"), &out), 2) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon("compare-models onlyone"), &out), 2) << out;
}

// A bare INPUT that is a folder here and also a built-in scene's name: the folder is used, and
// the run says so.
TEST(Cli, AFolderNamedLikeABuiltInSceneIsUsedWithAWarning) {
  test::TempDir dir;
  for (const char* name : {"a.png", "b.png"}) {
    WriteBitmap(dir.File("smoke/") + name, BitmapU8(64, 48, 1, 128));
  }
  std::string out;
  ASSERT_EQ(test::RunCommand("cd " + dir.path() + " && " +
                                 Mvrecon("plan smoke --out " + dir.File("ws") + " 2>&1"),
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("smoke: taking the folder " + dir.File("smoke") + ", not the built-in scene"),
            std::string::npos)
      << out;
  // A folder without a scene of its name: no warning.
  ASSERT_EQ(test::RunCommand("cd " + dir.path() + " && mv smoke mine && " +
                                 Mvrecon("plan mine --out " + dir.File("ws2") + " 2>&1"),
                             &out),
            0)
      << out;
  EXPECT_EQ(out.find("not the built-in scene"), std::string::npos) << out;
}

// One declaration per stage option gives the reference, the config key and the per-stage tool's
// flag, with the stage's default.
TEST(Cli, StageOptionsAreDeclaredOnceWithOneSpelling) {
  EXPECT_EQ(FlagName("max_features"), "--max-features");
  std::string reference;
  ASSERT_EQ(test::RunCommand(Mvrecon("help-config"), &reference), 0) << reference;
  const std::pair<const char*, const char*> kTools[] = {{"features", "features"},
                                                        {"match", "matching"},
                                                        {"map", "sparse"},
                                                        {"stereo", "stereo"},
                                                        {"hull", "hull"}};
  for (const auto& [tool, stage] : kTools) {
    std::string help;
    ASSERT_EQ(test::RunCommand(Mvrecon(std::string(tool) + " --help"), &help), 0) << help;
    const std::vector<OptionInfo> options = DescribeStageOptions(stage);
    ASSERT_FALSE(options.empty()) << stage;
    for (const OptionInfo& o : options) {
      // The flag itself, not a longer one that starts with it.
      const std::string flag = FlagName(o.key);
      bool listed = false;
      for (size_t at = help.find(flag); at != std::string::npos; at = help.find(flag, at + 1)) {
        const char next = at + flag.size() < help.size() ? help[at + flag.size()] : ' ';
        listed |= next == ' ' || next == '=';
      }
      EXPECT_TRUE(listed) << tool << " lacks " << FlagName(o.key) << "\n" << help;
      EXPECT_NE(reference.find("  " + o.key + " "), std::string::npos) << o.key;
    }
  }
  // The stages' defaults, where the library's differ (the pipeline's are what users get).
  auto default_of = [](const std::string& stage, const std::string& key) {
    for (const OptionInfo& o : DescribeStageOptions(stage)) {
      if (o.key == key) return o.default_value;
    }
    return std::string("(none)");
  };
  EXPECT_EQ(default_of("features", "root_sift"), "true");
  EXPECT_EQ(default_of("stereo", "max_pairs"), "8");
  EXPECT_EQ(default_of("matching", "guided_prescreen_features"), "1024");
  EXPECT_EQ(default_of("sparse", "local_ba"), "\"new_image\"");
}

TEST(Cli, IllTypedOrUnknownStageFlagsAreUsageErrorsNamingTheFlag) {
  test::TempDir dir;
  std::string out;
  const std::string features = "features --images " + dir.path() + " --out " + dir.File("ws");
  EXPECT_EQ(test::RunCommand(Mvrecon(features + " --max-features many"), &out), 2) << out;
  EXPECT_NE(out.find("--max-features"), std::string::npos) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon(features + " --detector surf"), &out), 2) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon(features + " --root-sift=maybe"), &out), 2) << out;
  EXPECT_EQ(test::RunCommand(Mvrecon(features + " --max-feature 10"), &out), 2) << out;
  // A config file's ill-typed value names the file and the field.
  const std::string config = dir.File("c.json");
  WriteStringAtomic(config, R"({"features": {"root_sift": "yes"}})");
  EXPECT_EQ(test::RunCommand(Mvrecon(features + " --config " + config), &out), 2) << out;
  EXPECT_NE(out.find("features.root_sift"), std::string::npos) << out;
  EXPECT_NE(out.find(config), std::string::npos) << out;
  // So are a config file that does not parse (named with the place of the error) and one that
  // does not exist: usage errors with the same exit code, for the per-stage tools and reconstruct.
  WriteStringAtomic(config, "{\"features\": {\"max_features\": 1\n");
  for (const std::string& cmd : {features, "plan smoke --out " + dir.File("ws2")}) {
    EXPECT_EQ(test::RunCommand(Mvrecon(cmd + " --config " + config), &out), 2) << out;
    EXPECT_NE(out.find(config + ": option config: malformed JSON"), std::string::npos) << out;
    EXPECT_NE(out.find("line 2"), std::string::npos) << out;
    EXPECT_EQ(test::RunCommand(Mvrecon(cmd + " --config " + dir.File("none.json")), &out), 2)
        << out;
    EXPECT_NE(out.find(dir.File("none.json")), std::string::npos) << out;
  }
}

// Known intrinsics from a dataset's manifest are checked as those of --camera-params are: a
// parameter list too short for the model fails the stage, naming the manifest and the field.
TEST(Cli, KnownIntrinsicsOfTheManifestAreChecked) {
  test::TempDir dir;
  const std::string data = dir.File("data");
  for (const char* name : {"a.png", "b.png"}) {
    BitmapU8 image(64, 48, 1, 0);
    for (int y = 0; y < 48; ++y) {
      for (int x = 0; x < 64; ++x) image(x, y, 0) = static_cast<uint8_t>((x * 37 + y * 91) % 251);
    }
    WriteBitmap(data + "/images/" + name, image);
  }
  WriteStringAtomic(data + "/manifest.json", R"({"known_intrinsics": true,
      "camera_model": "SIMPLE_RADIAL", "camera_params": [100, 32]})");
  std::string out;
  EXPECT_EQ(test::RunCommand(Mvrecon("reconstruct " + data + " --out " + dir.File("ws") +
                                     " --skip stereo,hull --threads 1 2>&1"),
                             &out),
            1)
      << out;
  EXPECT_NE(out.find("manifest.json"), std::string::npos) << out;
  EXPECT_NE(out.find("camera_params"), std::string::npos) << out;
  // The same on the command line is a usage error, before any stage runs.
  EXPECT_EQ(test::RunCommand(Mvrecon("reconstruct " + data + " --out " + dir.File("ws2") +
                                     " --camera-model SIMPLE_RADIAL --camera-params 100,32"),
                             &out),
            2)
      << out;
  EXPECT_NE(out.find("camera_params"), std::string::npos) << out;
}

TEST(Cli, FailureExitsOneWithTheFileNamed) {
  test::TempDir dir;
  std::string out;
  EXPECT_EQ(
      test::RunCommand(Mvrecon("compare-models " + dir.File("a") + " " + dir.File("b")), &out), 1);
  EXPECT_NE(out.find("error:"), std::string::npos) << out;
  EXPECT_NE(out.find(dir.File("a")), std::string::npos) << out;
}

TEST(Cli, CompareModelsZeroForSameAndNoiseForPerturbed) {
  test::TempDir dir;
  RandomModelOptions o;
  o.num_images = 20;
  o.num_points3D = 50;
  WriteColmapText(dir.File("gt"), SynthesizeRandomModel(o));
  std::string out;
  ASSERT_EQ(
      test::RunCommand(
          Mvrecon("-q compare-models --summary " + dir.File("gt") + " " + dir.File("gt")), &out),
      0)
      << out;
  EXPECT_NE(out.find("median 0.0000"), std::string::npos) << out;
  ASSERT_EQ(
      test::RunCommand(Mvrecon("-q model-transform " + dir.File("gt") + " " + dir.File("moved") +
                               " --scale 3 --rotation 10 20 30 --translation 1 2 3"
                               " --rotation-noise-deg 0.1 --seed 5"),
                       &out),
      0)
      << out;
  ASSERT_EQ(
      test::RunCommand(
          Mvrecon("-q compare-models --json " + dir.File("gt") + " " + dir.File("moved")), &out),
      0)
      << out;
  const size_t pos = out.find("\"rotation_error_deg\"");
  ASSERT_NE(pos, std::string::npos) << out;
  const size_t med = out.find("\"median\":", pos);
  ASSERT_NE(med, std::string::npos);
  EXPECT_NEAR(std::stod(out.substr(med + 9)), 0.1, 1e-6) << out;
}

}  // namespace
}  // namespace mvr
