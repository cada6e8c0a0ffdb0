#include "mvr/io/colmap_features.h"

#include <cstdio>
#include <sstream>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"

namespace mvr {

void WriteColmapFeatureText(const std::string& path, const FeatureSet& f) {
  MVR_CHECK(static_cast<size_t>(f.descriptors.rows()) == f.keypoints.size());
  MVR_CHECK(f.keypoints.empty() || f.descriptors.cols() == 128);
  std::string out;
  out.reserve(64 + f.keypoints.size() * 560);
  out += std::to_string(f.keypoints.size()) + " 128\n";
  char buf[128];
  for (size_t i = 0; i < f.keypoints.size(); ++i) {
    const Keypoint& k = f.keypoints[i];
    std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g %.9g", k.x, k.y, k.scale, k.orientation);
    out += buf;
    for (int j = 0; j < 128; ++j) {
      out += ' ';
      out += std::to_string(static_cast<int>(f.descriptors(static_cast<Eigen::Index>(i), j)));
    }
    out += '\n';
  }
  WriteStringAtomic(path, out);
}

FeatureSet ReadColmapFeatureText(const std::string& path) {
  std::istringstream in(ReadFileToString(path));
  FeatureSet f;
  f.detector = "colmap-text";
  std::string line;
  int line_no = 1;
  if (!std::getline(in, line)) throw InputError(path, 1, "header", "empty file");
  const std::vector<std::string> head = Split(line, " \t\r");
  int64_t n = 0, dim = 0;
  if (head.size() != 2 || !ParseInt64(head[0], &n) || !ParseInt64(head[1], &dim) || n < 0 ||
      dim != 128) {
    throw InputError(path, 1, "header", "expected 'N 128', got '" + line + "'");
  }
  f.keypoints.resize(n);
  f.descriptors.resize(n, 128);
  for (int64_t i = 0; i < n; ++i) {
    ++line_no;
    if (!std::getline(in, line)) throw InputError(path, line_no, "keypoint", "missing line");
    const std::vector<std::string> t = Split(line, " \t\r");
    if (t.size() != 132) {
      throw InputError(path, line_no, "keypoint",
                       "expected 132 values, got " + std::to_string(t.size()));
    }
    double v[4];
    for (int j = 0; j < 4; ++j) {
      if (!ParseDouble(t[j], &v[j])) throw InputError(path, line_no, "keypoint", "bad number");
    }
    f.keypoints[i] = {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]),
                      static_cast<float>(v[3]), 0.f};
    for (int j = 0; j < 128; ++j) {
      int64_t d = 0;
      if (!ParseInt64(t[4 + j], &d) || d < 0 || d > 255) {
        throw InputError(path, line_no, "descriptor", "values must be integers in [0, 255]");
      }
      f.descriptors(i, j) = static_cast<uint8_t>(d);
    }
  }
  return f;
}

}  // namespace mvr
