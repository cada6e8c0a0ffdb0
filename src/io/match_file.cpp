#include "mvr/io/match_file.h"

#include <cstring>
#include <sstream>

#include "mvr/core/error.h"
#include "mvr/core/hash.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace {

constexpr char kMagic[8] = {'M', 'V', 'R', 'M', 'A', 'T', 'C', 'H'};

class Writer {
 public:
  template <typename T>
  void Put(const T& v) {
    buf.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void PutMatrix(const Eigen::Matrix3d& m) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Put<double>(m(r, c));
  }
  void PutMatches(const FeatureMatches& m) {
    Put<uint32_t>(static_cast<uint32_t>(m.size()));
    for (const FeatureMatch& x : m) {
      Put<uint32_t>(x.idx1);
      Put<uint32_t>(x.idx2);
    }
  }
  std::string buf;
};

class Reader {
 public:
  Reader(const std::string& path, const std::string& buf, size_t end)
      : path_(path), buf_(buf), end_(end) {}
  template <typename T>
  T Get(const char* field) {
    if (pos_ + sizeof(T) > end_) Fail(field, "file is truncated");
    T v;
    std::memcpy(&v, buf_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  Eigen::Matrix3d GetMatrix(const char* field) {
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = Get<double>(field);
    return m;
  }
  FeatureMatches GetMatches(const char* field) {
    const uint32_t n = Get<uint32_t>(field);
    if (static_cast<size_t>(n) * 8 > end_ - pos_) Fail(field, "count exceeds the file size");
    FeatureMatches m(n);
    for (FeatureMatch& x : m) {
      x.idx1 = Get<uint32_t>(field);
      x.idx2 = Get<uint32_t>(field);
    }
    return m;
  }
  std::string GetString(const char* field) {
    const uint32_t n = Get<uint32_t>(field);
    if (n > end_ - pos_) Fail(field, "length exceeds the file size");
    std::string s(buf_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  [[noreturn]] void Fail(const std::string& field, const std::string& msg) const {
    throw InputError(path_, 0, field, msg + " (at byte offset " + std::to_string(pos_) + ")");
  }
  size_t remaining() const { return end_ - pos_; }

 private:
  const std::string& path_;
  const std::string& buf_;
  size_t end_;
  size_t pos_ = 8;
};

}  // namespace

void WriteMatchFile(const std::string& path, const MatchSet& m) {
  WriteStringAtomic(path, SerializeMatchFile(m));
}

std::string SerializeMatchFile(const MatchSet& m) {
  Writer w;
  w.buf.append(kMagic, 8);
  w.Put<uint32_t>(kMatchFileVersion);
  w.Put<uint32_t>(static_cast<uint32_t>(m.image_names.size()));
  for (const std::string& name : m.image_names) {
    w.Put<uint32_t>(static_cast<uint32_t>(name.size()));
    w.buf.append(name);
  }
  w.Put<uint64_t>(m.pairs.size());
  for (const ImagePairMatches& p : m.pairs) {
    MVR_CHECK(p.image_id1 < p.image_id2 && p.image_id2 <= m.image_names.size());
    w.Put<uint32_t>(p.image_id1);
    w.Put<uint32_t>(p.image_id2);
    w.PutMatches(p.raw_matches);
    const TwoViewGeometry& g = p.geometry;
    w.Put<int32_t>(static_cast<int32_t>(g.config));
    w.Put<int32_t>(g.num_raw_matches);
    w.PutMatrix(g.F);
    w.PutMatrix(g.E);
    w.PutMatrix(g.H);
    const Eigen::Quaterniond& q = g.cam2_from_cam1.rotation;
    for (double v : {q.w(), q.x(), q.y(), q.z()}) w.Put<double>(v);
    for (int k = 0; k < 3; ++k) w.Put<double>(g.cam2_from_cam1.translation[k]);
    w.Put<double>(g.tri_angle_deg);
    w.PutMatches(g.inlier_matches);
  }
  w.Put<uint64_t>(Hasher().Add(w.buf.data(), w.buf.size()).Digest());
  return std::move(w.buf);
}

MatchSet ReadMatchFile(const std::string& path) {
  return ParseMatchFile(ReadFileToString(path), path);
}

MatchSet ParseMatchFile(const std::string& buf, const std::string& path) {
  if (buf.size() < 8 + 4 + 8 || std::memcmp(buf.data(), kMagic, 8) != 0) {
    throw InputError(path, 0, "magic", "not an mvrecon match file");
  }
  const size_t end = buf.size() - 8;
  uint64_t stored;
  std::memcpy(&stored, buf.data() + end, 8);
  Reader r(path, buf, end);
  const uint32_t version = r.Get<uint32_t>("version");
  if (version != kMatchFileVersion) {
    r.Fail("version", "unsupported match file version " + std::to_string(version));
  }
  if (Hasher().Add(buf.data(), end).Digest() != stored) {
    throw InputError(path, 0, "checksum", "checksum mismatch (corrupt or truncated file)");
  }
  MatchSet m;
  const uint32_t num_images = r.Get<uint32_t>("num_images");
  if (num_images > r.remaining() / 4) r.Fail("num_images", "count exceeds the file size");
  for (uint32_t i = 0; i < num_images; ++i) m.image_names.push_back(r.GetString("image_name"));
  const uint64_t num_pairs = r.Get<uint64_t>("num_pairs");
  if (num_pairs > r.remaining() / 200) r.Fail("num_pairs", "count exceeds the file size");
  m.pairs.resize(num_pairs);
  for (ImagePairMatches& p : m.pairs) {
    p.image_id1 = r.Get<uint32_t>("image_id1");
    p.image_id2 = r.Get<uint32_t>("image_id2");
    if (!(p.image_id1 >= 1 && p.image_id1 < p.image_id2 && p.image_id2 <= num_images)) {
      r.Fail("image_id1, image_id2", "invalid image pair (" + std::to_string(p.image_id1) + ", " +
                                         std::to_string(p.image_id2) + ")");
    }
    p.raw_matches = r.GetMatches("raw_matches");
    TwoViewGeometry& g = p.geometry;
    const int32_t config = r.Get<int32_t>("config");
    if (config < 0 || config > static_cast<int32_t>(TwoViewConfig::kPlanarOrPanoramic)) {
      r.Fail("config", "unknown two-view configuration " + std::to_string(config));
    }
    g.config = static_cast<TwoViewConfig>(config);
    g.num_raw_matches = r.Get<int32_t>("num_raw_matches");
    g.F = r.GetMatrix("F");
    g.E = r.GetMatrix("E");
    g.H = r.GetMatrix("H");
    double q[4];
    for (double& v : q) v = r.Get<double>("cam2_from_cam1");
    g.cam2_from_cam1.rotation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    for (int k = 0; k < 3; ++k) g.cam2_from_cam1.translation[k] = r.Get<double>("cam2_from_cam1");
    g.tri_angle_deg = r.Get<double>("tri_angle_deg");
    g.inlier_matches = r.GetMatches("inlier_matches");
  }
  return m;
}

size_t WriteColmapMatchList(const std::string& path, const MatchSet& m, bool verified) {
  std::ostringstream out;
  size_t written = 0;
  for (const ImagePairMatches& p : m.pairs) {
    const FeatureMatches& list = verified ? p.geometry.inlier_matches : p.raw_matches;
    if (list.empty()) continue;
    if (written > 0) out << '\n';
    out << m.ImageName(p.image_id1) << ' ' << m.ImageName(p.image_id2) << '\n';
    for (const FeatureMatch& x : list) out << x.idx1 << ' ' << x.idx2 << '\n';
    ++written;
  }
  WriteStringAtomic(path, out.str());
  return written;
}

}  // namespace mvr
