// A stage's share of a run over several processes, as its controller needs it: who the processes
// are, the key its outputs are stamped with, and what a killed run of that key left finished.
// The controllers of the distributed stages (features, matching, sparse, stereo) take one and
// split their units of work over the ranks; with no communicator, or one rank, they are the
// one-process program.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "mvr/dist/communicator.h"

namespace mvr {

struct DistributedRun {
  const Communicator* communicator = nullptr;  // null: this process alone
  std::string key;                             // the stage's cache key
  // Outputs (relative to the stage's output folder) that an earlier run of the same key wrote
  // before it was killed: finished units of work a rank may keep (and must then touch).
  std::vector<std::string> resumable;

  bool distributed() const { return communicator && communicator->distributed(); }
  int rank() const { return communicator ? communicator->rank() : 0; }
  int size() const { return communicator ? communicator->size() : 1; }
  bool is_root() const { return rank() == 0; }
  bool IsResumable(const std::string& rel_path) const;
};

// Runs `work` on every rank (a collective call: every rank makes it, whatever fails). Rethrows
// this rank's exception; a rank whose own work went well but another's did not throws Error("STAGE
// failed on another rank"). When every rank succeeded, rank 0 removes `parts_dir` (the units of
// work the ranks exchanged through the file system; "" = none), which a failed run keeps for the
// next one. Without a distributed communicator it is work().
void RunOnEveryRank(const DistributedRun& run, const std::string& stage,
                    const std::string& parts_dir, const std::function<void()>& work);

}  // namespace mvr
