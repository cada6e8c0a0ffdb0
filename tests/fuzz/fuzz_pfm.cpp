// Portable float maps (depth, disparity, ground truth), read by ReadPfm.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/io/pfm.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::string path = ScratchPath("input.pfm");
  WriteBytes(path, std::string(reinterpret_cast<const char*>(data), size));
  try {
    mvr::ReadPfm(path);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, path);
  }
  return 0;
}
