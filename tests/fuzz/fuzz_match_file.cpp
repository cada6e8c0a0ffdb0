// The workspace's match file (matches/matches.bin), read by ParseMatchFile. As for feature files,
// the trailing checksum is made right for inputs whose last byte is even.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_support.h"
#include "mvr/core/hash.h"
#include "mvr/io/match_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (size >= 8 && (data[size - 1] & 1) == 0) {
    const uint64_t h = mvr::Hasher().Add(bytes.data(), size - 8).Digest();
    std::memcpy(&bytes[size - 8], &h, 8);
  }
  const std::string path = "matches/matches.bin";
  try {
    const mvr::MatchSet m = mvr::ParseMatchFile(bytes, path);
    for (const mvr::ImagePairMatches& p : m.pairs) {
      // Every pair that was read names images of the list.
      m.ImageName(p.image_id1);
      m.ImageName(p.image_id2);
    }
  } catch (const mvr::InputError& e) {
    ExpectNamesFile(e, path);
  }
  return 0;
}
