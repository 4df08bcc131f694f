#pragma once
// The stop signals of a long command (tune): SIGINT and SIGTERM (Slurm's end of an
// allocation), and SIGUSR1, which mpirun passes on to every rank. While a StopOnSignal
// lives, the first of them sets flag(), which the tuner polls before each objective
// evaluation, and a second ends the program at once. One process: the flag the handler
// sets. Several MPI ranks: a flag that takes rank 0's request at each batch
// (cluster::ShareStop), so that every rank stops at the same point.
#include <atomic>

namespace piezotune::app {

class StopOnSignal {
 public:
  StopOnSignal();
  ~StopOnSignal();
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;
  std::atomic<bool>& flag();
};

}  // namespace piezotune::app
