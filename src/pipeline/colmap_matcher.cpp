#include "mvr/pipeline/colmap_matcher.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
#include "mvr/io/colmap_database.h"
#include "mvr/io/colmap_features.h"

namespace mvr {
namespace {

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

}  // namespace

void ColmapMatcherOptions::Check() const {
  MVR_CHECK_OPTION(matcher == "exhaustive" || matcher == "sequential" || matcher == "raw",
                   "colmap.matcher", "must be exhaustive, sequential or raw");
  MVR_CHECK_OPTION(matcher != "raw" || !raw_match_list.empty(), "colmap.raw_match_list",
                   "required for the raw matcher");
  MVR_CHECK_OPTION(num_threads >= 1, "colmap.num_threads", "must be >= 1");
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
