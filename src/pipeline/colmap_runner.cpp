#include "mvr/pipeline/colmap_runner.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
#include "mvr/io/atomic_file.h"
#include "mvr/io/colmap_model.h"

namespace fs = std::filesystem;

namespace mvr {
namespace {

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') {
      q += "'\\''";
    } else {
      q += c;
    }
  }
  return q + "'";
}

std::string Tail(const std::string& path, size_t max_chars) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  return s.size() > max_chars ? s.substr(s.size() - max_chars) : s;
}

// Runs one COLMAP step, appending its output to the log; returns the exit status.
int RunStep(const ColmapOptions& o, const std::string& args, const std::string& log,
            double* seconds) {
  const std::string cmd = "QT_QPA_PLATFORM=offscreen " + Quote(o.colmap_path) + " " + args +
                          " >> " + Quote(log) + " 2>&1";
  {
    std::ofstream l(log, std::ios::app);
    l << "\n$ " << o.colmap_path << " " << args << "\n";
  }
  LogDebug("colmap: {}", args);
  Timer timer;
  const int status = std::system(cmd.c_str());
  *seconds = timer.ElapsedSeconds();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Runs a shell command; returns its exit status and, in *out, what it printed on stdout (without
// the trailing line break).
int CaptureCommand(const std::string& cmd, std::string* out) {
  out->clear();
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) out->append(buffer, n);
  const int status = pclose(pipe);
  while (!out->empty() && (out->back() == '\n' || out->back() == '\r')) out->pop_back();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

constexpr const char* kPycolmapVersion = "4.2.1";

bool ImportsPycolmap42(const std::string& python) {
  std::string out;
  const std::string cmd = Quote(python) +
                          " -c \"import sys, pycolmap; sys.exit(pycolmap.__version__ != '" +
                          kPycolmapVersion + "')\" > /dev/null 2>&1";
  return CaptureCommand(cmd, &out) == 0;
}

}  // namespace

void ColmapOptions::Check() const {
  MVR_CHECK_OPTION(num_threads >= 1, "colmap.num_threads", "must be >= 1");
  MVR_CHECK_OPTION(matcher == "exhaustive" || matcher == "sequential", "colmap.matcher",
                   "must be exhaustive or sequential");
  MVR_CHECK_OPTION(CameraModelIdFromName(camera_model) != CameraModelId::kInvalid,
                   "colmap.camera_model", "unsupported model '" + camera_model + "'");
}

bool ColmapAvailable(const std::string& colmap_path) {
  const std::string cmd =
      "QT_QPA_PLATFORM=offscreen " + Quote(colmap_path) + " help > /dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

ColmapRun RunColmap(const std::string& images_dir, const std::string& work_dir,
                    const ColmapOptions& o) {
  o.Check();
  ColmapRun run;
  fs::create_directories(work_dir);
  const std::string db = (fs::path(work_dir) / "database.db").string();
  const std::string sparse = (fs::path(work_dir) / "sparse").string();
  run.log_path = (fs::path(work_dir) / "colmap.log").string();
  std::error_code ec;
  fs::remove(db, ec);
  fs::remove_all(sparse, ec);
  fs::remove(run.log_path, ec);
  fs::create_directories(sparse);
  const std::string threads = std::to_string(o.num_threads);

  std::string extract = "feature_extractor --database_path " + Quote(db) + " --image_path " +
                        Quote(images_dir) + " --ImageReader.single_camera 1" +
                        " --ImageReader.camera_model " + o.camera_model +
                        " --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads " + threads +
                        " --SiftExtraction.max_num_features " + std::to_string(o.max_num_features);
  if (!o.camera_params.empty()) extract += " --ImageReader.camera_params " + Quote(o.camera_params);
  if (RunStep(o, extract, run.log_path, &run.feature_seconds) != 0) {
    run.error = "colmap feature_extractor failed:\n" + Tail(run.log_path, 2000);
    return run;
  }
  std::string match = o.matcher + "_matcher --database_path " + Quote(db) +
                      " --SiftMatching.use_gpu 0 --SiftMatching.num_threads " + threads;
  if (o.matcher == "sequential") {
    match += " --SequentialMatching.overlap " + std::to_string(o.sequential_overlap);
  }
  if (RunStep(o, match, run.log_path, &run.matching_seconds) != 0) {
    run.error = "colmap " + o.matcher + "_matcher failed:\n" + Tail(run.log_path, 2000);
    return run;
  }
  const std::string refine = o.refine_intrinsics ? "1" : "0";
  const std::string map = "mapper --database_path " + Quote(db) + " --image_path " +
                          Quote(images_dir) + " --output_path " + Quote(sparse) +
                          " --Mapper.num_threads " + threads + " --Mapper.ba_refine_focal_length " +
                          refine + " --Mapper.ba_refine_extra_params " + refine +
                          " --Mapper.ba_refine_principal_point 0";
  if (RunStep(o, map, run.log_path, &run.mapping_seconds) != 0) {
    run.error = "colmap mapper failed:\n" + Tail(run.log_path, 2000);
    return run;
  }
  // COLMAP writes sparse/0, sparse/1, ...: take the model with the most registered images.
  size_t best = 0;
  for (const auto& entry : fs::directory_iterator(sparse)) {
    if (!entry.is_directory() || !IsColmapModelDir(entry.path().string())) continue;
    ++run.num_models;
    try {
      const size_t n = ReadColmapModel(entry.path().string()).NumRegImages();
      if (n > best) {
        best = n;
        run.model_dir = entry.path().string();
      }
    } catch (const Error& e) {
      LogWarning("cannot read COLMAP's model {}: {}", entry.path().string(), e.what());
    }
  }
  if (run.model_dir.empty()) {
    run.error = "colmap mapper produced no model:\n" + Tail(run.log_path, 2000);
    return run;
  }
  run.success = true;
  return run;
}

void Colmap42Options::Check() const {
  settings.Check();
  MVR_CHECK_OPTION(settings.matcher == "exhaustive", "colmap42.matcher",
                   "COLMAP 4.2 runs with exhaustive matching only, got " + settings.matcher);
  MVR_CHECK_OPTION(mapper == "incremental" || mapper == "global", "colmap42.mapper",
                   "must be incremental or global, got '" + mapper + "'");
  MVR_CHECK_OPTION(!python_path.empty(), "colmap42-python", "give the venv's python");
  MVR_CHECK_OPTION(settings.max_num_features >= 1, "colmap42.max_num_features", "must be >= 1");
  MVR_CHECK_OPTION(seed <= static_cast<uint64_t>(std::numeric_limits<int>::max()), "seed",
                   "COLMAP 4.2 takes seeds up to 2^31 - 1");
  MVR_CHECK_OPTION(matches_from.empty() || !features_from.empty(), "colmap42.matches_from",
                   "imported matches need the features they index (features_from)");
}

std::string FindProjectScript(const std::string& name) {
  std::vector<fs::path> tried;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    fs::path d = exe.parent_path();
    for (int up = 0; up < 4 && !d.empty(); ++up) {
      tried.push_back(d / "scripts" / name);
      if (d == d.parent_path()) break;
      d = d.parent_path();
    }
  }
  tried.push_back(fs::current_path(ec) / "scripts" / name);
  for (const fs::path& p : tried) {
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

std::string FindColmap42Python(const std::string& explicit_path, std::string* why) {
  why->clear();
  if (!explicit_path.empty()) {
    if (ImportsPycolmap42(explicit_path)) return explicit_path;
    *why = "--colmap42-python " + explicit_path + " cannot import pycolmap " + kPycolmapVersion;
    return "";
  }
  const std::string setup = FindProjectScript("setup-colmap42.sh");
  if (setup.empty()) {
    *why = "scripts/setup-colmap42.sh not found (give --colmap42-python PATH)";
    return "";
  }
  std::string out;
  if (CaptureCommand("bash " + Quote(setup) + " --check 2>/dev/null", &out) != 0 || out.empty()) {
    *why = "no COLMAP 4.2 venv (run " + setup + ", or give --colmap42-python PATH)";
    return "";
  }
  const std::string python = out.substr(out.find_last_of('\n') + 1);
  if (!ImportsPycolmap42(python)) {
    *why = python + " (from " + setup + ") cannot import pycolmap " + kPycolmapVersion;
    return "";
  }
  return python;
}

ColmapRun RunColmap42(const std::string& images_dir, const std::string& work_dir,
                      const Colmap42Options& o) {
  o.Check();
  ColmapRun run;
  fs::create_directories(work_dir);
  run.log_path = (fs::path(work_dir) / "colmap.log").string();
  const std::string timings_path = (fs::path(work_dir) / "timings.json").string();
  std::error_code ec;
  fs::remove(run.log_path, ec);
  fs::remove(timings_path, ec);
  const std::string script =
      o.script_path.empty() ? FindProjectScript("colmap42.py") : o.script_path;
  if (script.empty() || !fs::is_regular_file(script)) {
    run.error = "scripts/colmap42.py not found next to the mvrecon binary";
    return run;
  }
  const ColmapOptions& s = o.settings;
  std::string args = " --images " + Quote(images_dir) + " --out " + Quote(work_dir) + " --mapper " +
                     o.mapper + " --threads " + std::to_string(s.num_threads) + " --max-features " +
                     std::to_string(s.max_num_features) + " --seed " + std::to_string(o.seed) +
                     " --camera-model " + s.camera_model;
  if (!s.camera_params.empty()) args += " --camera-params " + Quote(s.camera_params);
  if (!o.features_from.empty()) args += " --features-from " + Quote(o.features_from);
  if (!o.matches_from.empty()) args += " --matches-from " + Quote(o.matches_from);
  {
    std::ofstream l(run.log_path, std::ios::app);
    l << "$ " << o.python_path << " " << script << args << "\n";
  }
  LogDebug("colmap 4.2: {}{}", script, args);
  const int status = std::system(
      (Quote(o.python_path) + " " + Quote(script) + args + " >> " + Quote(run.log_path) + " 2>&1")
          .c_str());
  if (!fs::exists(timings_path)) {
    run.error = fmt::format("colmap42.py wrote no timings.json (exit status {}):\n{}",
                            WIFEXITED(status) ? WEXITSTATUS(status) : -1, Tail(run.log_path, 2000));
    return run;
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFileToString(timings_path));
    const nlohmann::json& sec = j.at("seconds");
    run.feature_seconds = sec.at("extraction").get<double>();
    run.matching_seconds = sec.at("matching").get<double>();
    run.mapping_seconds = sec.at("mapping").get<double>();
    run.num_models = j.at("counts").value("num_models", 0);
    run.success = j.at("success").get<bool>();
    run.error = j.at("error").get<std::string>();
    run.model_dir = j.at("model_dir").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    run.success = false;
    run.error = timings_path + ": " + e.what();
    return run;
  }
  if (run.success && !IsColmapModelDir(run.model_dir)) {
    run.success = false;
    run.error = run.model_dir + ": no COLMAP model there";
  }
  if (!run.success) run.error = "COLMAP 4.2 " + o.mapper + ": " + run.error;
  return run;
}

}  // namespace mvr
