#include "mvr/pipeline/distributed_run.h"

#include <algorithm>
#include <exception>
#include <filesystem>

#include "mvr/core/error.h"

namespace mvr {

bool DistributedRun::IsResumable(const std::string& rel_path) const {
  return std::find(resumable.begin(), resumable.end(), rel_path) != resumable.end();
}

void RunOnEveryRank(const DistributedRun& run, const std::string& stage,
                    const std::string& parts_dir, const std::function<void()>& work) {
  if (!run.distributed()) {
    work();
    return;
  }
  std::exception_ptr failure;
  try {
    work();
  } catch (...) {
    failure = std::current_exception();
  }
  const bool all_ok = run.communicator->AllTrue(!failure);
  if (failure) std::rethrow_exception(failure);
  if (!all_ok) throw Error(stage + " failed on another rank");
  if (run.is_root() && !parts_dir.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(parts_dir, ec);
  }
}

}  // namespace mvr
