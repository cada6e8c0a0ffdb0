#include "mvr/io/feature_file.h"

#include <cstring>
#include <sstream>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace {

constexpr char kMagic[8] = {'M', 'V', 'R', 'F', 'E', 'A', 'T', '\0'};

template <typename T>
void Append(std::string* buf, const T& v) {
  buf->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

void WriteFeatureFile(const std::string& path, const FeatureSet& f) {
  MVR_CHECK(f.descriptors.rows() == 0 ||
            static_cast<size_t>(f.descriptors.rows()) == f.keypoints.size());
  std::string buf;
  buf.reserve(64 + f.keypoints.size() * (20 + f.descriptors.cols()));
  buf.append(kMagic, 8);
  Append<uint32_t>(&buf, kFeatureFileVersion);
  Append<uint32_t>(&buf, static_cast<uint32_t>(f.keypoints.size()));
  Append<uint32_t>(&buf, static_cast<uint32_t>(f.descriptors.rows() ? f.descriptors.cols() : 0));
  Append<uint32_t>(&buf, static_cast<uint32_t>(f.image_width));
  Append<uint32_t>(&buf, static_cast<uint32_t>(f.image_height));
  Append<uint32_t>(&buf, static_cast<uint32_t>(f.detector.size()));
  buf.append(f.detector);
  for (const Keypoint& k : f.keypoints) {
    Append(&buf, k.x);
    Append(&buf, k.y);
    Append(&buf, k.scale);
    Append(&buf, k.orientation);
    Append(&buf, k.response);
  }
  buf.append(reinterpret_cast<const char*>(f.descriptors.data()),
             static_cast<size_t>(f.descriptors.size()));
  Append<uint64_t>(&buf, Hasher().Add(buf.data(), buf.size()).Digest());
  WriteStringAtomic(path, buf);
}

FeatureSet ReadFeatureFile(const std::string& path) {
  return ParseFeatureFile(ReadFileToString(path), path);
}

FeatureSet ParseFeatureFile(const std::string& buf, const std::string& path) {
  size_t pos = 0;
  auto need = [&](size_t n, const char* field) {
    if (buf.size() < pos + n) throw InputError(path, 0, field, "file is truncated");
  };
  auto get_u32 = [&](const char* field) {
    need(4, field);
    uint32_t v;
    std::memcpy(&v, buf.data() + pos, 4);
    pos += 4;
    return v;
  };
  need(8, "magic");
  if (std::memcmp(buf.data(), kMagic, 8) != 0) {
    throw InputError(path, 0, "magic", "not an mvrecon feature file");
  }
  pos = 8;
  const uint32_t version = get_u32("version");
  if (version != kFeatureFileVersion) {
    throw InputError(path, 0, "version",
                     "unsupported feature file version " + std::to_string(version) +
                         " (this build reads " + std::to_string(kFeatureFileVersion) + ")");
  }
  FeatureSet f;
  const uint32_t n = get_u32("num_keypoints");
  const uint32_t dim = get_u32("descriptor_length");
  f.image_width = static_cast<int>(get_u32("image_width"));
  f.image_height = static_cast<int>(get_u32("image_height"));
  const uint32_t name_len = get_u32("detector_name_length");
  if (name_len > 256) throw InputError(path, 0, "detector_name_length", "implausible length");
  need(name_len, "detector_name");
  f.detector.assign(buf.data() + pos, name_len);
  pos += name_len;
  const size_t body = static_cast<size_t>(n) * (20 + dim);
  if (buf.size() != pos + body + 8) {
    throw InputError(path, 0, "num_keypoints",
                     "file size does not match " + std::to_string(n) + " keypoints (truncated?)");
  }
  uint64_t stored;
  std::memcpy(&stored, buf.data() + pos + body, 8);
  if (Hasher().Add(buf.data(), pos + body).Digest() != stored) {
    throw InputError(path, 0, "checksum", "checksum mismatch (corrupt file)");
  }
  f.keypoints.resize(n);
  for (Keypoint& k : f.keypoints) {
    std::memcpy(&k.x, buf.data() + pos, 4);
    std::memcpy(&k.y, buf.data() + pos + 4, 4);
    std::memcpy(&k.scale, buf.data() + pos + 8, 4);
    std::memcpy(&k.orientation, buf.data() + pos + 12, 4);
    std::memcpy(&k.response, buf.data() + pos + 16, 4);
    pos += 20;
  }
  f.descriptors.resize(dim ? n : 0, dim);
  // No keypoints: no descriptor data (data() may be null), whatever the length says.
  if (dim && n) std::memcpy(f.descriptors.data(), buf.data() + pos, static_cast<size_t>(n) * dim);
  return f;
}

}  // namespace mvr
