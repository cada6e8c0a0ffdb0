// The processes of one run: MPI ranks when mvrecon is launched by an MPI launcher (mpirun, srun)
// and built with MPI (MVR_WITH_MPI), else one process. The controllers (pipeline) split their
// units of work over the ranks with the collective calls below and exchange results through the
// workspace's shared file system; the algorithms never see this. <mpi.h> stays in
// communicator.cpp: nothing that includes this header needs MPI to compile.
#pragma once

#include <string>
#include <vector>

namespace mvr {

class Communicator {
 public:
  Communicator() = default;  // one process: rank 0 of 1, every call returns at once
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  bool distributed() const { return size_ > 1; }

  // Collective calls: every rank makes them, in the same order. A rank that waits for the others
  // polls and sleeps rather than spinning (on a loaded machine its core stays with the ranks
  // still working, e.g. rank 0 running the stages after the distributed ones).
  void Barrier() const;
  // Whether `value` is true on every rank.
  bool AllTrue(bool value) const;
  // Rank 0's text, on every rank.
  std::string Broadcast(const std::string& text) const;
  // On rank 0: every rank's text, by rank; on the others: empty.
  std::vector<std::string> Gather(const std::string& text) const;

 private:
  friend class MpiSession;
  int rank_ = 0;
  int size_ = 1;
};

// Whether this process was started by an MPI launcher (its environment says so: Open MPI's
// mpirun, PMIx or PMI launchers such as srun).
bool LaunchedByMpiLauncher();
// The number of processes and this one's rank as the launcher's environment gives them (1 and 0
// when it gives none): what a build without MPI can know of the job it was started in.
int LauncherWorldSize();
int LauncherRank();
// Whether this build has MPI (MVR_WITH_MPI).
bool BuiltWithMpi();

// MPI for the life of the process: initialised when the build has MPI and the process was
// launched by an MPI launcher, finalised when the session goes. Otherwise no MPI call is made and
// world() is one process. One per process, made by main() (MPI allows one initialisation).
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  const Communicator& world() const { return world_; }

 private:
  Communicator world_;
  bool initialized_ = false;
};

}  // namespace mvr
