// `mvrecon match` and `mvrecon eval-matches` end to end on a synthetic workspace: exit codes,
// outputs, the COLMAP export, the debug picture, errors that name the problem.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mvr/io/atomic_file.h"
#include "mvr/io/bitmap_io.h"
#include "mvr/io/colmap_model.h"
#include "mvr/io/feature_file.h"
#include "mvr/io/match_file.h"
#include "mvr/matching/synthetic_features.h"
#include "mvr/synth/random_model.h"
#include "test_support.h"

namespace mvr {
namespace {

class MatchCli : public ::testing::Test {
 protected:
  void SetUp() override {
    RandomModelOptions ro;
    ro.num_images = 5;
    ro.num_points3D = 900;
    ro.camera_model = CameraModelId::kSimplePinhole;
    ro.random_seed = 5;
    model_ = SynthesizeRandomModel(ro);
    SyntheticFeatureOptions fo;
    fo.keypoint_noise_px = 0.3;
    fo.random_seed = 5;
    features_ = SynthesizeFeatures(model_, fo);
    ws_ = dir_.File("ws");
    dataset_ = dir_.File("dataset");
    for (size_t i = 0; i < features_.names.size(); ++i) {
      WriteFeatureFile(ws_ + "/features/" + features_.names[i] + ".feat", features_.features[i]);
      WriteBitmap(ws_ + "/images/" + features_.names[i], BitmapU8(640, 480, 3, 100));
    }
    WriteColmapText(dataset_ + "/gt", model_);
  }
  int Run(const std::string& args, std::string* out) {
    return test::RunCommand(test::MvreconBinary() + " " + args, out);
  }
  test::TempDir dir_;
  Reconstruction model_;
  SyntheticFeatures features_;
  std::string ws_, dataset_;
};

TEST_F(MatchCli, MatchWritesMatchesExportAndDebugPicture) {
  std::string out;
  const std::string cam =
      "--camera-model SIMPLE_PINHOLE --camera-params " + model_.GetCamera(1).ParamsToString();
  ASSERT_EQ(Run("match --workspace " + ws_ + " " + cam + " --export-colmap " + dir_.File("c.txt") +
                    " --debug-pair " + features_.names[0] + "," + features_.names[1] + " -q",
                &out),
            0)
      << out;
  const MatchSet m = ReadMatchFile(ws_ + "/matches/matches.bin");
  EXPECT_EQ(m.pairs.size(), 10u);
  EXPECT_TRUE(std::filesystem::exists(ws_ + "/matches/summary.json"));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("c.txt")));
  const std::string debug =
      ws_ + "/matches/debug/" + features_.names[0] + "--" + features_.names[1] + ".png";
  ASSERT_TRUE(std::filesystem::exists(debug));
  int w = 0, h = 0;
  ReadBitmapSize(debug, &w, &h);
  EXPECT_EQ(w, 1280);
  EXPECT_EQ(h, 480);

  // Scored against the ground truth (tracks only: no depth maps, so the epipolar measure).
  ASSERT_EQ(
      Run("eval-matches " + dataset_ + " " + ws_ + " --json-out " + dir_.File("e.json"), &out), 0)
      << out;
  EXPECT_NE(out.find("precision (sym. epipolar < 2px)"), std::string::npos) << out;
  const std::string json = ReadFileToString(dir_.File("e.json"));
  EXPECT_NE(json.find("\"precision_epipolar\""), std::string::npos);
}

TEST_F(MatchCli, SequentialRetrievalAndPairFile) {
  std::string out;
  ASSERT_EQ(
      Run("match --workspace " + ws_ + " --pairs sequential --window 1 --loop-retrieval=false -q",
          &out),
      0)
      << out;
  EXPECT_EQ(ReadMatchFile(ws_ + "/matches/matches.bin").pairs.size(), 4u);
  ASSERT_EQ(Run("match --workspace " + ws_ + " --pairs retrieval --num-neighbors 2 -q", &out), 0)
      << out;
  const size_t n = ReadMatchFile(ws_ + "/matches/matches.bin").pairs.size();
  EXPECT_GE(n, 5u);
  EXPECT_LE(n, 10u);
  {
    std::ofstream f(dir_.File("pairs.txt"));
    f << features_.names[0] << " " << features_.names[3] << "\n";
  }
  ASSERT_EQ(Run("match --workspace " + ws_ + " --pairs " + dir_.File("pairs.txt") + " -q", &out), 0)
      << out;
  EXPECT_EQ(ReadMatchFile(ws_ + "/matches/matches.bin").pairs.size(), 1u);
}

TEST_F(MatchCli, ErrorsNameTheProblem) {
  std::string out;
  {
    std::ofstream f(dir_.File("bad.txt"));
    f << features_.names[0] << " nope.png\n";
  }
  EXPECT_EQ(Run("match --workspace " + ws_ + " --pairs " + dir_.File("bad.txt"), &out), 1);
  EXPECT_NE(out.find("bad.txt:1"), std::string::npos) << out;
  EXPECT_NE(out.find("nope.png"), std::string::npos) << out;
  EXPECT_EQ(Run("match --workspace " + ws_ + " --matcher nope", &out), 2) << out;
  EXPECT_EQ(Run("match --workspace " + ws_ + " --max-ratio 1.5", &out), 2) << out;
  EXPECT_NE(out.find("max_ratio"), std::string::npos) << out;
  EXPECT_EQ(Run("match --workspace " + ws_ + " --camera-model NOPE --camera-params 1,2,3", &out), 2)
      << out;
  EXPECT_EQ(Run("match --workspace " + dir_.File("empty"), &out), 1) << out;
  EXPECT_NE(out.find("fewer than 2 images"), std::string::npos) << out;
  // A corrupt feature file names the file.
  std::ofstream(ws_ + "/features/" + features_.names[2] + ".feat") << "garbage";
  EXPECT_EQ(Run("match --workspace " + ws_, &out), 1);
  EXPECT_NE(out.find(features_.names[2]), std::string::npos) << out;
}

}  // namespace
}  // namespace mvr
