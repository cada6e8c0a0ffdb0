// Interoperability with COLMAP 3.8 itself: models we write are read by `colmap model_converter`,
// and models COLMAP writes (binary and text) are read back by us, unchanged.
#include <gtest/gtest.h>

#include <filesystem>

#include "model_fixture.h"
#include "mvr/io/colmap_model.h"
#include "test_support.h"

namespace mvr {
namespace {

std::string Colmap(const std::string& args) {
  return "QT_QPA_PLATFORM=offscreen colmap " + args;
}

void ExpectSameModel(const Reconstruction& a, const Reconstruction& b, double quat_tol) {
  ASSERT_EQ(a.NumCameras(), b.NumCameras());
  for (const auto& [id, ca] : a.Cameras()) {
    EXPECT_EQ(ca.model_id, b.GetCamera(id).model_id);
    EXPECT_EQ(ca.params, b.GetCamera(id).params);
  }
  ASSERT_EQ(a.NumRegImages(), b.NumRegImages());
  for (image_t id : a.RegImageIds()) {
    const Image& ia = a.GetImage(id);
    const Image& ib = b.GetImage(id);
    EXPECT_EQ(ia.name, ib.name);
    EXPECT_LE((ia.cam_from_world.rotation.coeffs() - ib.cam_from_world.rotation.coeffs()).norm(),
              quat_tol);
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
    EXPECT_EQ(pa.track.size(), pb.track.size());
  }
}

TEST(ColmapInterop, ColmapReadsOurTextAndWeReadItsBinaryAndText) {
  std::string out;
  ASSERT_EQ(test::RunCommand(Colmap("help"), &out), 0)
      << "the colmap command is required for this test (scripts/setup.sh installs it): " << out;
  test::TempDir dir;
  Reconstruction rec = test::MakeTestModel(40);
  rec.UpdatePointErrors();
  const std::string ours = dir.File("ours"), bin = dir.File("bin"), txt = dir.File("txt");
  WriteColmapText(ours, rec);
  std::filesystem::create_directories(bin);
  std::filesystem::create_directories(txt);
  ASSERT_EQ(test::RunCommand(Colmap("model_converter --input_path " + ours + " --output_path " +
                                    bin + " --output_type BIN"),
                             &out),
            0)
      << out;
  ASSERT_EQ(test::RunCommand(Colmap("model_converter --input_path " + bin + " --output_path " +
                                    txt + " --output_type TXT"),
                             &out),
            0)
      << out;
  // Binary written by COLMAP: bit-exact.
  ExpectSameModel(rec, ReadColmapBinary(bin), 0.0);
  // Text written by COLMAP (which re-normalises quaternions): exact but for the last bit.
  const Reconstruction from_txt = ReadColmapText(txt);
  ExpectSameModel(rec, from_txt, 1e-15);
  EXPECT_NO_THROW(from_txt.Validate());
}

}  // namespace
}  // namespace mvr
