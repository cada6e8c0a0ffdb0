#include "mvr/io/feature_file.h"

#include <gtest/gtest.h>

#include <cstring>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

FeatureSet MakeFeatures(int n) {
  FeatureSet f;
  f.detector = "sift";
  f.image_width = 640;
  f.image_height = 480;
  f.descriptors.resize(n, 128);
  for (int i = 0; i < n; ++i) {
    f.keypoints.push_back({0.5f + i, 1.25f * i, 1.6f + i, 0.1f * i, 0.01f * i});
    for (int d = 0; d < 128; ++d) f.descriptors(i, d) = static_cast<uint8_t>((i * 131 + d) % 256);
  }
  return f;
}

TEST(FeatureFile, RoundTrip) {
  test::TempDir dir;
  for (int n : {0, 1, 500}) {
    const FeatureSet f = MakeFeatures(n);
    WriteFeatureFile(dir.File("a.feat"), f);
    const FeatureSet b = ReadFeatureFile(dir.File("a.feat"));
    EXPECT_EQ(b.detector, "sift");
    EXPECT_EQ(b.image_width, 640);
    ASSERT_EQ(b.keypoints.size(), static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(b.keypoints[i].x, f.keypoints[i].x);
      EXPECT_EQ(b.keypoints[i].orientation, f.keypoints[i].orientation);
      EXPECT_EQ(b.keypoints[i].response, f.keypoints[i].response);
    }
    EXPECT_EQ(b.descriptors, f.descriptors);
  }
}

TEST(FeatureFile, CorruptionIsDetected) {
  test::TempDir dir;
  WriteFeatureFile(dir.File("a.feat"), MakeFeatures(20));
  std::string bytes = ReadFileToString(dir.File("a.feat"));
  auto expect_error = [&](const std::string& content, const std::string& field) {
    WriteStringAtomic(dir.File("b.feat"), content);
    try {
      ReadFeatureFile(dir.File("b.feat"));
      ADD_FAILURE() << field;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("b.feat"), std::string::npos) << e.what();
    }
  };
  expect_error(bytes.substr(0, bytes.size() - 30), "num_keypoints");  // truncated
  std::string flipped = bytes;
  flipped[200] ^= 0x40;
  expect_error(flipped, "checksum");
  std::string magic = bytes;
  magic[0] = 'X';
  expect_error(magic, "magic");
  std::string version = bytes;
  version[8] = 9;
  expect_error(version, "version");
  expect_error("", "magic");
}

// Found by fuzzing (tests/fuzz/fuzz_feature_file.cpp): a file of no keypoints whose descriptor
// length is not 0 (the writer writes 0 then) copied 0 bytes to a null pointer (undefined; the
// sanitizer build reports it).
TEST(FeatureFile, NoKeypointsWithADescriptorLengthReadsAsEmpty) {
  test::TempDir dir;
  WriteFeatureFile(dir.File("a.feat"), MakeFeatures(0));
  std::string bytes = ReadFileToString(dir.File("a.feat"));
  const uint32_t dim = 128;
  std::memcpy(&bytes[16], &dim, 4);
  const uint64_t hash = Hasher().Add(bytes.data(), bytes.size() - 8).Digest();
  std::memcpy(&bytes[bytes.size() - 8], &hash, 8);
  const FeatureSet f = ParseFeatureFile(bytes, "a.feat");
  EXPECT_TRUE(f.keypoints.empty());
  EXPECT_EQ(f.descriptors.size(), 0);
  EXPECT_EQ(f.detector, "sift");
}

}  // namespace
}  // namespace mvr
