#include "mvr/synth/mesh.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/line_reader.h"
#include "synth/noise.h"

namespace mvr {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3f FaceNormal(const TriangleMesh& m, int f) {
  const Eigen::Vector3i& t = m.faces[f];
  return (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
}

int AddVertex(TriangleMesh* m, double x, double y, double z) {
  m->vertices.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
  return static_cast<int>(m->vertices.size()) - 1;
}

void AddFace(TriangleMesh* m, int a, int b, int c, const Eigen::Vector2f& ua,
             const Eigen::Vector2f& ub, const Eigen::Vector2f& uc) {
  m->faces.emplace_back(a, b, c);
  m->corner_uvs.push_back(ua);
  m->corner_uvs.push_back(ub);
  m->corner_uvs.push_back(uc);
}

Eigen::Vector2f Uv(double u, double v) {
  return Eigen::Vector2f(static_cast<float>(u), static_cast<float>(v));
}

double SignedArea(const std::vector<Eigen::Vector2d>& poly) {
  double a = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % poly.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

// Ear clipping of a counter-clockwise simple polygon; triangles as index triples (CCW).
std::vector<Eigen::Vector3i> Triangulate(const std::vector<Eigen::Vector2d>& poly) {
  std::vector<int> idx(poly.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  std::vector<Eigen::Vector3i> tris;
  int guard = 0;
  while (idx.size() > 3 && guard < 100000) {
    ++guard;
    bool clipped = false;
    const int n = static_cast<int>(idx.size());
    for (int i = 0; i < n; ++i) {
      const int ia = idx[(i + n - 1) % n], ib = idx[i], ic = idx[(i + 1) % n];
      const Eigen::Vector2d &a = poly[ia], &b = poly[ib], &c = poly[ic];
      if (Cross2(a, b, c) <= 1e-14) continue;  // reflex or flat corner
      bool inside = false;
      for (int j = 0; j < n && !inside; ++j) {
        const int k = idx[j];
        if (k == ia || k == ib || k == ic) continue;
        const Eigen::Vector2d& p = poly[k];
        inside = Cross2(a, b, p) >= 0 && Cross2(b, c, p) >= 0 && Cross2(c, a, p) >= 0;
      }
      if (inside) continue;
      tris.emplace_back(ia, ib, ic);
      idx.erase(idx.begin() + i);
      clipped = true;
      break;
    }
    MVR_CHECK_MSG(clipped, "extrusion outline is not a simple polygon");
  }
  if (idx.size() == 3) tris.emplace_back(idx[0], idx[1], idx[2]);
  return tris;
}

}  // namespace

void TriangleMesh::Append(const TriangleMesh& o) {
  const bool keep_normals = (faces.empty() || HasNormals()) && o.HasNormals();
  const bool keep_uvs = (faces.empty() || HasUvs()) && o.HasUvs();
  if (!keep_normals) corner_normals.clear();
  if (!keep_uvs) corner_uvs.clear();
  const int offset = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), o.vertices.begin(), o.vertices.end());
  for (const Eigen::Vector3i& f : o.faces) faces.push_back(f + Eigen::Vector3i::Constant(offset));
  if (keep_normals)
    corner_normals.insert(corner_normals.end(), o.corner_normals.begin(), o.corner_normals.end());
  if (keep_uvs) corner_uvs.insert(corner_uvs.end(), o.corner_uvs.begin(), o.corner_uvs.end());
}

void TriangleMesh::Transform(const Eigen::Affine3d& world_from_local) {
  const Eigen::Matrix3d normal_matrix = world_from_local.linear().inverse().transpose();
  for (Eigen::Vector3f& v : vertices) v = (world_from_local * v.cast<double>()).cast<float>();
  for (Eigen::Vector3f& n : corner_normals)
    n = (normal_matrix * n.cast<double>()).normalized().cast<float>();
  if (world_from_local.linear().determinant() < 0) {
    // A mirroring transform turns the faces inside out; restore counter-clockwise order.
    for (size_t f = 0; f < faces.size(); ++f) {
      std::swap(faces[f][1], faces[f][2]);
      if (HasNormals()) std::swap(corner_normals[3 * f + 1], corner_normals[3 * f + 2]);
      if (HasUvs()) std::swap(corner_uvs[3 * f + 1], corner_uvs[3 * f + 2]);
    }
  }
}

bool TriangleMesh::IsWatertight() const {
  std::unordered_map<uint64_t, int> directed;
  directed.reserve(faces.size() * 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    const Eigen::Vector3i& t = faces[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return false;
    if (FaceNormal(*this, static_cast<int>(f)).squaredNorm() == 0.0f) return false;
    for (int e = 0; e < 3; ++e) {
      const uint64_t a = static_cast<uint32_t>(t[e]), b = static_cast<uint32_t>(t[(e + 1) % 3]);
      if (++directed[(a << 32) | b] > 1) return false;
    }
  }
  for (const auto& [key, count] : directed) {
    const uint64_t reverse = (key << 32) | (key >> 32);
    if (directed.count(reverse) == 0) return false;
  }
  return true;
}

Eigen::AlignedBox3d TriangleMesh::BoundingBox() const {
  Eigen::AlignedBox3d box;
  if (vertices.empty())
    return Eigen::AlignedBox3d(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3f& v : vertices) box.extend(v.cast<double>());
  return box;
}

void TriangleMesh::Validate() const {
  const int n = static_cast<int>(vertices.size());
  for (const Eigen::Vector3i& f : faces) {
    MVR_CHECK_MSG(f.minCoeff() >= 0 && f.maxCoeff() < n, "face index out of range");
  }
  MVR_CHECK(corner_normals.empty() || corner_normals.size() == 3 * faces.size());
  MVR_CHECK(corner_uvs.empty() || corner_uvs.size() == 3 * faces.size());
}

void ComputeCornerNormals(TriangleMesh* mesh, double crease_angle_deg) {
  const size_t nf = mesh->faces.size();
  std::vector<Eigen::Vector3f> face_normals(nf), unit(nf);
  for (size_t f = 0; f < nf; ++f) {
    face_normals[f] = FaceNormal(*mesh, static_cast<int>(f));  // length = 2 * area
    const float len = face_normals[f].norm();
    unit[f] = len > 0 ? Eigen::Vector3f(face_normals[f] / len) : Eigen::Vector3f::UnitZ();
  }
  // Faces around each vertex.
  std::vector<int> start(mesh->vertices.size() + 1, 0), around(3 * nf);
  for (const Eigen::Vector3i& t : mesh->faces)
    for (int c = 0; c < 3; ++c) ++start[t[c] + 1];
  for (size_t v = 0; v < mesh->vertices.size(); ++v) start[v + 1] += start[v];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (size_t f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) around[fill[mesh->faces[f][c]]++] = static_cast<int>(f);
  const float cos_crease = static_cast<float>(std::cos(crease_angle_deg * kPi / 180.0)) - 1e-6f;
  mesh->corner_normals.assign(3 * nf, Eigen::Vector3f::Zero());
  for (size_t f = 0; f < nf; ++f) {
    for (int c = 0; c < 3; ++c) {
      const int v = mesh->faces[f][c];
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      for (int k = start[v]; k < start[v + 1]; ++k) {
        const int g = around[k];
        if (unit[g].dot(unit[f]) >= cos_crease) sum += face_normals[g];
      }
      const float len = sum.norm();
      mesh->corner_normals[3 * f + c] = len > 0 ? Eigen::Vector3f(sum / len) : unit[f];
    }
  }
}

TriangleMesh MakePlane(double size_x, double size_y, int segments_x, int segments_y) {
  MVR_CHECK(size_x > 0 && size_y > 0 && segments_x >= 1 && segments_y >= 1);
  TriangleMesh m;
  for (int j = 0; j <= segments_y; ++j) {
    for (int i = 0; i <= segments_x; ++i) {
      AddVertex(&m, size_x * (static_cast<double>(i) / segments_x - 0.5),
                size_y * (static_cast<double>(j) / segments_y - 0.5), 0.0);
    }
  }
  auto id = [&](int i, int j) { return j * (segments_x + 1) + i; };
  auto uv = [&](int i, int j) { return Uv(size_x * i / segments_x, size_y * j / segments_y); };
  for (int j = 0; j < segments_y; ++j) {
    for (int i = 0; i < segments_x; ++i) {
      AddFace(&m, id(i, j), id(i + 1, j), id(i + 1, j + 1), uv(i, j), uv(i + 1, j),
              uv(i + 1, j + 1));
      AddFace(&m, id(i, j), id(i + 1, j + 1), id(i, j + 1), uv(i, j), uv(i + 1, j + 1),
              uv(i, j + 1));
    }
  }
  ComputeCornerNormals(&m, 0.0);
  return m;
}

TriangleMesh MakeBox(const Eigen::Vector3d& size) {
  MVR_CHECK(size.minCoeff() > 0);
  TriangleMesh m;
  const Eigen::Vector3d h = 0.5 * size;
  for (int i = 0; i < 8; ++i) {
    AddVertex(&m, (i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  // Each face: axis, side, and its four corners in counter-clockwise order seen from outside,
  // with the two in-face axes for the texture coordinates.
  struct Face {
    int axis, side;
  };
  const Face faces[6] = {{0, 1}, {0, 0}, {1, 1}, {1, 0}, {2, 1}, {2, 0}};
  for (const Face& f : faces) {
    const int a1 = (f.axis + 1) % 3, a2 = (f.axis + 2) % 3;
    // Corners (s1, s2) in {0,1}^2 on the face; bit of axis = side.
    auto corner = [&](int s1, int s2) { return (f.side << f.axis) | (s1 << a1) | (s2 << a2); };
    int c[4] = {corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)};
    Eigen::Vector2f uv[4] = {Uv(0, 0), Uv(size[a1], 0), Uv(size[a1], size[a2]), Uv(0, size[a2])};
    // (a1 x a2) = +axis, so this order is counter-clockwise for the positive side.
    if (f.side == 0) {
      std::swap(c[1], c[3]);
      std::swap(uv[1], uv[3]);
    }
    AddFace(&m, c[0], c[1], c[2], uv[0], uv[1], uv[2]);
    AddFace(&m, c[0], c[2], c[3], uv[0], uv[2], uv[3]);
  }
  ComputeCornerNormals(&m, 0.0);
  return m;
}

TriangleMesh MakeSphere(double radius, int segments, int rings) {
  MVR_CHECK(radius > 0 && segments >= 3 && rings >= 2);
  TriangleMesh m;
  const int north = AddVertex(&m, 0, 0, radius);
  const int south = AddVertex(&m, 0, 0, -radius);
  auto id = [&](int ring, int seg) { return 2 + (ring - 1) * segments + (seg % segments); };
  for (int k = 1; k < rings; ++k) {
    const double theta = kPi * k / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * kPi * j / segments;
      AddVertex(&m, radius * std::sin(theta) * std::cos(phi),
                radius * std::sin(theta) * std::sin(phi), radius * std::cos(theta));
    }
  }
  auto uv = [&](int ring, int seg) {
    return Uv(static_cast<double>(seg) / segments, 1.0 - static_cast<double>(ring) / rings);
  };
  for (int j = 0; j < segments; ++j) {
    const Eigen::Vector2f pole_uv = Uv((j + 0.5) / segments, 1.0);
    AddFace(&m, north, id(1, j), id(1, j + 1), pole_uv, uv(1, j), uv(1, j + 1));
    for (int k = 1; k + 1 < rings; ++k) {
      AddFace(&m, id(k, j), id(k + 1, j), id(k + 1, j + 1), uv(k, j), uv(k + 1, j),
              uv(k + 1, j + 1));
      AddFace(&m, id(k, j), id(k + 1, j + 1), id(k, j + 1), uv(k, j), uv(k + 1, j + 1),
              uv(k, j + 1));
    }
    const Eigen::Vector2f south_uv = Uv((j + 0.5) / segments, 0.0);
    AddFace(&m, south, id(rings - 1, j + 1), id(rings - 1, j), south_uv, uv(rings - 1, j + 1),
            uv(rings - 1, j));
  }
  // Exact normals of the sphere.
  m.corner_normals.resize(3 * m.faces.size());
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (int c = 0; c < 3; ++c)
      m.corner_normals[3 * f + c] = m.vertices[m.faces[f][c]].normalized();
  return m;
}

TriangleMesh MakeTorus(double major_radius, double minor_radius, int major_segments,
                       int minor_segments) {
  MVR_CHECK(major_radius > minor_radius && minor_radius > 0 && major_segments >= 3 &&
            minor_segments >= 3);
  TriangleMesh m;
  std::vector<Eigen::Vector3f> normals;
  for (int i = 0; i < major_segments; ++i) {
    const double phi = 2.0 * kPi * i / major_segments;
    for (int j = 0; j < minor_segments; ++j) {
      const double psi = 2.0 * kPi * j / minor_segments;
      const double r = major_radius + minor_radius * std::cos(psi);
      AddVertex(&m, r * std::cos(phi), r * std::sin(phi), minor_radius * std::sin(psi));
      normals.emplace_back(static_cast<float>(std::cos(psi) * std::cos(phi)),
                           static_cast<float>(std::cos(psi) * std::sin(phi)),
                           static_cast<float>(std::sin(psi)));
    }
  }
  auto id = [&](int i, int j) {
    return (i % major_segments) * minor_segments + (j % minor_segments);
  };
  const double circumference = 2.0 * kPi * major_radius;
  const double tube = 2.0 * kPi * minor_radius;
  auto uv = [&](int i, int j) {
    return Uv(circumference * i / major_segments, tube * j / minor_segments);
  };
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      AddFace(&m, id(i, j), id(i + 1, j), id(i + 1, j + 1), uv(i, j), uv(i + 1, j),
              uv(i + 1, j + 1));
      AddFace(&m, id(i, j), id(i + 1, j + 1), id(i, j + 1), uv(i, j), uv(i + 1, j + 1),
              uv(i, j + 1));
    }
  }
  m.corner_normals.resize(3 * m.faces.size());
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (int c = 0; c < 3; ++c) m.corner_normals[3 * f + c] = normals[m.faces[f][c]];
  return m;
}

TriangleMesh MakeHeightfield(const HeightfieldParams& p) {
  MVR_CHECK(p.size_x > 0 && p.size_y > 0 && p.resolution_x >= 1 && p.resolution_y >= 1);
  synth::OctaveStack noise;
  noise.octaves = p.octaves;
  noise.lacunarity = static_cast<float>(p.lacunarity);
  noise.gain = static_cast<float>(p.gain);
  noise.seed = synth::Fmix32(static_cast<uint32_t>(p.seed ^ (p.seed >> 32)) ^ 0x7a3f9e21u);
  TriangleMesh m;
  const int nx = p.resolution_x, ny = p.resolution_y;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = p.size_x * (static_cast<double>(i) / nx - 0.5);
      const double y = p.size_y * (static_cast<double>(j) / ny - 0.5);
      const Eigen::Vector3f q(static_cast<float>(x * p.frequency),
                              static_cast<float>(y * p.frequency), 0.37f);
      // The noise has unit standard deviation: amplitude = 2 sigma of the heights.
      double z = 0.5 * p.amplitude * noise.Eval(q, 0.0f);
      if (p.flat_radius > 0.0) {
        const double r = std::hypot(x, y);
        const double t = p.flat_blend > 0 ? std::clamp((r - p.flat_radius) / p.flat_blend, 0.0, 1.0)
                                          : (r > p.flat_radius ? 1.0 : 0.0);
        z *= t * t * (3.0 - 2.0 * t);  // smoothstep
      }
      AddVertex(&m, x, y, z);
    }
  }
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  auto uv = [&](int i, int j) { return Uv(p.size_x * i / nx, p.size_y * j / ny); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      AddFace(&m, id(i, j), id(i + 1, j), id(i + 1, j + 1), uv(i, j), uv(i + 1, j),
              uv(i + 1, j + 1));
      AddFace(&m, id(i, j), id(i + 1, j + 1), id(i, j + 1), uv(i, j), uv(i + 1, j + 1),
              uv(i, j + 1));
    }
  }
  ComputeCornerNormals(&m, 80.0);
  return m;
}

