#include "mvr/io/colmap_model.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "model_fixture.h"
#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"
#include "test_support.h"

namespace mvr {
namespace {

void ExpectIdentical(const Reconstruction& a, const Reconstruction& b, bool only_registered) {
  ASSERT_EQ(a.NumCameras(), b.NumCameras());
  for (const auto& [id, ca] : a.Cameras()) {
    const Camera& cb = b.GetCamera(id);
    EXPECT_EQ(ca.model_id, cb.model_id);
    EXPECT_EQ(ca.width, cb.width);
    EXPECT_EQ(ca.height, cb.height);
    EXPECT_EQ(ca.params, cb.params);  // bit-exact
  }
  for (const auto& [id, ia] : a.Images()) {
    if (only_registered && !ia.registered) {
      EXPECT_FALSE(b.HasImage(id));
      continue;
    }
    const Image& ib = b.GetImage(id);
    EXPECT_EQ(ia.name, ib.name);
    EXPECT_EQ(ia.camera_id, ib.camera_id);
    EXPECT_EQ(ia.cam_from_world.rotation.coeffs(), ib.cam_from_world.rotation.coeffs());
    EXPECT_EQ(ia.cam_from_world.translation, ib.cam_from_world.translation);
    ASSERT_EQ(ia.points2D.size(), ib.points2D.size());
    for (size_t k = 0; k < ia.points2D.size(); ++k) {
      EXPECT_EQ(ia.points2D[k].xy, ib.points2D[k].xy);
      EXPECT_EQ(ia.points2D[k].point3D_id, ib.points2D[k].point3D_id);
    }
  }
  ASSERT_EQ(a.NumPoints3D(), b.NumPoints3D());
  for (const auto& [id, pa] : a.Points3D()) {
    const Point3D& pb = b.GetPoint3D(id);
    EXPECT_EQ(pa.xyz, pb.xyz);
    EXPECT_EQ(pa.color, pb.color);
    EXPECT_EQ(pa.error, pb.error);
    ASSERT_EQ(pa.track.size(), pb.track.size());
    for (size_t k = 0; k < pa.track.size(); ++k) EXPECT_EQ(pa.track[k], pb.track[k]);
  }
}

TEST(ColmapText, RoundTripIsExact) {
  test::TempDir dir;
  Reconstruction rec = test::MakeTestModel();
  rec.UpdatePointErrors();
  WriteColmapText(dir.path(), rec);
  const Reconstruction back = ReadColmapText(dir.path());
  EXPECT_NO_THROW(back.Validate());
  ExpectIdentical(rec, back, true);
  // Writing what was read gives the same bytes.
  test::TempDir dir2;
  WriteColmapText(dir2.path(), back);
  for (const char* f : {"cameras.txt", "images.txt", "points3D.txt"}) {
    EXPECT_EQ(ReadFileToString(dir.File(f)), ReadFileToString(dir2.File(f))) << f;
  }
}

TEST(ColmapText, PosesOnlyReadsCamerasAndPosesExactly) {
  test::TempDir dir;
  const Reconstruction rec = test::MakeTestModel();
  WriteColmapText(dir.path(), rec);
  const Reconstruction poses = ReadColmapTextPoses(dir.path());
  EXPECT_EQ(poses.NumPoints3D(), 0u);
  ASSERT_EQ(poses.NumImages(), rec.NumRegImages());
  for (const image_t id : rec.RegImageIds()) {
    const Image& a = rec.GetImage(id);
    const Image& b = poses.GetImage(id);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.camera_id, b.camera_id);
    EXPECT_TRUE(b.points2D.empty());
    EXPECT_EQ(a.cam_from_world.translation, b.cam_from_world.translation);
    EXPECT_EQ(a.cam_from_world.rotation.coeffs(), b.cam_from_world.rotation.coeffs());
    EXPECT_EQ(poses.GetCamera(b.camera_id).params, rec.GetCamera(a.camera_id).params);
  }
}

TEST(ColmapBinary, RoundTripIsExact) {
  test::TempDir dir;
  const Reconstruction rec = test::MakeTestModel();
  WriteColmapBinary(dir.path(), rec);
  const Reconstruction back = ReadColmapBinary(dir.path());
  ExpectIdentical(rec, back, true);
  EXPECT_TRUE(IsColmapModelDir(dir.path()));
  ExpectIdentical(rec, ReadColmapModel(dir.path()), true);
}

TEST(ColmapText, UnregisteredImagesAreNotWritten) {
  test::TempDir dir;
  Reconstruction rec = test::MakeTestModel();
  rec.DeRegisterImage(3);
  WriteColmapText(dir.path(), rec);
  const Reconstruction back = ReadColmapText(dir.path());
  EXPECT_EQ(back.NumImages(), rec.NumRegImages());
  EXPECT_FALSE(back.HasImage(3));
  EXPECT_NO_THROW(back.Validate());
}

TEST(ColmapText, ReadsWhatColmap38Writes) {
  // Verbatim layout of COLMAP 3.8's text writer, including an image without 2-D points and
  // Windows line ends.
  test::TempDir dir;
  WriteStringAtomic(dir.File("cameras.txt"),
                    "# Camera list with one line of data per camera:\r\n"
                    "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\r\n"
                    "# Number of cameras: 1\r\n"
                    "1 SIMPLE_RADIAL 640 480 525.5 320 240 -0.0123\r\n");
  WriteStringAtomic(dir.File("images.txt"),
                    "# Image list with two lines of data per image:\n"
                    "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
                    "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
                    "# Number of images: 2, mean observations per image: 1\n"
                    "1 1 0 0 0 0 0 0 1 a.png\n"
                    "10.5 20.25 7 30 40 -1\n"
                    "2 0.99999999999999989 0 0.0001 0 1 0 0 1 sub/b.png\n"
                    "\n");
  WriteStringAtomic(dir.File("points3D.txt"),
                    "# 3D point list with one line of data per point:\n"
                    "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
                    "# Number of points: 1, mean track length: 1\n"
                    "7 0.1 0.2 3 255 128 0 0.5 1 0\n");
  const Reconstruction rec = ReadColmapText(dir.path());
  EXPECT_EQ(rec.NumImages(), 2u);
  EXPECT_EQ(rec.GetImage(2).name, "sub/b.png");
  EXPECT_TRUE(rec.GetImage(2).points2D.empty());
  EXPECT_EQ(rec.GetImage(1).points2D[0].point3D_id, 7u);
  EXPECT_FALSE(rec.GetImage(1).points2D[1].HasPoint3D());
  EXPECT_EQ(rec.GetPoint3D(7).color, Color(255, 128, 0));
  EXPECT_DOUBLE_EQ(rec.GetCamera(1).params[3], -0.0123);
}

// Each malformed file must give an InputError naming the file, the line and the field.
struct BadCase {
  const char* name;
  const char* file;  // which file gets the bad content
  const char* content;
  const char* expect;  // substring of the message, e.g. "cameras.txt:2: MODEL"
};

class ColmapTextMalformed : public ::testing::TestWithParam<BadCase> {};

TEST_P(ColmapTextMalformed, ErrorNamesFileLineAndField) {
  const BadCase& c = GetParam();
  test::TempDir dir;
  const std::map<std::string, std::string> good = {
      {"cameras.txt", "1 PINHOLE 640 480 500 500 320 240\n"},
      {"images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1 2 1\n2 1 0 0 0 1 0 0 1 b.png\n3 4 1\n"},
      {"points3D.txt", "1 0 0 1 0 0 0 0 1 0 2 0\n"}};
  for (const auto& [f, text] : good) {
    WriteStringAtomic(dir.File(f), f == c.file ? std::string(c.content) : text);
  }
  try {
    ReadColmapText(dir.path());
    FAIL() << "no error for " << c.name;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos)
        << c.name << ": message was: " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ColmapTextMalformed,
    ::testing::Values(BadCase{"unknown_model", "cameras.txt", "# c\n1 FISHEYE_X 640 480 1 2 3\n",
                              "cameras.txt:2: MODEL: unsupported camera model 'FISHEYE_X'"},
                      BadCase{"param_count", "cameras.txt", "1 PINHOLE 640 480 500 320 240\n",
                              "cameras.txt:1: PARAMS: PINHOLE takes 4 parameters"},
                      BadCase{"bad_number", "cameras.txt", "1 PINHOLE 640 480 500 5x0 320 240\n",
                              "cameras.txt:1: PARAMS[1]: expected a number, got '5x0'"},
                      BadCase{"bad_width", "cameras.txt", "1 PINHOLE -640 480 500 500 320 240\n",
                              "cameras.txt:1: WIDTH, HEIGHT"},
                      BadCase{
                          "duplicate_camera", "cameras.txt",
                          "1 PINHOLE 640 480 500 500 320 240\n1 PINHOLE 640 480 500 500 320 240\n",
                          "cameras.txt:2: CAMERA_ID: duplicate"},
                      BadCase{"short_image_line", "images.txt", "1 1 0 0 0 0 0 1 a.png\n\n",
                              "images.txt:1: IMAGE_ID"},
                      BadCase{"unknown_camera", "images.txt", "1 1 0 0 0 0 0 0 9 a.png\n\n",
                              "images.txt:1: CAMERA_ID: camera 9 is not in cameras.txt"},
                      BadCase{"bad_quaternion", "images.txt", "1 0 0 0 0 0 0 0 1 a.png\n\n",
                              "images.txt:1: QW, QX, QY, QZ: not a rotation"},
                      BadCase{"points_not_triplets", "images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1 2\n",
                              "images.txt:2: POINTS2D[]"},
                      BadCase{"bad_point_id", "images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1 2 x\n",
                              "images.txt:2: POINTS2D[0].POINT3D_ID"},
                      BadCase{"dangling_point_ref", "images.txt",
                              "1 1 0 0 0 0 0 0 1 a.png\n1 2 5\n2 1 0 0 0 1 0 0 1 b.png\n3 4 1\n",
                              "points3D.txt:1: TRACK[0]"},
                      BadCase{"track_image_missing", "points3D.txt", "1 0 0 1 0 0 0 0 1 0 9 0\n",
                              "points3D.txt:1: TRACK[1].IMAGE_ID: image 9"},
                      BadCase{"track_index_out_of_range", "points3D.txt",
                              "1 0 0 1 0 0 0 0 1 0 2 5\n", "points3D.txt:1: TRACK[1].POINT2D_IDX"},
                      BadCase{"bad_color", "points3D.txt", "1 0 0 1 300 0 0 0 1 0 2 0\n",
                              "points3D.txt:1: R: colour"},
                      BadCase{"odd_track", "points3D.txt", "1 0 0 1 0 0 0 0 1 0 2\n",
                              "points3D.txt:1: POINT3D_ID"},
                      BadCase{"nan_param", "cameras.txt", "1 PINHOLE 640 480 500 nan 320 240\n",
                              "cameras.txt:1: PARAMS[1]: expected a finite number, got 'nan'"},
                      BadCase{"nan_quaternion", "images.txt",
                              "1 1 0 0 0 0 0 0 1 a.png\n1 2 1\n2 1 0 nan 0 1 0 0 1 b.png\n3 4 1\n",
                              "images.txt:3: QY: expected a finite number, got 'nan'"},
                      BadCase{"inf_translation", "images.txt",
                              "1 1 0 0 0 0 0 0 1 a.png\n1 2 1\n2 1 0 0 0 1 inf 0 1 b.png\n3 4 1\n",
                              "images.txt:3: TY: expected a finite number, got 'inf'"},
                      BadCase{"nan_point", "points3D.txt", "1 0 -nan 1 0 0 0 0 1 0 2 0\n",
                              "points3D.txt:1: Y: expected a finite number, got '-nan'"},
                      BadCase{"repeated_track_element", "points3D.txt",
                              "# a point\n1 0 0 1 0 0 0 0 1 0 2 0 1 0\n",
                              "points3D.txt:2: TRACK[]: image a.png 2-D point 0 is listed twice "
                              "in the track of point 1"},
                      BadCase{"missing_point", "points3D.txt", "# nothing\n",
                              "images.txt: POINTS2D[0].POINT3D_ID"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(ColmapText, MissingFolderOrFile) {
  test::TempDir dir;
  EXPECT_THROW(ReadColmapModel(dir.File("nope")), InputError);
  try {
    ReadColmapText(dir.path());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cameras.txt"), std::string::npos);
  }
}

TEST(ColmapBinary, TruncatedFileNamesFieldAndOffset) {
  test::TempDir dir;
  WriteColmapBinary(dir.path(), test::MakeTestModel());
  const std::string images = ReadFileToString(dir.File("images.bin"));
  WriteStringAtomic(dir.File("images.bin"), images.substr(0, images.size() / 2));
  try {
    ReadColmapBinary(dir.path());
    FAIL();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("images.bin"), std::string::npos) << msg;
    EXPECT_NE(msg.find("byte offset"), std::string::npos) << msg;
  }
  // A corrupt count is caught before allocating.
  std::string cams = ReadFileToString(dir.File("cameras.bin"));
  cams[7] = '\x7f';
  WriteStringAtomic(dir.File("cameras.bin"), cams);
  EXPECT_THROW(ReadColmapBinary(dir.path()), InputError);
}

// Overwrites the double at `offset` of a file with NaN or inf.
void PoisonDouble(const std::string& path, size_t offset, double value) {
  std::string bytes = ReadFileToString(path);
  ASSERT_LE(offset + 8, bytes.size());
  std::memcpy(&bytes[offset], &value, 8);
  WriteStringAtomic(path, bytes);
}

TEST(ColmapBinary, NonFiniteNumbersNameTheElementAndOffset) {
  const Reconstruction model = test::MakeTestModel();
  image_t first_image = kInvalidImageId;  // the first one written: registered
  for (const auto& [id, image] : model.Images()) {
    if (image.registered && first_image == kInvalidImageId) first_image = id;
  }
  const point3D_t first_point = model.Points3D().begin()->first;
  const camera_t first_camera = model.Cameras().begin()->first;
  struct Case {
    const char* file;
    size_t offset;
    std::string expect;
  };
  // Layouts: cameras.bin: count(8) id(4) model(4) w(8) h(8) params; images.bin: count(8) id(4)
  // qvec(32) tvec(24); points3D.bin: count(8) id(8) xyz(24).
  const std::vector<Case> cases = {
      {"cameras.bin", 32, "camera " + std::to_string(first_camera) + " params[0]: not a finite"},
      {"images.bin", 12 + 8, "image " + std::to_string(first_image) + " qvec[1]: not a finite"},
      {"images.bin", 12 + 32 + 16,
       "image " + std::to_string(first_image) +
           " tvec[2]: not a finite number (inf) (at byte "
           "offset 60)"},
      {"points3D.bin", 16 + 8,
       "point " + std::to_string(first_point) + " xyz[1]: not a finite number"},
  };
  for (const Case& c : cases) {
    test::TempDir dir;
    WriteColmapBinary(dir.path(), model);
    PoisonDouble(dir.File(c.file), c.offset,
                 c.expect.find("(inf)") != std::string::npos
                     ? std::numeric_limits<double>::infinity()
                     : std::numeric_limits<double>::quiet_NaN());
    try {
      ReadColmapBinary(dir.path());
      ADD_FAILURE() << "no error for a non-finite number in " << c.file;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(c.file), std::string::npos) << msg;
      EXPECT_NE(msg.find(c.expect), std::string::npos) << msg;
    }
  }
}

// points3D.bin: count(8) id(8) xyz(24) rgb(3) error(8) track_length(8), then (image_id(4),
// point2D_idx(4)) per element. The second element of the first point made a copy of the first.
TEST(ColmapBinary, ARepeatedTrackElementNamesThePoint) {
  const Reconstruction model = test::MakeTestModel();
  const auto& [first_point, point] = *model.Points3D().begin();
  ASSERT_GE(point.track.size(), 2u);
  test::TempDir dir;
  WriteColmapBinary(dir.path(), model);
  ASSERT_NO_THROW(ReadColmapBinary(dir.path()));
  std::string bytes = ReadFileToString(dir.File("points3D.bin"));
  constexpr size_t kTrack = 8 + 8 + 24 + 3 + 8 + 8;
  bytes.replace(kTrack + 8, 8, bytes.substr(kTrack, 8));
  WriteStringAtomic(dir.File("points3D.bin"), bytes);
  const TrackElement& el = point.track[0];
  try {
    ReadColmapBinary(dir.path());
    FAIL() << "a repeated track element was accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("points3D.bin"), std::string::npos) << msg;
    EXPECT_NE(msg.find("track element (" + std::to_string(el.image_id) + ", " +
                       std::to_string(el.point2D_idx) + ") is listed twice in the track of point " +
                       std::to_string(first_point)),
              std::string::npos)
        << msg;
  }
}

}  // namespace
}  // namespace mvr
