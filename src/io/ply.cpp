#include "mvr/io/ply.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "mvr/core/error.h"
#include "mvr/core/string_util.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace {

enum class PlyType {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64,
  kInvalid
};

PlyType ParseType(const std::string& s) {
  if (s == "char" || s == "int8") return PlyType::kInt8;
  if (s == "uchar" || s == "uint8") return PlyType::kUint8;
  if (s == "short" || s == "int16") return PlyType::kInt16;
  if (s == "ushort" || s == "uint16") return PlyType::kUint16;
  if (s == "int" || s == "int32") return PlyType::kInt32;
  if (s == "uint" || s == "uint32") return PlyType::kUint32;
  if (s == "float" || s == "float32") return PlyType::kFloat32;
  if (s == "double" || s == "float64") return PlyType::kFloat64;
  return PlyType::kInvalid;
}

size_t TypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
    default:
      return 0;
  }
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kInvalid;
  bool is_list = false;
  PlyType count_type = PlyType::kInvalid;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class Encoding { kAscii, kLittle, kBig };

class ValueReader {
 public:
  ValueReader(std::istream& in, Encoding enc, const std::string& path)
      : in_(in), enc_(enc), path_(path) {}

  double Read(PlyType type, const std::string& where) {
    if (enc_ == Encoding::kAscii) {
      std::string token;
      if (!(in_ >> token)) Fail(where, "unexpected end of file");
      double v;
      if (!ParseDouble(token, &v)) Fail(where, "expected a number, got '" + token + "'");
      return v;
    }
    unsigned char buf[8];
    const size_t n = TypeSize(type);
    in_.read(reinterpret_cast<char*>(buf), n);
    if (static_cast<size_t>(in_.gcount()) != n) Fail(where, "unexpected end of file");
    if (enc_ == Encoding::kBig) std::reverse(buf, buf + n);
    switch (type) {
      case PlyType::kInt8:
        return static_cast<int8_t>(buf[0]);
      case PlyType::kUint8:
        return buf[0];
      case PlyType::kInt16: {
        int16_t v;
        std::memcpy(&v, buf, 2);
        return v;
      }
      case PlyType::kUint16: {
        uint16_t v;
        std::memcpy(&v, buf, 2);
        return v;
      }
      case PlyType::kInt32: {
        int32_t v;
        std::memcpy(&v, buf, 4);
        return v;
      }
      case PlyType::kUint32: {
        uint32_t v;
        std::memcpy(&v, buf, 4);
        return v;
      }
      case PlyType::kFloat32: {
        float v;
        std::memcpy(&v, buf, 4);
        return v;
      }
      case PlyType::kFloat64: {
        double v;
        std::memcpy(&v, buf, 8);
        return v;
      }
      default:
        Fail(where, "invalid type");
    }
  }

  [[noreturn]] void Fail(const std::string& where, const std::string& msg) const {
    throw InputError(path_, 0, where, msg);
  }

 private:
  std::istream& in_;
  Encoding enc_;
  const std::string& path_;
};

}  // namespace

