// Reading COLMAP databases (SQLite): the features of its images, and its matches and two-view
// geometries.
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <unordered_map>

#include "mvr/core/error.h"
#include "mvr/io/colmap_database.h"

namespace mvr {
namespace {

struct Db {
  sqlite3* db = nullptr;
  ~Db() {
    if (db != nullptr) sqlite3_close(db);
  }
};
struct Stmt {
  sqlite3_stmt* s = nullptr;
  ~Stmt() {
    if (s != nullptr) sqlite3_finalize(s);
  }
};

TwoViewConfig ConfigFromColmap(int c) {
  if (c >= 0 && c <= 6) return static_cast<TwoViewConfig>(c);  // same numbering as COLMAP's
  if (c == 8) return TwoViewConfig::kUncalibrated;             // MULTIPLE: used by the mapper
  return TwoViewConfig::kDegenerate;                           // WATERMARK (7): rejected
}

FeatureMatches MatchesFromBlob(sqlite3_stmt* s, int rows_col, int cols_col, int data_col,
                               bool swap) {
  FeatureMatches out;
  const int rows = sqlite3_column_int(s, rows_col), cols = sqlite3_column_int(s, cols_col);
  const int bytes = sqlite3_column_bytes(s, data_col);
  if (rows <= 0 || cols != 2 || bytes != rows * 8) return out;
  std::vector<uint32_t> data(static_cast<size_t>(rows) * 2);
  std::memcpy(data.data(), sqlite3_column_blob(s, data_col), bytes);
  for (int r = 0; r < rows; ++r) {
    FeatureMatch m{data[2 * r], data[2 * r + 1]};
    if (swap) std::swap(m.idx1, m.idx2);
    out.push_back(m);
  }
  return out;
}

}  // namespace

std::map<std::string, FeatureSet> ReadColmapDatabaseFeatures(const std::string& path) {
  Db db;
  if (sqlite3_open_v2(path.c_str(), &db.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    throw InputError(path, "cannot open the COLMAP database");
  }
  std::map<int64_t, std::string> names;
  {
    Stmt st;
    if (sqlite3_prepare_v2(db.db, "SELECT image_id, name FROM images", -1, &st.s, nullptr) !=
        SQLITE_OK) {
      throw InputError(path, 0, "images", sqlite3_errmsg(db.db));
    }
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      names[sqlite3_column_int64(st.s, 0)] =
          reinterpret_cast<const char*>(sqlite3_column_text(st.s, 1));
    }
  }
  std::map<std::string, FeatureSet> out;
  {
    Stmt st;
    if (sqlite3_prepare_v2(db.db, "SELECT image_id, rows, cols, data FROM keypoints", -1, &st.s,
                           nullptr) != SQLITE_OK) {
      throw InputError(path, 0, "keypoints", sqlite3_errmsg(db.db));
    }
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      const int64_t id = sqlite3_column_int64(st.s, 0);
      const int rows = sqlite3_column_int(st.s, 1), cols = sqlite3_column_int(st.s, 2);
      const int bytes = sqlite3_column_bytes(st.s, 3);
      if (!names.count(id)) continue;
      if (rows < 0 || (cols != 2 && cols != 4 && cols != 6) ||
          bytes != rows * cols * static_cast<int>(sizeof(float))) {
        throw InputError(path, 0, "keypoints", "bad keypoint blob of image " + names[id]);
      }
      std::vector<float> v(static_cast<size_t>(rows) * cols);
      if (bytes > 0) std::memcpy(v.data(), sqlite3_column_blob(st.s, 3), bytes);
      FeatureSet& f = out[names[id]];
      f.detector = "colmap";
      f.keypoints.resize(rows);
      for (int i = 0; i < rows; ++i) {
        const float* p = v.data() + static_cast<size_t>(i) * cols;
        Keypoint& k = f.keypoints[i];
        k.x = p[0];
        k.y = p[1];
        if (cols == 4) {
          k.scale = p[2];
          k.orientation = p[3];
        } else if (cols == 6) {
          // a11 a12 a21 a22 = scale * [cos -sin; sin cos] for an unskewed keypoint.
          k.scale = 0.5f * (std::hypot(p[2], p[4]) + std::hypot(p[3], p[5]));
          k.orientation = std::atan2(p[4], p[2]);
          if (k.orientation < 0) k.orientation += 6.2831853f;
        }
      }
    }
  }
  {
    Stmt st;
    if (sqlite3_prepare_v2(db.db, "SELECT image_id, rows, cols, data FROM descriptors", -1, &st.s,
                           nullptr) != SQLITE_OK) {
      throw InputError(path, 0, "descriptors", sqlite3_errmsg(db.db));
    }
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      const int64_t id = sqlite3_column_int64(st.s, 0);
      const int rows = sqlite3_column_int(st.s, 1), cols = sqlite3_column_int(st.s, 2);
      const int bytes = sqlite3_column_bytes(st.s, 3);
      if (!names.count(id)) continue;
      if (bytes != rows * cols) {
        throw InputError(path, 0, "descriptors", "bad descriptor blob of image " + names[id]);
      }
      FeatureSet& f = out[names[id]];
      f.descriptors.resize(rows, cols);
      if (bytes > 0) std::memcpy(f.descriptors.data(), sqlite3_column_blob(st.s, 3), bytes);
    }
  }
  return out;
}

