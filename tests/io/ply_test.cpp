#include "mvr/io/ply.h"

#include <gtest/gtest.h>

#include <limits>

#include "mvr/core/error.h"
#include "mvr/core/random.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

PlyData MakeMesh(bool normals, bool colors) {
  PlyData d;
  Rng rng(5);
  for (int i = 0; i < 50; ++i) {
    d.vertices.emplace_back(rng.Uniform(-1, 1), rng.Uniform(-1e3, 1e3), rng.Uniform(-1e-3, 1e-3));
    if (normals) d.normals.push_back(Eigen::Vector3f::Random().normalized());
    if (colors)
      d.colors.emplace_back(rng.UniformInt(0, 255), rng.UniformInt(0, 255), rng.UniformInt(0, 255));
  }
  for (int i = 0; i + 2 < 50; i += 3) d.faces.emplace_back(i, i + 1, i + 2);
  return d;
}

void ExpectSame(const PlyData& a, const PlyData& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) EXPECT_EQ(a.vertices[i], b.vertices[i]);
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (size_t i = 0; i < a.normals.size(); ++i) EXPECT_EQ(a.normals[i], b.normals[i]);
  ASSERT_EQ(a.colors.size(), b.colors.size());
  for (size_t i = 0; i < a.colors.size(); ++i) EXPECT_EQ(a.colors[i], b.colors[i]);
  ASSERT_EQ(a.faces.size(), b.faces.size());
  for (size_t i = 0; i < a.faces.size(); ++i) EXPECT_EQ(a.faces[i], b.faces[i]);
}

TEST(Ply, RoundTripAsciiAndBinary) {
  test::TempDir dir;
  for (PlyFormat format : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    for (bool normals : {false, true}) {
      for (bool colors : {false, true}) {
        const PlyData d = MakeMesh(normals, colors);
        WritePly(dir.File("m.ply"), d, format);
        ExpectSame(d, ReadPly(dir.File("m.ply")));
      }
    }
  }
}

TEST(Ply, ReadsForeignLayouts) {
  // Doubles, extra properties, an unknown element, a quad (fan-triangulated), big-endian-free.
  test::TempDir dir;
  WriteStringAtomic(dir.File("a.ply"),
                    "ply\nformat ascii 1.0\ncomment from another tool\n"
                    "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
                    "property float confidence\nproperty uchar red\nproperty uchar green\n"
                    "property uchar blue\nelement face 1\nproperty list uchar uint vertex_index\n"
                    "element camera 1\nproperty float focal\nend_header\n"
                    "0 0 0 0.5 1 2 3\n1 0 0 0.5 4 5 6\n1 1 0 0.5 7 8 9\n0 1 0 0.5 10 11 12\n"
                    "4 0 1 2 3\n500\n");
  const PlyData d = ReadPly(dir.File("a.ply"));
  EXPECT_EQ(d.vertices.size(), 4u);
  ASSERT_EQ(d.faces.size(), 2u);
  EXPECT_EQ(d.faces[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_EQ(d.colors[3], (Eigen::Matrix<uint8_t, 3, 1>(10, 11, 12)));
}

TEST(Ply, ReadsBigEndian) {
  test::TempDir dir;
  std::string s =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  for (float v : {1.5f, -2.0f, 3.25f}) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    u = __builtin_bswap32(u);
    s.append(reinterpret_cast<const char*>(&u), 4);
  }
  WriteStringAtomic(dir.File("b.ply"), s);
  EXPECT_EQ(ReadPly(dir.File("b.ply")).vertices[0], Eigen::Vector3f(1.5f, -2.0f, 3.25f));
}

TEST(Ply, MalformedInputNamesTheProblem) {
  test::TempDir dir;
  struct Case {
    std::string content, expect;
  };
  const std::vector<Case> cases = {
      {"plx\n", "not a PLY file"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n",
       "need properties x, y and z"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty "
       "float z\nend_header\n1 2 3\n",
       "element vertex: count 2 needs at least"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n",
       ":4: property: unknown type 'half'"},
      {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty "
       "float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 "
       "0\n0 1 0\n3 0 1 7\n",
       "refers to missing vertex 7"},
      {"ply\nformat ascii 1.0\nelement vertex 1\n", "end of file before end_header"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty "
       "float z\nend_header\n1 2 zz\n",
       "expected a number, got 'zz'"},
  };
  for (const Case& c : cases) {
    WriteStringAtomic(dir.File("bad.ply"), c.content);
    try {
      ReadPly(dir.File("bad.ply"));
      ADD_FAILURE() << "no error for: " << c.content;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("bad.ply"), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expect), std::string::npos) << msg;
    }
  }
}