PlyData ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open file");
  std::string line;
  int line_no = 0;
  auto next_line = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  auto fail = [&](const std::string& field, const std::string& msg) {
    throw InputError(path, line_no, field, msg);
  };
  if (!next_line() || Trim(line) != "ply")
    fail("magic", "not a PLY file (first line is not 'ply')");
  Encoding enc = Encoding::kAscii;
  bool have_format = false;
  std::vector<PlyElement> elements;
  while (true) {
    if (!next_line()) fail("header", "end of file before end_header");
    const std::vector<std::string> t = Split(line, " \t");
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") break;
    if (t[0] == "format") {
      if (t.size() < 3) fail("format", "expected 'format TYPE VERSION'");
      if (t[1] == "ascii")
        enc = Encoding::kAscii;
      else if (t[1] == "binary_little_endian")
        enc = Encoding::kLittle;
      else if (t[1] == "binary_big_endian")
        enc = Encoding::kBig;
      else
        fail("format", "unknown format '" + t[1] + "'");
      have_format = true;
    } else if (t[0] == "element") {
      uint64_t count = 0;
      if (t.size() < 3 || !ParseUint64(t[2], &count))
        fail("element", "expected 'element NAME COUNT'");
      // One list of vertices and one of faces: a second would replace the first half-way (its
      // vertices without the normals or colours of the first).
      for (const PlyElement& el : elements) {
        if (el.name == t[1] && (el.name == "vertex" || el.name == "face")) {
          fail("element", "a second '" + t[1] + "' element");
        }
      }
      elements.push_back({t[1], count, {}});
    } else if (t[0] == "property") {
      if (elements.empty()) fail("property", "property before any element");
      PlyProperty prop;
      if (t.size() >= 5 && t[1] == "list") {
        prop.is_list = true;
        prop.count_type = ParseType(t[2]);
        prop.type = ParseType(t[3]);
        prop.name = t[4];
        if (prop.count_type == PlyType::kInvalid || prop.type == PlyType::kInvalid) {
          fail("property", "unknown list type");
        }
      } else if (t.size() >= 3) {
        prop.type = ParseType(t[1]);
        prop.name = t[2];
        if (prop.type == PlyType::kInvalid) fail("property", "unknown type '" + t[1] + "'");
      } else {
        fail("property", "expected 'property TYPE NAME'");
      }
      elements.back().properties.push_back(prop);
    } else {
      fail("header", "unknown header keyword '" + t[0] + "'");
    }
  }
  if (!have_format) fail("format", "missing format line");

  // Every element count is checked against the bytes after the header before anything is
  // allocated: a corrupt or hostile header must not make the reader allocate what it claims.
  {
    const auto body_start = in.tellg();
    in.seekg(0, std::ios::end);
    const uint64_t body = static_cast<uint64_t>(in.tellg() - body_start);
    in.seekg(body_start);
    // ASCII: each value takes at least one character and a separator (the last may lack one).
    uint64_t budget = enc == Encoding::kAscii ? body + 1 : body;
    for (const PlyElement& el : elements) {
      uint64_t per = 0;
      for (const PlyProperty& p : el.properties) {
        per += enc == Encoding::kAscii ? 2 : TypeSize(p.is_list ? p.count_type : p.type);
      }
      if (per > 0 && el.count > budget / per) {
        throw InputError(path, line_no, "element " + el.name,
                         "count " + std::to_string(el.count) + " needs at least " +
                             std::to_string(per) + " bytes each, more than the " +
                             std::to_string(body) + " bytes after the header (corrupt file?)");
      }
      budget -= el.count * per;
    }
  }
  PlyData data;
  ValueReader reader(in, enc, path);
  for (const PlyElement& el : elements) {
    const bool is_vertex = el.name == "vertex";
    const bool is_face = el.name == "face";
    int ix = -1, iy = -1, iz = -1, inx = -1, iny = -1, inz = -1, ir = -1, ig = -1, ib = -1,
        iface = -1;
    for (int i = 0; i < static_cast<int>(el.properties.size()); ++i) {
      const std::string& n = el.properties[i].name;
      if (n == "x")
        ix = i;
      else if (n == "y")
        iy = i;
      else if (n == "z")
        iz = i;
      else if (n == "nx")
        inx = i;
      else if (n == "ny")
        iny = i;
      else if (n == "nz")
        inz = i;
      else if (n == "red" || n == "r")
        ir = i;
      else if (n == "green" || n == "g")
        ig = i;
      else if (n == "blue" || n == "b")
        ib = i;
      else if (n == "vertex_indices" || n == "vertex_index")
        iface = i;
    }
    if (is_vertex) {
      if (ix < 0 || iy < 0 || iz < 0) {
        throw InputError(path, 0, "element vertex", "vertices need properties x, y and z");
      }
      if (el.count > (1ull << 31)) throw InputError(path, 0, "element vertex", "too many vertices");
      data.vertices.resize(el.count);
      if (inx >= 0 && iny >= 0 && inz >= 0) data.normals.resize(el.count);
      if (ir >= 0 && ig >= 0 && ib >= 0) data.colors.resize(el.count);
    }
    if (is_face && el.count > (1ull << 31))
      throw InputError(path, 0, "element face", "too many faces");
    // An element without properties has nothing to read, however many it claims (the count
    // check above cannot bound it: it takes no bytes).
    if (el.properties.empty()) continue;
    std::vector<double> values(el.properties.size());
    std::vector<int> list;
    for (uint64_t k = 0; k < el.count; ++k) {
      const std::string where = "element " + el.name + "[" + std::to_string(k) + "]";
      list.clear();
      for (size_t p = 0; p < el.properties.size(); ++p) {
        const PlyProperty& prop = el.properties[p];
        if (prop.is_list) {
          const double count = reader.Read(prop.count_type, where + "." + prop.name);
          // Negated, so that nan fails too.
          if (!(count >= 0 && count <= 1024)) {
            reader.Fail(where + "." + prop.name, "bad list length");
          }
          for (int c = 0; c < static_cast<int>(count); ++c) {
            const double v = reader.Read(prop.type, where + "." + prop.name);
            if (static_cast<int>(p) != iface) continue;
            // Checked before the conversion: a double outside int's range does not convert.
            if (!(v >= 0 && v <= std::numeric_limits<int>::max() && v == std::floor(v))) {
              reader.Fail(where + "." + prop.name,
                          "vertex index " + std::to_string(v) + " is not a vertex");
            }
            list.push_back(static_cast<int>(v));
          }
        } else {
          values[p] = reader.Read(prop.type, where + "." + prop.name);
        }
      }
      if (is_vertex) {
        // One bad vertex cannot be dropped (faces refer to vertices by index), and a mesh or
        // cloud with it scores as nonsense (a volume of nan): the file is refused.
        for (int i : {ix, iy, iz, inx, iny, inz}) {
          if (i >= 0 && !std::isfinite(values[i])) {
            reader.Fail(where + "." + el.properties[i].name,
                        "not a finite number (" + std::to_string(values[i]) + ")");
          }
          // Vertices are kept as float: a double beyond its range would become inf.
          if (i >= 0 && std::abs(values[i]) > std::numeric_limits<float>::max()) {
            reader.Fail(where + "." + el.properties[i].name,
                        "out of the float range (" + std::to_string(values[i]) + ")");
          }
        }
        data.vertices[k] = Eigen::Vector3f(values[ix], values[iy], values[iz]);
        if (data.HasNormals())
          data.normals[k] = Eigen::Vector3f(values[inx], values[iny], values[inz]);
        if (data.HasColors()) {
          for (int c = 0; c < 3; ++c) {
            const int idx = c == 0 ? ir : c == 1 ? ig : ib;
            const bool is_float = el.properties[idx].type == PlyType::kFloat32 ||
                                  el.properties[idx].type == PlyType::kFloat64;
            const double v = is_float ? values[idx] * 255.0 : values[idx];
            data.colors[k][c] =
                static_cast<uint8_t>(std::min(255.0, std::max(0.0, v + (is_float ? 0.5 : 0.0))));
          }
        }
      } else if (is_face && iface >= 0) {
        if (list.size() < 3) reader.Fail(where, "a face needs at least 3 vertices");
        for (size_t i = 1; i + 1 < list.size(); ++i) {
          data.faces.emplace_back(list[0], list[i], list[i + 1]);
        }
      }
    }
  }
  for (size_t f = 0; f < data.faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (data.faces[f][c] < 0 || data.faces[f][c] >= static_cast<int>(data.vertices.size())) {
        throw InputError(path, 0, "element face",
                         "face " + std::to_string(f) + " refers to missing vertex " +
                             std::to_string(data.faces[f][c]));
      }
    }
  }
  return data;
}

