// Reads features from a COLMAP 3.8 database (SQLite): tables images, keypoints, descriptors.
#include <sqlite3.h>

#include <cmath>
#include <cstring>

#include "mvr/core/error.h"
#include "mvr/features/colmap_database.h"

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

}  // namespace mvr
