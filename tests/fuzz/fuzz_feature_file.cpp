// The workspace's feature files (features/NAME.feat), read by ParseFeatureFile. The file ends in
// a checksum of everything before it, which a mutated input almost never matches: the target
// writes the right one over the last 8 bytes of inputs whose last byte is even, so that the fields
// behind the check are fuzzed too (an odd last byte keeps the input as it is).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_support.h"
#include "mvr/core/hash.h"
#include "mvr/io/feature_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (size >= 8 && (data[size - 1] & 1) == 0) {
    const uint64_t h = mvr::Hasher().Add(bytes.data(), size - 8).Digest();
    std::memcpy(&bytes[size - 8], &h, 8);
  }
  const std::string path = "features/fuzz.png.feat";
  try {
    mvr::ParseFeatureFile(bytes, path);
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, path);
  }
  return 0;
}