MatchSet ReadColmapDatabaseMatches(const std::string& path, const std::vector<std::string>& names) {
  Db db;
  if (sqlite3_open_v2(path.c_str(), &db.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    throw InputError(path, "cannot open the COLMAP database");
  }
  std::unordered_map<std::string, image_t> ours;
  for (size_t i = 0; i < names.size(); ++i) ours[names[i]] = static_cast<image_t>(i + 1);
  std::unordered_map<int64_t, image_t> id_map;  // COLMAP image id -> ours
  {
    Stmt st;
    if (sqlite3_prepare_v2(db.db, "SELECT image_id, name FROM images", -1, &st.s, nullptr) !=
        SQLITE_OK) {
      throw InputError(path, 0, "images", sqlite3_errmsg(db.db));
    }
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      const auto it = ours.find(reinterpret_cast<const char*>(sqlite3_column_text(st.s, 1)));
      if (it != ours.end()) id_map[sqlite3_column_int64(st.s, 0)] = it->second;
    }
  }
  std::map<std::pair<image_t, image_t>, ImagePairMatches> pairs;
  auto pair_of = [&](int64_t pair_id, bool* swap) -> ImagePairMatches* {
    const int64_t a = pair_id / kColmapMaxNumImages, b = pair_id % kColmapMaxNumImages;
    const auto ia = id_map.find(a), ib = id_map.find(b);
    if (ia == id_map.end() || ib == id_map.end()) return nullptr;
    *swap = ia->second > ib->second;
    const image_t i1 = std::min(ia->second, ib->second), i2 = std::max(ia->second, ib->second);
    ImagePairMatches& p = pairs[{i1, i2}];
    p.image_id1 = i1;
    p.image_id2 = i2;
    return &p;
  };
  {
    Stmt st;
    if (sqlite3_prepare_v2(db.db, "SELECT pair_id, rows, cols, data FROM matches", -1, &st.s,
                           nullptr) != SQLITE_OK) {
      throw InputError(path, 0, "matches", sqlite3_errmsg(db.db));
    }
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      bool swap = false;
      ImagePairMatches* p = pair_of(sqlite3_column_int64(st.s, 0), &swap);
      if (!p) continue;
      p->raw_matches = MatchesFromBlob(st.s, 1, 2, 3, swap);
      p->geometry.num_raw_matches = static_cast<int>(p->raw_matches.size());
      p->geometry.config = TwoViewConfig::kDegenerate;
    }
  }
  {
    Stmt st;
    if (sqlite3_prepare_v2(db.db,
                           "SELECT pair_id, rows, cols, data, config, qvec, tvec FROM "
                           "two_view_geometries",
                           -1, &st.s, nullptr) != SQLITE_OK) {
      throw InputError(path, 0, "two_view_geometries", sqlite3_errmsg(db.db));
    }
    while (sqlite3_step(st.s) == SQLITE_ROW) {
      bool swap = false;
      ImagePairMatches* p = pair_of(sqlite3_column_int64(st.s, 0), &swap);
      if (!p) continue;
      TwoViewGeometry& g = p->geometry;
      g.inlier_matches = MatchesFromBlob(st.s, 1, 2, 3, swap);
      g.config = g.inlier_matches.empty() ? TwoViewConfig::kDegenerate
                                          : ConfigFromColmap(sqlite3_column_int(st.s, 4));
      double q[4] = {0, 0, 0, 0}, t[3] = {0, 0, 0};
      if (sqlite3_column_bytes(st.s, 5) == 32) std::memcpy(q, sqlite3_column_blob(st.s, 5), 32);
      if (sqlite3_column_bytes(st.s, 6) == 24) std::memcpy(t, sqlite3_column_blob(st.s, 6), 24);
      Rigid3d pose(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), Eigen::Vector3d(t[0], t[1], t[2]));
      g.cam2_from_cam1 = swap && pose.rotation.norm() > 0 ? pose.Inverse() : pose;
    }
  }
  MatchSet m;
  m.image_names = names;
  for (auto& [key, p] : pairs) m.pairs.push_back(std::move(p));
  return m;
}

}  // namespace mvr
