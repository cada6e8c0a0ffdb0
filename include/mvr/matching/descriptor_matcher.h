// Putative matches between the descriptors of two images: the nearest neighbour of every
// descriptor in the other image, kept when it passes Lowe's ratio test, a maximum distance and
// (optionally) the mutual check (each is the other's nearest neighbour).
//
// Two search methods:
//  * exact brute force: squared L2 distances |a|^2 + |b|^2 - 2 a.b with integer dot products for
//    uint8 descriptors (AVX-512 VNNI or AVX2 kernels picked at run time, a scalar fallback),
//    blocked like a GEMM; one pass gives the best two per row and per column, so both directions of
//    the ratio test and the mutual check cost one distance matrix. float descriptors: AVX2 FMA.
//    Deterministic and exact.
//  * FLANN's randomized kd-tree forest for large sets (approximate). Note: FLANN 1.9 shuffles its
//    points with std::random_device when it builds the trees, so its results may differ slightly
//    between runs; the automatic choice uses it only for sets too large for brute force.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "mvr/core/features.h"

namespace mvr {

using FloatDescriptors = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class MatcherType { kAuto = 0, kBruteForce = 1, kFlann = 2 };
const char* MatcherTypeName(MatcherType type);
// "auto", "bruteforce", "flann"; false for anything else.
bool ParseMatcherType(const std::string& name, MatcherType* type);

struct MatcherOptions {
  MatcherType type = MatcherType::kAuto;
  // Lowe's ratio test: keep a match if d1 < max_ratio * d2 (L2 distances to the nearest and the
  // second-nearest neighbour). 1 disables it.
  double max_ratio = 0.8;
  // Maximum normalised distance |a - b| / sqrt(|a| |b|) (scale-free; for unit-length descriptors
  // the chord length, 0.7 ~ COLMAP's angle of 0.7 rad). 2 or more disables it.
  double max_distance = 0.7;
  bool cross_check = true;  // keep only mutual nearest neighbours (each direction's ratio test)
  // kAuto switches to FLANN when num_features1 * num_features2 exceeds this (brute force of two
  // sets of 2,000 takes a few ms; FLANN pays off for very large sets only).
  double flann_min_product = 4.0e8;
  int flann_num_trees = 4;     // randomized kd-trees of the forest
  int flann_num_checks = 256;  // leaves visited per query
  void Check() const;
};

// Which matcher a pair of sets of these sizes gets.
MatcherType ResolveMatcherType(const MatcherOptions& options, int num_features1, int num_features2);

// The instruction set of the brute-force kernel in use: "avx512-vnni", "avx2" or "scalar".
std::string BruteForceKernelName();

// A FLANN randomized kd-tree forest over one image's descriptors, built once and queried by every
// pair the image takes part in (thread-safe queries).
class FlannDescriptorIndex {
 public:
  FlannDescriptorIndex(const FeatureDescriptors& descriptors, const MatcherOptions& options);
  ~FlannDescriptorIndex();
  FlannDescriptorIndex(const FlannDescriptorIndex&) = delete;
  FlannDescriptorIndex& operator=(const FlannDescriptorIndex&) = delete;
  int size() const;
  int dim() const;
  // For every query, the indices and squared L2 distances of its two nearest neighbours found
  // (idx -1 and distance INT32_MAX where the index has fewer points).
  void NearestTwo(const FeatureDescriptors& queries, int num_checks, int32_t* idx, int32_t* d1,
                  int32_t* d2) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Matches of uint8 descriptors (one per row; both sets of the same length). index1 / index2 are
// optional prebuilt FLANN indices of d1 / d2 (built here when FLANN is chosen and they are null).
// Sorted by idx1.
FeatureMatches MatchDescriptors(const FeatureDescriptors& d1, const FeatureDescriptors& d2,
                                const MatcherOptions& options,
                                const FlannDescriptorIndex* index1 = nullptr,
                                const FlannDescriptorIndex* index2 = nullptr,
                                MatcherType* used = nullptr);

// Matches of float descriptors (exact brute force; FLANN is not used for float sets).
FeatureMatches MatchDescriptors(const FloatDescriptors& d1, const FloatDescriptors& d2,
                                const MatcherOptions& options);

}  // namespace mvr