void WritePly(const std::string& path, const PlyData& data, PlyFormat format) {
  MVR_CHECK(data.normals.empty() || data.normals.size() == data.vertices.size());
  MVR_CHECK(data.colors.empty() || data.colors.size() == data.vertices.size());
  for (const Eigen::Vector3i& f : data.faces) {
    MVR_CHECK(f.minCoeff() >= 0 && f.maxCoeff() < static_cast<int>(data.vertices.size()));
  }
  const bool binary = format == PlyFormat::kBinaryLittleEndian;
  WriteFileAtomic(path, [&](std::ostream& out) {
    out << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n";
    out << "comment written by mvrecon\n";
    out << "element vertex " << data.vertices.size() << "\n";
    out << "property float x\nproperty float y\nproperty float z\n";
    if (data.HasNormals()) out << "property float nx\nproperty float ny\nproperty float nz\n";
    if (data.HasColors()) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (!data.faces.empty()) {
      out << "element face " << data.faces.size() << "\n";
      out << "property list uchar int vertex_indices\n";
    }
    out << "end_header\n";
    if (binary) {
      std::vector<char> buf;
      auto put = [&](const void* p, size_t n) {
        const char* c = static_cast<const char*>(p);
        buf.insert(buf.end(), c, c + n);
      };
      for (size_t i = 0; i < data.vertices.size(); ++i) {
        put(data.vertices[i].data(), 12);
        if (data.HasNormals()) put(data.normals[i].data(), 12);
        if (data.HasColors()) put(data.colors[i].data(), 3);
        if (buf.size() > (1 << 20)) {
          out.write(buf.data(), buf.size());
          buf.clear();
        }
      }
      for (const Eigen::Vector3i& f : data.faces) {
        const uint8_t three = 3;
        put(&three, 1);
        put(f.data(), 12);
        if (buf.size() > (1 << 20)) {
          out.write(buf.data(), buf.size());
          buf.clear();
        }
      }
      out.write(buf.data(), buf.size());
    } else {
      out.precision(9);  // enough digits for every float to read back exactly
      for (size_t i = 0; i < data.vertices.size(); ++i) {
        out << data.vertices[i].x() << " " << data.vertices[i].y() << " " << data.vertices[i].z();
        if (data.HasNormals()) {
          out << " " << data.normals[i].x() << " " << data.normals[i].y() << " "
              << data.normals[i].z();
        }
        if (data.HasColors()) {
          out << " " << int(data.colors[i][0]) << " " << int(data.colors[i][1]) << " "
              << int(data.colors[i][2]);
        }
        out << "\n";
      }
      for (const Eigen::Vector3i& f : data.faces)
        out << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
    }
  });
}

}  // namespace mvr