TriangleMesh MakeExtrusion(const std::vector<Eigen::Vector2d>& outline_in, double height) {
  MVR_CHECK_MSG(outline_in.size() >= 3 && height > 0, "extrusion needs >= 3 points and height > 0");
  std::vector<Eigen::Vector2d> outline = outline_in;
  const double area = SignedArea(outline);
  MVR_CHECK_MSG(std::abs(area) > 1e-12, "extrusion outline has no area");
  if (area < 0) std::reverse(outline.begin(), outline.end());
  const int n = static_cast<int>(outline.size());
  TriangleMesh m;
  for (int i = 0; i < n; ++i) AddVertex(&m, outline[i].x(), outline[i].y(), 0.0);
  for (int i = 0; i < n; ++i) AddVertex(&m, outline[i].x(), outline[i].y(), height);
  double s = 0.0;
  for (int i = 0; i < n; ++i) {
    const int i1 = (i + 1) % n;
    const double len = (outline[i1] - outline[i]).norm();
    const Eigen::Vector2f b0 = Uv(s, 0), b1 = Uv(s + len, 0), t0 = Uv(s, height),
                          t1 = Uv(s + len, height);
    AddFace(&m, i, i1, n + i1, b0, b1, t1);
    AddFace(&m, i, n + i1, n + i, b0, t1, t0);
    s += len;
  }
  for (const Eigen::Vector3i& t : Triangulate(outline)) {
    auto uv = [&](int k) { return Uv(outline[k].x(), outline[k].y()); };
    AddFace(&m, n + t[0], n + t[1], n + t[2], uv(t[0]), uv(t[1]), uv(t[2]));
    AddFace(&m, t[0], t[2], t[1], uv(t[0]), uv(t[2]), uv(t[1]));
  }
  ComputeCornerNormals(&m, 35.0);
  return m;
}

TriangleMesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments) {
  MVR_CHECK_MSG(profile.size() >= 2 && segments >= 3, "lathe needs >= 2 profile points");
  for (const Eigen::Vector2d& p : profile) MVR_CHECK_MSG(p.x() >= 0, "lathe radius must be >= 0");
  const int k_count = static_cast<int>(profile.size());
  TriangleMesh m;
  std::vector<int> first(k_count);  // first vertex of each profile point (one vertex on the axis)
  for (int k = 0; k < k_count; ++k) {
    first[k] = static_cast<int>(m.vertices.size());
    const double r = profile[k].x(), z = profile[k].y();
    if (r == 0.0) {
      AddVertex(&m, 0, 0, z);
      continue;
    }
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * kPi * j / segments;
      AddVertex(&m, r * std::cos(phi), r * std::sin(phi), z);
    }
  }
  auto id = [&](int k, int j) {
    return profile[k].x() == 0.0 ? first[k] : first[k] + (j % segments);
  };
  auto uv = [&](int k, int j) {
    return Uv(static_cast<double>(j) / segments, static_cast<double>(k) / (k_count - 1));
  };
  for (int k = 0; k + 1 < k_count; ++k) {
    const bool pole0 = profile[k].x() == 0.0, pole1 = profile[k + 1].x() == 0.0;
    if (pole0 && pole1) continue;
    for (int j = 0; j < segments; ++j) {
      if (!pole0)
        AddFace(&m, id(k, j), id(k, j + 1), id(k + 1, j + 1), uv(k, j), uv(k, j + 1),
                uv(k + 1, j + 1));
      if (!pole1)
        AddFace(&m, id(k, j), id(k + 1, j + 1), id(k + 1, j), uv(k, j), uv(k + 1, j + 1),
                uv(k + 1, j));
    }
  }
  ComputeCornerNormals(&m, 50.0);
  return m;
}

