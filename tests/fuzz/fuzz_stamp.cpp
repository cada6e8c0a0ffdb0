// Stage stamps (OutputDir/stamp.json), read by ReadStageStampFile; the outputs a finished stamp
// records are then checked as the planner checks them (CheckStageOutputs). An unreadable stamp is
// not an error (the stage runs again), so the target looks for crashes and for records that
// point outside the stage's folder.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "mvr/pipeline/stage.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvr::fuzz;
  const std::string dir = ScratchPath("stage");
  std::filesystem::create_directories(dir);
  WriteBytes(dir + "/stamp.json", std::string(reinterpret_cast<const char*>(data), size));
  WriteBytes(dir + "/a.feat", "0123456789");
  const mvr::StageStamp stamp = mvr::ReadStageStampFile(dir);
  for (const mvr::StageOutputRecord& o : stamp.outputs) {
    // The runner removes recorded outputs that a run no longer makes: a record must never lead
    // out of the stage's folder.
    const std::filesystem::path p = std::filesystem::path(o.path);
    bool outside = p.is_absolute() || o.path.empty();
    for (const std::filesystem::path& part : p) outside |= part == "..";
    if (outside) {
      std::fprintf(stderr, "fuzz: stamp output record leads outside the folder: %s\n",
                   o.path.c_str());
      std::abort();
    }
  }
  mvr::CheckStageOutputs(dir, stamp.outputs, ScratchDir());
  return 0;
}
