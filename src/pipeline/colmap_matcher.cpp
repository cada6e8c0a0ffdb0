#include "mvr/matching/colmap_matcher.h"

#include <sqlite3.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
#include "mvr/features/batch.h"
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

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string Tail(const std::string& path, size_t max_chars = 2000) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  return s.size() > max_chars ? s.substr(s.size() - max_chars) : s;
}

// Runs one COLMAP command, appending its output to log; false (and error set) if it failed.
bool RunStep(const ColmapMatcherOptions& o, const std::string& args, const std::string& log,
             std::string* error, double* seconds = nullptr) {
  const std::string cmd = "QT_QPA_PLATFORM=offscreen " + Quote(o.colmap_path) + " " + args +
                          " >> " + Quote(log) + " 2>&1";
  LogDebug("running {}", cmd);
  Timer t;
  const int rc = std::system(cmd.c_str());
  if (seconds) *seconds = t.ElapsedSeconds();
  if (rc != 0) {
    *error = fmt::format("colmap {} failed (status {}):\n{}", args.substr(0, args.find(' ')), rc,
                         Tail(log));
    return false;
  }
  return true;
}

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

void ColmapMatcherOptions::Check() const {
  MVR_CHECK_OPTION(matcher == "exhaustive" || matcher == "sequential" || matcher == "raw",
                   "colmap.matcher", "must be exhaustive, sequential or raw");
  MVR_CHECK_OPTION(matcher != "raw" || !raw_match_list.empty(), "colmap.raw_match_list",
                   "required for the raw matcher");
  MVR_CHECK_OPTION(num_threads >= 1, "colmap.num_threads", "must be >= 1");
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

ColmapMatcherRun RunColmapMatcher(const std::string& images_dir,
                                  const std::vector<std::string>& names,
                                  const std::vector<FeatureSet>& features,
                                  const std::string& work_dir, const ColmapMatcherOptions& o) {
  namespace fs = std::filesystem;
  o.Check();
  MVR_CHECK(names.size() == features.size());
  ColmapMatcherRun run;
  fs::create_directories(work_dir);
  const std::string db = (fs::path(work_dir) / "database.db").string();
  const std::string log = (fs::path(work_dir) / "colmap.log").string();
  const std::string feat_dir = (fs::path(work_dir) / "features").string();
  fs::remove(db);
  for (size_t i = 0; i < names.size(); ++i) {
    WriteColmapFeatureText((fs::path(feat_dir) / (names[i] + ".txt")).string(), features[i]);
  }
  std::string import = fmt::format(
      "feature_importer --database_path {} --image_path {} --import_path {} "
      "--ImageReader.single_camera 1 --ImageReader.camera_model {}",
      Quote(db), Quote(images_dir), Quote(feat_dir), o.camera_model);
  if (!o.camera_params.empty()) import += " --ImageReader.camera_params " + Quote(o.camera_params);
  if (!RunStep(o, "database_creator --database_path " + Quote(db), log, &run.error) ||
      !RunStep(o, import, log, &run.error)) {
    return run;
  }
  std::string match;
  const std::string common =
      fmt::format("--database_path {} --SiftMatching.use_gpu 0 --SiftMatching.num_threads {}",
                  Quote(db), o.num_threads);
  if (o.matcher == "exhaustive") {
    match = "exhaustive_matcher " + common;
  } else if (o.matcher == "sequential") {
    match = fmt::format("sequential_matcher {} --SequentialMatching.overlap {}", common,
                        o.sequential_overlap);
  } else {
    match = fmt::format("matches_importer {} --match_list_path {} --match_type raw", common,
                        Quote(o.raw_match_list));
  }
  if (!RunStep(o, match, log, &run.error, &run.seconds)) return run;
  run.matches = ReadColmapDatabaseMatches(db, names);
  for (const ImagePairMatches& p : run.matches.pairs) {
    run.num_verified_pairs += p.geometry.config != TwoViewConfig::kDegenerate;
  }
  run.success = true;
  return run;
}

}  // namespace mvr
