// The workspace's per-image feature file, features/NAME.feat (binary, little-endian):
//
//   offset size  field
//   0      8     magic "MVRFEAT\0"
//   8      4     uint32 format version (1)
//   12     4     uint32 number of keypoints N
//   16     4     uint32 descriptor length D (bytes per descriptor; 128 for SIFT-like)
//   20     4     uint32 image width
//   24     4     uint32 image height
//   28     4     uint32 length L of the detector name
//   32     L     detector name (ASCII, no terminator)
//   ...    20*N  keypoints: float32 x, y, scale, orientation, response (COLMAP pixel convention)
//   ...    D*N   descriptors, uint8, row after row
//   ...    8     uint64 FNV-1a hash of everything before it (detects truncated or corrupt files)
#pragma once

#include <string>

#include "mvr/core/features.h"

namespace mvr {

constexpr uint32_t kFeatureFileVersion = 1;

void WriteFeatureFile(const std::string& path, const FeatureSet& features);  // atomic
FeatureSet ReadFeatureFile(const std::string& path);  // throws InputError naming file and field
// The same from the file's bytes; `path` is the name errors give.
FeatureSet ParseFeatureFile(const std::string& bytes, const std::string& path);

}  // namespace mvr
