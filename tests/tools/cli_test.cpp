#include <gtest/gtest.h>

#include "mvr/io/colmap_model.h"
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
