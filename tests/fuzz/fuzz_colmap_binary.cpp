// COLMAP binary model: cameras.bin, images.bin and points3D.bin of one folder, read by
// ReadColmapBinary. The input holds the three files separated by the bytes "%%BIN%%" (see the
// seeds in tests/fuzz/corpus/colmap_binary/).
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/io/colmap_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::vector<std::string> files =
      SplitParts(std::string(reinterpret_cast<const char*>(data), size), "%%BIN%%", 3);
  const std::string dir = ScratchDir();
  WriteBytes(ScratchPath("cameras.bin"), files[0]);
  WriteBytes(ScratchPath("images.bin"), files[1]);
  std::error_code ec;
  std::filesystem::remove(ScratchPath("points3D.bin"), ec);
  if (!files[2].empty()) WriteBytes(ScratchPath("points3D.bin"), files[2]);
  try {
    const mvr::Reconstruction rec = mvr::ReadColmapBinary(dir);
    mvr::WriteColmapBinary(ScratchPath("out"), rec);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, dir);
  }
  return 0;
}
