#include "mvr/io/colmap_database.h"

#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <Eigen/Core>

#include "mvr/core/error.h"
#include "mvr/io/atomic_file.h"

namespace mvr {
namespace fs = std::filesystem;

int64_t ColmapPairId(image_t image_id1, image_t image_id2) {
  const int64_t a = std::min(image_id1, image_id2), b = std::max(image_id1, image_id2);
  return kColmapMaxNumImages * a + b;
}

namespace {

// One open database; every failure names the file and the statement's table.
class DbWriter {
 public:
  // Opens `file`; errors name `path` (the file it becomes).
  DbWriter(const std::string& file, const std::string& path) : path_(path) {
    if (sqlite3_open_v2(file.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
        SQLITE_OK) {
      const std::string why = db_ != nullptr ? sqlite3_errmsg(db_) : "cannot open";
      throw WriteError(path, why);
    }
  }
  ~DbWriter() {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
    if (db_ != nullptr) sqlite3_close(db_);
  }
  DbWriter(const DbWriter&) = delete;
  DbWriter& operator=(const DbWriter&) = delete;

  void Exec(const std::string& sql, const char* what) {
    char* message = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string why = message != nullptr ? message : "error";
      sqlite3_free(message);
      throw WriteError(path_, std::string(what) + ": " + why);
    }
  }
  // Prepares the insert statement of `table`; the Bind* calls fill it, Step() runs it.
  void Prepare(const std::string& sql, const char* table) {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    table_ = table;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) Fail();
  }
  void BindInt(int col, int64_t v) {
    if (sqlite3_bind_int64(stmt_, col, v) != SQLITE_OK) Fail();
  }
  void BindText(int col, const std::string& v) {
    if (sqlite3_bind_text(stmt_, col, v.c_str(), -1, SQLITE_TRANSIENT) != SQLITE_OK) Fail();
  }
  void BindNull(int col) {
    if (sqlite3_bind_null(stmt_, col) != SQLITE_OK) Fail();
  }
  void BindBlob(int col, const void* data, size_t bytes) {
    // sqlite3_bind_blob with a null pointer binds NULL; an empty matrix is an empty blob.
    static const char kEmpty = 0;
    if (sqlite3_bind_blob(stmt_, col, bytes > 0 ? data : &kEmpty, static_cast<int>(bytes),
                          SQLITE_TRANSIENT) != SQLITE_OK)
      Fail();
  }
  // rows, cols, data at columns col, col + 1, col + 2 (COLMAP's layout of a matrix).
  template <typename Scalar>
  void BindMatrix(int col, const Scalar* data, int64_t rows, int64_t cols) {
    BindInt(col, rows);
    BindInt(col + 1, cols);
    BindBlob(col + 2, data, static_cast<size_t>(rows * cols) * sizeof(Scalar));
  }
  void Step() {
    if (sqlite3_step(stmt_) != SQLITE_DONE) Fail();
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  void Close() {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
    stmt_ = nullptr;
    if (sqlite3_close(db_) != SQLITE_OK) throw WriteError(path_, sqlite3_errmsg(db_));
    db_ = nullptr;
  }

 private:
  [[noreturn]] void Fail() { throw WriteError(path_, table_ + ": " + sqlite3_errmsg(db_)); }

  std::string path_;
  std::string table_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
};

// COLMAP 3.8's tables, column for column (its Database::CreateTables).
const char* kSchema =
    "CREATE TABLE cameras (camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,"
    " model INTEGER NOT NULL, width INTEGER NOT NULL, height INTEGER NOT NULL, params BLOB,"
    " prior_focal_length INTEGER NOT NULL);"
    "CREATE TABLE images (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,"
    " name TEXT NOT NULL UNIQUE, camera_id INTEGER NOT NULL, prior_qw REAL, prior_qx REAL,"
    " prior_qy REAL, prior_qz REAL, prior_tx REAL, prior_ty REAL, prior_tz REAL,"
    " CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),"
    " FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));"
    "CREATE UNIQUE INDEX index_name ON images(name);"
    "CREATE TABLE keypoints (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL,"
    " cols INTEGER NOT NULL, data BLOB,"
    " FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);"
    "CREATE TABLE descriptors (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL,"
    " cols INTEGER NOT NULL, data BLOB,"
    " FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);"
    "CREATE TABLE matches (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL,"
    " cols INTEGER NOT NULL, data BLOB);"
    "CREATE TABLE two_view_geometries (pair_id INTEGER PRIMARY KEY NOT NULL,"
    " rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, config INTEGER NOT NULL,"
    " F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);";

std::vector<uint32_t> MatchesBlob(const FeatureMatches& matches, size_t n1, size_t n2) {
  std::vector<uint32_t> blob;
  blob.reserve(2 * matches.size());
  for (const FeatureMatch& m : matches) {
    MVR_CHECK_MSG(m.idx1 < n1 && m.idx2 < n2, "a match indexes beyond its image's keypoints");
    blob.push_back(m.idx1);
    blob.push_back(m.idx2);
  }
  return blob;
}

void WriteTables(DbWriter& db, const ColmapDatabaseContent& c) {
  std::set<camera_t> camera_ids;
  db.Prepare(
      "INSERT INTO cameras (camera_id, model, width, height, params, prior_focal_length) "
      "VALUES (?, ?, ?, ?, ?, ?)",
      "cameras");
  for (const Camera& cam : c.cameras) {
    MVR_CHECK_MSG(camera_ids.insert(cam.camera_id).second, "two cameras with one id");
    db.BindInt(1, cam.camera_id);
    db.BindInt(2, static_cast<int>(cam.model_id));
    db.BindInt(3, cam.width);
    db.BindInt(4, cam.height);
    db.BindBlob(5, cam.params.data(), cam.params.size() * sizeof(double));
    db.BindInt(6, cam.has_prior_focal_length ? 1 : 0);
    db.Step();
  }

  std::map<image_t, size_t> num_keypoints;
  db.Prepare("INSERT INTO images (image_id, name, camera_id) VALUES (?, ?, ?)", "images");
  for (const ColmapDatabaseImage& im : c.images) {
    MVR_CHECK_MSG(camera_ids.count(im.camera_id) > 0, "an image of an unknown camera");
    db.BindInt(1, im.image_id);
    db.BindText(2, im.name);
    db.BindInt(3, im.camera_id);
    db.Step();
    num_keypoints[im.image_id] = im.features.keypoints.size();
  }

  db.Prepare("INSERT INTO keypoints (image_id, rows, cols, data) VALUES (?, ?, ?, ?)", "keypoints");
  for (const ColmapDatabaseImage& im : c.images) {
    std::vector<float> blob;
    blob.reserve(6 * im.features.keypoints.size());
    for (const Keypoint& k : im.features.keypoints) {
      const float sc = k.scale * std::cos(k.orientation), ss = k.scale * std::sin(k.orientation);
      blob.insert(blob.end(), {k.x, k.y, sc, -ss, ss, sc});
    }
    db.BindInt(1, im.image_id);
    db.BindMatrix(2, blob.data(), static_cast<int64_t>(im.features.keypoints.size()), 6);
    db.Step();
  }

  db.Prepare("INSERT INTO descriptors (image_id, rows, cols, data) VALUES (?, ?, ?, ?)",
             "descriptors");
  for (const ColmapDatabaseImage& im : c.images) {
    const FeatureDescriptors& d = im.features.descriptors;  // row-major uint8, as COLMAP's
    MVR_CHECK_MSG(d.rows() == 0 || static_cast<size_t>(d.rows()) == im.features.keypoints.size(),
                  "descriptors and keypoints of an image differ in number");
    db.BindInt(1, im.image_id);
    db.BindMatrix(2, d.data(), d.rows(), d.cols());
    db.Step();
  }

  auto keypoints_of = [&](image_t id) {
    const auto it = num_keypoints.find(id);
    MVR_CHECK_MSG(it != num_keypoints.end(), "a pair of an unknown image");
    return it->second;
  };
  db.Prepare("INSERT INTO matches (pair_id, rows, cols, data) VALUES (?, ?, ?, ?)", "matches");
  for (const ImagePairMatches& p : c.pairs) {
    MVR_CHECK_MSG(p.image_id1 < p.image_id2, "a pair's first image id must be the smaller");
    const FeatureMatches& raw = p.raw_matches.empty() ? p.geometry.inlier_matches : p.raw_matches;
    const std::vector<uint32_t> blob =
        MatchesBlob(raw, keypoints_of(p.image_id1), keypoints_of(p.image_id2));
    db.BindInt(1, ColmapPairId(p.image_id1, p.image_id2));
    db.BindMatrix(2, blob.data(), static_cast<int64_t>(raw.size()), 2);
    db.Step();
  }

  db.Prepare(
      "INSERT INTO two_view_geometries (pair_id, rows, cols, data, config, F, E, H, qvec, tvec) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
      "two_view_geometries");
  for (const ImagePairMatches& p : c.pairs) {
    const TwoViewGeometry& g = p.geometry;
    const std::vector<uint32_t> blob =
        MatchesBlob(g.inlier_matches, keypoints_of(p.image_id1), keypoints_of(p.image_id2));
    db.BindInt(1, ColmapPairId(p.image_id1, p.image_id2));
    db.BindMatrix(2, blob.data(), static_cast<int64_t>(g.inlier_matches.size()), 2);
    db.BindInt(5, static_cast<int>(g.config));
    if (g.inlier_matches.empty()) {
      // As COLMAP writes a pair without inliers: empty matrices.
      for (int col = 6; col <= 10; ++col) db.BindBlob(col, nullptr, 0);
    } else {
      using RowMajor3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
      const RowMajor3d F = g.F, E = g.E, H = g.H;
      const Eigen::Quaterniond& q = g.cam2_from_cam1.rotation;
      const double qvec[4] = {q.w(), q.x(), q.y(), q.z()};
      const Eigen::Vector3d& t = g.cam2_from_cam1.translation;
      db.BindBlob(6, F.data(), 9 * sizeof(double));
      db.BindBlob(7, E.data(), 9 * sizeof(double));
      db.BindBlob(8, H.data(), 9 * sizeof(double));
      db.BindBlob(9, qvec, sizeof(qvec));
      db.BindBlob(10, t.data(), 3 * sizeof(double));
    }
    db.Step();
  }
}

}  // namespace

void WriteColmapDatabase(const std::string& path, const ColmapDatabaseContent& content) {
  static std::atomic<int> counter{0};
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  const std::string tmp =
      path + ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
  fs::remove(tmp, ec);
  try {
    DbWriter db(tmp, path);
    db.Exec("PRAGMA foreign_keys=ON", "pragma");
    db.Exec(kSchema, "schema");
    db.Exec("BEGIN TRANSACTION", "begin");
    WriteTables(db, content);
    db.Exec("COMMIT", "commit");
    db.Close();
  } catch (...) {
    fs::remove(tmp, ec);
    fs::remove(tmp + "-journal", ec);
    throw;
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw WriteError(path, "cannot move the database into place");
  }
}

}  // namespace mvr
