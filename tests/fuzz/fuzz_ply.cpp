// PLY point clouds and meshes (ASCII, binary little- and big-endian), read by ReadPly.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/io/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::string path = ScratchPath("input.ply");
  WriteBytes(path, std::string(reinterpret_cast<const char*>(data), size));
  try {
    const mvr::PlyData ply = mvr::ReadPly(path);
    // What was read must be writable (the writer checks faces and attribute counts).
    mvr::WritePly(ScratchPath("out.ply"), ply);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, path);
  }
  return 0;
}
