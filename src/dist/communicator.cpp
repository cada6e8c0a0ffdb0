#include "mvr/dist/communicator.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <initializer_list>
#include <thread>

#include "mvr/core/error.h"

#ifdef MVR_WITH_MPI
// The C API only: Open MPI's (deprecated) C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace mvr {

bool LaunchedByMpiLauncher() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

namespace {

int FirstIntegerOf(std::initializer_list<const char*> variables, int fallback) {
  for (const char* v : variables) {
    if (const char* value = std::getenv(v)) {
      char* end = nullptr;
      const long n = std::strtol(value, &end, 10);
      if (end != value && *end == '\0' && n >= 0) return static_cast<int>(n);
    }
  }
  return fallback;
}

}  // namespace

int LauncherWorldSize() {
  return std::max(1,
                  FirstIntegerOf({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"}, 1));
}

int LauncherRank() {
  return FirstIntegerOf({"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "SLURM_PROCID"}, 0);
}

#ifdef MVR_WITH_MPI

bool BuiltWithMpi() {
  return true;
}

namespace {

void Check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw Error(std::string("MPI: ") + what + " failed: " + std::string(text, len));
}

// Completes a non-blocking collective: a few quick polls, then polls with growing sleeps (up to
// 5 ms), so that a rank waiting for a long stage of another costs no CPU.
void Wait(MPI_Request* request, const char* what) {
  int done = 0;
  for (int i = 0; !done; ++i) {
    Check(MPI_Test(request, &done, MPI_STATUS_IGNORE), what);
    if (done) break;
    if (i > 100) std::this_thread::sleep_for(std::chrono::microseconds(i > 1000 ? 5000 : 200));
  }
}

}  // namespace

void Communicator::Barrier() const {
  if (size_ == 1) return;
  MPI_Request r;
  Check(MPI_Ibarrier(MPI_COMM_WORLD, &r), "barrier");
  Wait(&r, "barrier");
}

bool Communicator::AllTrue(bool value) const {
  if (size_ == 1) return value;
  int in = value ? 1 : 0, out = 0;
  MPI_Request r;
  Check(MPI_Iallreduce(&in, &out, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD, &r), "allreduce");
  Wait(&r, "allreduce");
  return out != 0;
}

std::string Communicator::Broadcast(const std::string& text) const {
  if (size_ == 1) return text;
  uint64_t n = text.size();
  MPI_Request r;
  Check(MPI_Ibcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &r), "broadcast");
  Wait(&r, "broadcast");
  std::string out = rank_ == 0 ? text : std::string(n, '\0');
  if (n > 0) {
    Check(MPI_Ibcast(out.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD, &r),
          "broadcast");
    Wait(&r, "broadcast");
  }
  return out;
}

std::vector<std::string> Communicator::Gather(const std::string& text) const {
  if (size_ == 1) return {text};
  int n = static_cast<int>(text.size());
  std::vector<int> sizes(rank_ == 0 ? size_ : 0);
  MPI_Request r;
  Check(MPI_Igather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD, &r), "gather");
  Wait(&r, "gather");
  std::vector<int> offsets(sizes.size(), 0);
  int total = 0;
  for (size_t i = 0; i < sizes.size(); ++i) {
    offsets[i] = total;
    total += sizes[i];
  }
  std::string all(total, '\0');
  Check(MPI_Igatherv(text.data(), n, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR,
                     0, MPI_COMM_WORLD, &r),
        "gather");
  Wait(&r, "gather");
  std::vector<std::string> out;
  for (size_t i = 0; i < sizes.size(); ++i) out.push_back(all.substr(offsets[i], sizes[i]));
  return out;
}

MpiSession::MpiSession(int* argc, char*** argv) {
  if (!LaunchedByMpiLauncher()) return;
  // Only the main thread calls MPI (the worker threads of a stage never do).
  int provided = 0;
  Check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "init");
  initialized_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &world_.rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &world_.size_);
}

MpiSession::~MpiSession() {
  if (initialized_) MPI_Finalize();
}

#else  // one process

bool BuiltWithMpi() {
  return false;
}
void Communicator::Barrier() const {}
bool Communicator::AllTrue(bool value) const {
  return value;
}
std::string Communicator::Broadcast(const std::string& text) const {
  return text;
}
std::vector<std::string> Communicator::Gather(const std::string& text) const {
  return {text};
}
MpiSession::MpiSession(int*, char***) {}
MpiSession::~MpiSession() = default;

#endif

}  // namespace mvr
