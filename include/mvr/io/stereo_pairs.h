// stereo_pairs.txt: the rectified pairs of a stereo data set or workspace input, one per line,
// "LEFT_NAME RIGHT_NAME [BASELINE]" ('#' comments and empty lines skipped).
#pragma once

#include <string>
#include <vector>

namespace mvr {

struct StereoPairEntry {
  std::string left, right;
  double baseline = 0;  // 0 = unknown
};

// Throws InputError naming the file and line.
std::vector<StereoPairEntry> ReadStereoPairs(const std::string& path);

}  // namespace mvr
