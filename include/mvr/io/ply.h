// PLY point clouds (positions, optional normals and colours) and triangle meshes, read and written
// in ASCII and binary little-endian (binary big-endian is read too).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace mvr {

struct PlyData {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;              // empty or vertices.size()
  std::vector<Eigen::Matrix<uint8_t, 3, 1>> colors;  // empty or vertices.size()
  std::vector<Eigen::Vector3i> faces;                // triangles, vertex indices; may be empty
  bool HasNormals() const { return !normals.empty(); }
  bool HasColors() const { return !colors.empty(); }
};

enum class PlyFormat { kAscii, kBinaryLittleEndian };

// Reads vertices (x, y, z as float or double; nx, ny, nz; red, green, blue as uchar), and faces
// (a list property vertex_indices or vertex_index; polygons are fan-triangulated). Unknown
// properties and elements are skipped. Throws InputError naming the file and the header line or
// element index at fault.
PlyData ReadPly(const std::string& path);
// Writes atomically. Checks that normals/colours, if present, match the vertex count and that
// faces index existing vertices (InternalError otherwise).
void WritePly(const std::string& path, const PlyData& data,
              PlyFormat format = PlyFormat::kBinaryLittleEndian);

}  // namespace mvr
