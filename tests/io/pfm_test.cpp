#include "mvr/io/pfm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

TEST(Pfm, RoundTripOneAndThreeChannels) {
  test::TempDir dir;
  for (int channels : {1, 3}) {
    BitmapF img(7, 5, channels);
    for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = 0.25f * i - 3.0f;
    img.data[3] = std::numeric_limits<float>::infinity();  // invalid depth marker
    WritePfm(dir.File("d.pfm"), img);
    const BitmapF back = ReadPfm(dir.File("d.pfm"));
    EXPECT_EQ(back.width, 7);
    EXPECT_EQ(back.height, 5);
    EXPECT_EQ(back.channels, channels);
    EXPECT_EQ(back.data, img.data);
  }
}

TEST(Pfm, FileStoresRowsBottomToTop) {
  // The first float after the header belongs to the bottom-left pixel (PFM convention), while in
  // memory row 0 is the top row.
  test::TempDir dir;
  BitmapF img(2, 2, 1);
  img(0, 0) = 1;  // top-left
  img(0, 1) = 2;  // bottom-left
  WritePfm(dir.File("d.pfm"), img);
  const std::string bytes = ReadFileToString(dir.File("d.pfm"));
  const std::string header = "Pf\n2 2\n-1\n";
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  float first;
  std::memcpy(&first, bytes.data() + header.size(), 4);
  EXPECT_EQ(first, 2.0f);
}

TEST(Pfm, ReadsBigEndian) {
  test::TempDir dir;
  std::string s = "Pf\n1 1\n1.0\n";
  float v = 42.5f;
  uint32_t u;
  std::memcpy(&u, &v, 4);
  u = __builtin_bswap32(u);
  s.append(reinterpret_cast<const char*>(&u), 4);
  WriteStringAtomic(dir.File("b.pfm"), s);
  EXPECT_EQ(ReadPfm(dir.File("b.pfm"))(0, 0), 42.5f);
}

TEST(Pfm, MalformedInput) {
  test::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"P6\n1 1\n-1\n", "magic"},
      {"Pf\n0 1\n-1\n", "width"},
      {"Pf\n2 x\n-1\n", "height"},
      {"Pf\n2 2\n0\n", "scale"},
      {"Pf\n2 2\n-1\nabc", "truncated"}};
  for (const auto& [content, field] : cases) {
    WriteStringAtomic(dir.File("x.pfm"), content);
    try {
      ReadPfm(dir.File("x.pfm"));
      ADD_FAILURE() << content;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("x.pfm"), std::string::npos) << e.what();
    }
  }
}

TEST(Pfm, ScaleWithoutASignIsRefused) {
  test::TempDir dir;
  for (const char* scale : {"nan", "inf", "-inf", "0"}) {
    WriteStringAtomic(dir.File("s.pfm"), std::string("Pf\n1 1\n") + scale + "\n" + "abcd");
    try {
      ReadPfm(dir.File("s.pfm"));
      ADD_FAILURE() << "scale " << scale << " was read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("s.pfm:3: scale: bad scale"), std::string::npos)
          << e.what();
    }
  }
}

TEST(Pfm, HeaderSizeBeyondTheFileIsRefusedBeforeAllocating) {
  test::TempDir dir;
  WriteStringAtomic(dir.File("big.pfm"), "Pf\n1048576 1048576\n-1\n" + std::string(64, '\0'));
  try {
    ReadPfm(dir.File("big.pfm"));
    ADD_FAILURE() << "a 1048576^2 header was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("big.pfm"), std::string::npos) << msg;
    EXPECT_NE(msg.find("1048576 x 1048576 x 1 floats"), std::string::npos) << msg;
    EXPECT_NE(msg.find("the file has 64 bytes"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace mvr
