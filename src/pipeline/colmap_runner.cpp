#include "mvr/pipeline/colmap_runner.h"

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mvr/core/error.h"
#include "mvr/core/logging.h"
#include "mvr/core/timer.h"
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

}  // namespace mvr
