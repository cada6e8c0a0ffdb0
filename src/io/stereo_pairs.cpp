#include "mvr/io/stereo_pairs.h"

#include "mvr/core/string_util.h"
#include "mvr/io/line_reader.h"

namespace mvr {

std::vector<StereoPairEntry> ReadStereoPairs(const std::string& path) {
  LineReader reader(path);
  std::vector<StereoPairEntry> pairs;
  std::string line;
  while (reader.NextData(&line)) {
    const std::vector<std::string> t = Split(line, " \t");
    if (t.size() < 2 || t.size() > 3)
      reader.Fail("line", "expected LEFT_NAME RIGHT_NAME [BASELINE]");
    StereoPairEntry e;
    e.left = t[0];
    e.right = t[1];
    if (t.size() == 3) {
      e.baseline = reader.ParseDouble(t[2], "BASELINE");
      if (!(e.baseline >= 0)) reader.Fail("BASELINE", "must be >= 0");
    }
    pairs.push_back(e);
  }
  return pairs;
}

}  // namespace mvr
