// The workspace's match file, matches/matches.bin: the image list, and for every image pair that
// was matched its raw (putative) matches and its verified two-view geometry with inlier matches.
// Written by the matching stage, read by sfm, the COLMAP export and the evaluation.
//
// Binary, little-endian:
//   magic "MVRMATCH" (8 bytes), uint32 version (1)
//   uint32 number of images M; M times: uint32 length + name bytes    (image_id = index + 1)
//   uint64 number of pairs P; P times:
//     uint32 image_id1, uint32 image_id2                                 (image_id1 < image_id2)
//     uint32 number of raw matches R, R times uint32 idx1, uint32 idx2
//     int32 TwoViewConfig, int32 num_raw_matches
//     9 doubles F, 9 doubles E, 9 doubles H (row-major)
//     4 doubles cam2_from_cam1 rotation (w, x, y, z), 3 doubles translation, double tri_angle_deg
//     uint32 number of inlier matches I, I times uint32 idx1, uint32 idx2
//   uint64 FNV-1a hash of everything before it
#pragma once

#include <string>
#include <vector>

#include "mvr/core/features.h"
#include "mvr/core/types.h"

namespace mvr {

constexpr uint32_t kMatchFileVersion = 1;

struct ImagePairMatches {
  image_t image_id1 = kInvalidImageId;  // < image_id2
  image_t image_id2 = kInvalidImageId;
  FeatureMatches raw_matches;  // may be empty when not kept
  TwoViewGeometry geometry;    // geometry.inlier_matches are the verified matches
};

struct MatchSet {
  std::vector<std::string> image_names;  // image_id = index + 1, same order as features
  std::vector<ImagePairMatches> pairs;
  const std::string& ImageName(image_t id) const { return image_names.at(id - 1); }
};

void WriteMatchFile(const std::string& path, const MatchSet& matches);  // atomic
std::string SerializeMatchFile(const MatchSet& matches);                // the file's bytes
MatchSet ReadMatchFile(const std::string& path);  // throws InputError naming file and field
// The same from the file's bytes; `path` is the name errors give.
MatchSet ParseMatchFile(const std::string& bytes, const std::string& path);

// COLMAP's raw match list, the input of `colmap matches_importer --match_type raw`: per pair a line
// "NAME1 NAME2", then one line "IDX1 IDX2" per match (0-based keypoint indices), and a blank line
// between pairs. verified = the inlier matches of the pairs that have any (pairs without are
// skipped); otherwise the raw matches. Written atomically; returns the number of pairs written.
size_t WriteColmapMatchList(const std::string& path, const MatchSet& matches, bool verified);

}  // namespace mvr
