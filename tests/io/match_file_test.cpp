#include "mvr/io/match_file.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

MatchSet MakeMatches() {
  MatchSet m;
  m.image_names = {"a.png", "sub/b.png", "c.jpg"};
  for (image_t i = 1; i <= 3; ++i) {
    for (image_t j = i + 1; j <= 3; ++j) {
      ImagePairMatches p;
      p.image_id1 = i;
      p.image_id2 = j;
      for (uint32_t k = 0; k < 10 * i + j; ++k) p.raw_matches.push_back({k, 2 * k + 1});
      p.geometry.config = TwoViewConfig::kCalibrated;
      p.geometry.num_raw_matches = static_cast<int>(p.raw_matches.size());
      p.geometry.F = Eigen::Matrix3d::Random();
      p.geometry.E = Eigen::Matrix3d::Random();
      p.geometry.H = Eigen::Matrix3d::Random();
      p.geometry.cam2_from_cam1 =
          Rigid3d(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(1, 2, 3));
      p.geometry.tri_angle_deg = 3.25;
      p.geometry.inlier_matches.assign(p.raw_matches.begin(), p.raw_matches.begin() + 5);
      m.pairs.push_back(p);
    }
  }
  return m;
}

TEST(MatchFile, RoundTrip) {
  test::TempDir dir;
  const MatchSet m = MakeMatches();
  WriteMatchFile(dir.File("m.bin"), m);
  const MatchSet b = ReadMatchFile(dir.File("m.bin"));
  EXPECT_EQ(b.image_names, m.image_names);
  ASSERT_EQ(b.pairs.size(), m.pairs.size());
  for (size_t i = 0; i < m.pairs.size(); ++i) {
    const ImagePairMatches &x = m.pairs[i], &y = b.pairs[i];
    EXPECT_EQ(x.image_id1, y.image_id1);
    EXPECT_EQ(x.image_id2, y.image_id2);
    EXPECT_EQ(x.raw_matches, y.raw_matches);
    EXPECT_EQ(x.geometry.config, y.geometry.config);
    EXPECT_EQ(x.geometry.F, y.geometry.F);
    EXPECT_EQ(x.geometry.E, y.geometry.E);
    EXPECT_EQ(x.geometry.H, y.geometry.H);
    EXPECT_EQ(x.geometry.cam2_from_cam1.rotation.coeffs(),
              y.geometry.cam2_from_cam1.rotation.coeffs());
    EXPECT_EQ(x.geometry.cam2_from_cam1.translation, y.geometry.cam2_from_cam1.translation);
    EXPECT_EQ(x.geometry.tri_angle_deg, y.geometry.tri_angle_deg);
    EXPECT_EQ(x.geometry.inlier_matches, y.geometry.inlier_matches);
  }
  EXPECT_EQ(b.ImageName(2), "sub/b.png");
}

TEST(MatchFile, CorruptAndTruncatedFilesAreDetected) {
  test::TempDir dir;
  WriteMatchFile(dir.File("m.bin"), MakeMatches());
  const std::string bytes = ReadFileToString(dir.File("m.bin"));
  std::string flipped = bytes;
  flipped[40] ^= 1;
  WriteStringAtomic(dir.File("x.bin"), flipped);
  EXPECT_THROW(ReadMatchFile(dir.File("x.bin")), InputError);
  WriteStringAtomic(dir.File("x.bin"), bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(ReadMatchFile(dir.File("x.bin")), InputError);
  WriteStringAtomic(dir.File("x.bin"), "MVRFEAT");
  EXPECT_THROW(ReadMatchFile(dir.File("x.bin")), InputError);
}

}  // namespace
}  // namespace mvr

namespace mvr {
namespace {

TEST(MatchFile, ColmapMatchListHasOnePairBlockPerPair) {
  test::TempDir dir;
  MatchSet m = MakeMatches();
  m.pairs[1].geometry.inlier_matches.clear();  // (a.png, c.jpg) not verified
  EXPECT_EQ(WriteColmapMatchList(dir.File("verified.txt"), m, true), 2u);
  const std::string text = ReadFileToString(dir.File("verified.txt"));
  std::string expected = "a.png sub/b.png\n";
  for (uint32_t k = 0; k < 5; ++k)
    expected += std::to_string(k) + " " + std::to_string(2 * k + 1) + "\n";
  expected += "\nsub/b.png c.jpg\n";
  for (uint32_t k = 0; k < 5; ++k)
    expected += std::to_string(k) + " " + std::to_string(2 * k + 1) + "\n";
  EXPECT_EQ(text, expected);
  EXPECT_EQ(WriteColmapMatchList(dir.File("raw.txt"), m, false), 3u);
  const std::string raw = ReadFileToString(dir.File("raw.txt"));
  EXPECT_EQ(std::count(raw.begin(), raw.end(), '\n'), (12 + 13 + 23) + 3 + 2);
}

}  // namespace
}  // namespace mvr