TEST(Ply, NonFiniteVertexNamesTheElement) {
  test::TempDir dir;
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty "
      "float z\nend_header\n";
  for (const char* bad : {"nan", "inf", "-inf"}) {
    WriteStringAtomic(dir.File("nan.ply"), header + "0 0 0\n1 " + bad + " 0\n0 1 0\n");
    try {
      ReadPly(dir.File("nan.ply"));
      ADD_FAILURE() << bad << " was read as a vertex";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("nan.ply"), std::string::npos) << msg;
      EXPECT_NE(msg.find("element vertex[1].y: not a finite number"), std::string::npos) << msg;
    }
  }
  // The same in a binary file.
  PlyData data;
  data.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, std::numeric_limits<float>::quiet_NaN()}};
  WritePly(dir.File("nan_bin.ply"), data, PlyFormat::kBinaryLittleEndian);
  try {
    ReadPly(dir.File("nan_bin.ply"));
    ADD_FAILURE() << "a binary NaN vertex was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("element vertex[2].z"), std::string::npos) << e.what();
  }
}

// Found with the PLY fuzz target (tests/fuzz/fuzz_ply.cpp; the first four while writing it):
// values that did not fit where they were converted (a face index beyond int, a list length of
// nan: undefined behaviour, reported by the sanitizer build), a double vertex beyond float's
// range (read as inf), an element without properties claiming 2^64 - 1 entries (a loop of as
// many empty reads), and, by the fuzzer, a second vertex element.
TEST(Ply, ValuesThatDoNotFitTheirTypeAreRefused) {
  test::TempDir dir;
  const std::string vertices =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty "
      "double z\n";
  const std::string faces = "element face 1\nproperty list float float vertex_indices\n";
  const std::string points = "end_header\n0 0 0\n1 0 0\n0 1 0\n";
  struct Case {
    std::string content, expect;
  };
  const std::vector<Case> cases = {
      {vertices + faces + points + "3 0 1 1e10\n", "vertex_indices: vertex index 10000000000"},
      {vertices + faces + points + "3 0 1 -1\n", "vertex_indices: vertex index -1"},
      {vertices + faces + points + "3 0 1 1.5\n", "vertex_indices: vertex index 1.5"},
      {vertices + faces + points + "nan 0 1 2\n",
       "element face[0].vertex_indices: bad list length"},
      {vertices + "end_header\n0 0 0\n1 1e300 0\n0 1 0\n",
       "element vertex[1].y: out of the float range"},
  };
  for (const Case& c : cases) {
    WriteStringAtomic(dir.File("bad.ply"), c.content);
    try {
      ReadPly(dir.File("bad.ply"));
      ADD_FAILURE() << "no error for: " << c.content;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("bad.ply"), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expect), std::string::npos) << msg;
    }
  }
  // Two vertex elements, the first with normals: the second's vertices were read with the normal
  // indices of the first (at index -1 of its values).
  WriteStringAtomic(dir.File("two.ply"),
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float "
                    "y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float "
                    "nz\nelement vertex 1\nproperty float x\nproperty float y\nproperty float "
                    "z\nend_header\n0 0 0 0 0 1\n1 1 1\n");
  try {
    ReadPly(dir.File("two.ply"));
    ADD_FAILURE() << "a second vertex element was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("two.ply:10: element: a second 'vertex' element"),
              std::string::npos)
        << e.what();
  }
  WriteStringAtomic(dir.File("empty_element.ply"),
                    vertices + "element nothing 18446744073709551615\n" + points);
  EXPECT_EQ(ReadPly(dir.File("empty_element.ply")).vertices.size(), 3u);
}

TEST(Ply, CountBeyondTheFileIsRefusedBeforeAllocating) {
  test::TempDir dir;
  // 2^24 vertices claimed (200 MB of floats), 36 bytes given.
  PlyData data;
  data.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  WritePly(dir.File("ok.ply"), data, PlyFormat::kBinaryLittleEndian);
  std::string bytes = ReadFileToString(dir.File("ok.ply"));
  const std::string from = "element vertex 3\n", to = "element vertex 16777216\n";
  bytes.replace(bytes.find(from), from.size(), to);
  WriteStringAtomic(dir.File("big.ply"), bytes);
  try {
    ReadPly(dir.File("big.ply"));
    ADD_FAILURE() << "a count beyond the file was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("big.ply"), std::string::npos) << msg;
    EXPECT_NE(msg.find("element vertex: count 16777216 needs at least 12 bytes each, more than "
                       "the 36 bytes after the header"),
              std::string::npos)
        << msg;
  }
}

}  // namespace
}  // namespace mvr