TriangleMesh LoadMeshFile(const std::string& path) {
  const std::string lower = ToLower(path);
  TriangleMesh m;
  if (EndsWith(lower, ".ply")) {
    const PlyData ply = ReadPly(path);
    m.vertices = ply.vertices;
    m.faces = ply.faces;
    for (size_t f = 0; f < m.faces.size(); ++f) {
      if (m.faces[f].minCoeff() < 0 || m.faces[f].maxCoeff() >= static_cast<int>(m.vertices.size()))
        throw InputError(path, 0, "face " + std::to_string(f), "vertex index out of range");
    }
    if (ply.HasNormals()) {
      m.corner_normals.reserve(3 * m.faces.size());
      for (const Eigen::Vector3i& f : m.faces)
        for (int c = 0; c < 3; ++c) m.corner_normals.push_back(ply.normals[f[c]].normalized());
    } else {
      ComputeCornerNormals(&m, 40.0);
    }
  } else if (EndsWith(lower, ".obj")) {
    LineReader reader(path);
    std::vector<Eigen::Vector3f> normals;
    std::vector<Eigen::Vector2f> uvs;
    bool all_normals = true, all_uvs = true;
    std::vector<Eigen::Vector3f> corner_normals;
    std::vector<Eigen::Vector2f> corner_uvs;
    std::string line;
    while (reader.NextData(&line)) {
      const std::vector<std::string> tok = Split(line, " \t");
      if (tok.empty()) continue;
      if (tok[0] == "v" || tok[0] == "vn") {
        if (tok.size() < 4) reader.Fail(tok[0], "expected 3 coordinates");
        Eigen::Vector3f v(static_cast<float>(reader.ParseDouble(tok[1], tok[0] + ".x")),
                          static_cast<float>(reader.ParseDouble(tok[2], tok[0] + ".y")),
                          static_cast<float>(reader.ParseDouble(tok[3], tok[0] + ".z")));
        (tok[0] == "v" ? m.vertices : normals).push_back(v);
      } else if (tok[0] == "vt") {
        if (tok.size() < 3) reader.Fail("vt", "expected 2 texture coordinates");
        uvs.emplace_back(static_cast<float>(reader.ParseDouble(tok[1], "vt.u")),
                         static_cast<float>(reader.ParseDouble(tok[2], "vt.v")));
      } else if (tok[0] == "f") {
        if (tok.size() < 4) reader.Fail("f", "a face needs at least 3 vertices");
        struct Corner {
          int v, t, n;
        };
        std::vector<Corner> corners;
        auto resolve = [&](const std::string& s, size_t count, const char* what) {
          if (s.empty()) return -1;
          const int64_t i = reader.ParseInt(s, std::string("f.") + what);
          const int64_t r = i < 0 ? static_cast<int64_t>(count) + i : i - 1;
          if (i == 0 || r < 0 || r >= static_cast<int64_t>(count))
            reader.Fail(std::string("f.") + what, "index " + s + " out of range");
          return static_cast<int>(r);
        };
        for (size_t c = 1; c < tok.size(); ++c) {
          const std::vector<std::string> parts = Split(tok[c], "/", false);
          Corner corner;
          corner.v = resolve(parts[0], m.vertices.size(), "vertex");
          if (corner.v < 0) reader.Fail("f.vertex", "missing vertex index");
          corner.t = parts.size() > 1 ? resolve(parts[1], uvs.size(), "texcoord") : -1;
          corner.n = parts.size() > 2 ? resolve(parts[2], normals.size(), "normal") : -1;
          corners.push_back(corner);
        }
        for (size_t c = 1; c + 1 < corners.size(); ++c) {
          const Corner tri[3] = {corners[0], corners[c], corners[c + 1]};
          m.faces.emplace_back(tri[0].v, tri[1].v, tri[2].v);
          for (const Corner& k : tri) {
            all_normals = all_normals && k.n >= 0;
            all_uvs = all_uvs && k.t >= 0;
            corner_normals.push_back(k.n >= 0 ? normals[k.n] : Eigen::Vector3f::Zero());
            corner_uvs.push_back(k.t >= 0 ? uvs[k.t] : Eigen::Vector2f::Zero());
          }
        }
      }
    }
    if (m.faces.empty()) throw InputError(path, "no faces");
    if (all_uvs) m.corner_uvs = std::move(corner_uvs);
    if (all_normals) {
      m.corner_normals = std::move(corner_normals);
      for (Eigen::Vector3f& n : m.corner_normals) n.normalize();
    } else {
      ComputeCornerNormals(&m, 40.0);
    }
  } else {
    throw InputError(path, "unknown mesh format (expected .ply or .obj)");
  }
  if (m.faces.empty()) throw InputError(path, "mesh has no faces");
  return m;
}

PlyData MeshToPly(const TriangleMesh& mesh) {
  PlyData ply;
  ply.vertices = mesh.vertices;
  ply.faces = mesh.faces;
  return ply;
}

}  // namespace mvr
