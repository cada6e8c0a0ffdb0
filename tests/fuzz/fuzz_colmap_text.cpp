// COLMAP text model: cameras.txt, images.txt and points3D.txt of one folder, read by
// ReadColmapText (and by ReadColmapTextPoses, which skips the observations). The input holds the
// three files separated by a line "%%\n" (see the seeds in tests/fuzz/corpus/colmap_text/).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/io/colmap_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::vector<std::string> files =
      SplitParts(std::string(reinterpret_cast<const char*>(data), size), "\n%%\n", 3);
  const std::string dir = ScratchDir();
  WriteBytes(ScratchPath("cameras.txt"), files[0]);
  WriteBytes(ScratchPath("images.txt"), files[1]);
  // An empty third part: a model without points3D.txt.
  std::error_code ec;
  std::filesystem::remove(ScratchPath("points3D.txt"), ec);
  if (!files[2].empty()) WriteBytes(ScratchPath("points3D.txt"), files[2]);
  try {
    const mvr::Reconstruction rec = mvr::ReadColmapText(dir);
    // A model that was read must be one the writer can write again.
    mvr::WriteColmapText(ScratchPath("out"), rec);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, dir);
  }
  try {
    mvr::ReadColmapTextPoses(dir);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, dir);
  }
  return 0;
}
