// Internal to the hull module: the sparse block grid behind VisualHull.
//
// Voxels are grouped in blocks of kBlock^3. A block is uniformly EMPTY or FULL (no storage), or
// "mixed" with one state byte per voxel. Blocks with surface voxels in their 3x3x3 block
// neighbourhood also store the signed field (one float per voxel). There are dims / kBlock + 1
// blocks per axis, so the last block layer always ends outside the grid (voxels beyond dims are
// EMPTY), which lets marching cubes assign every cube to the block holding its maximum corner.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "mvr/hull/visual_hull.h"

namespace mvr {

struct VisualHull::Impl {
  static constexpr int kBlock = 8;
  static constexpr int kBlockVoxels = kBlock * kBlock * kBlock;
  static constexpr int32_t kUniformEmpty = -1;
  static constexpr int32_t kUniformFull = -2;

  bool empty = true;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double voxel_size = 1;
  Eigen::Vector3i dims = Eigen::Vector3i::Zero();
  float truncation = 1;
  Eigen::Vector3i num_blocks = Eigen::Vector3i::Zero();
  std::vector<int32_t> block_state;         // kUniformEmpty / kUniformFull / index in mixed
  std::vector<std::vector<uint8_t>> mixed;  // kBlockVoxels states each
  std::vector<int32_t> block_field;         // -1 or index in fields
  std::vector<std::vector<float>> fields;   // kBlockVoxels values each

  static int LocalIndex(int x, int y, int z) { return (z * kBlock + y) * kBlock + x; }
  bool BlockInRange(int bx, int by, int bz) const {
    return bx >= 0 && by >= 0 && bz >= 0 && bx < num_blocks.x() && by < num_blocks.y() &&
           bz < num_blocks.z();
  }
  size_t BlockIndex(int bx, int by, int bz) const {
    return (static_cast<size_t>(bz) * num_blocks.y() + by) * num_blocks.x() + bx;
  }
  VisualHull::State StateAt(int i, int j, int k) const {
    if (i < 0 || j < 0 || k < 0 || i >= dims.x() || j >= dims.y() || k >= dims.z())
      return VisualHull::State::kEmpty;
    const int32_t s = block_state[BlockIndex(i / kBlock, j / kBlock, k / kBlock)];
    if (s == kUniformEmpty) return VisualHull::State::kEmpty;
    if (s == kUniformFull) return VisualHull::State::kFull;
    return static_cast<VisualHull::State>(mixed[s][LocalIndex(i % kBlock, j % kBlock, k % kBlock)]);
  }
  float FieldAt(int i, int j, int k) const {
    if (i < 0 || j < 0 || k < 0 || i >= dims.x() || j >= dims.y() || k >= dims.z())
      return -truncation;
    const size_t b = BlockIndex(i / kBlock, j / kBlock, k / kBlock);
    const int32_t f = block_field.empty() ? -1 : block_field[b];
    if (f >= 0) return fields[f][LocalIndex(i % kBlock, j % kBlock, k % kBlock)];
    return StateAt(i, j, k) == VisualHull::State::kEmpty ? -truncation : truncation;
  }
};

}  // namespace mvr
