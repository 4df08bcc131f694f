#pragma once
// Several searches in lockstep (internal to the tuner). NLopt asks for one point at a time
// through a callback, so K searches that should share one simulator batch each run on a
// thread of their own; whenever every unfinished search waits for its next point, the
// waiting points are evaluated together by one call of the batch evaluator, on the thread
// that called RunInLockstep, in search order. A search's answers do not depend on which
// others share its batch (each scenario of a batch is simulated on its own), so every
// search takes the same path as it would alone, and the batches, hence the results, are the
// same whatever the thread, lane or rank count.
//
// The batch evaluator runs on the calling thread only, so the simulator's collectives
// (MPI_THREAD_SERIALIZED) are never reached from a search thread. If it throws, every
// search's pending request fails with LockstepAborted (NLopt callers turn it into a forced
// stop) and RunInLockstep rethrows the evaluator's exception after the searches end.

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <vector>

#include "piezotune/tuning/objective.hpp"

namespace piezotune::internal {

// Thrown inside a search's evaluate call when the batch it waited for was not evaluated.
struct LockstepAborted : std::runtime_error {
  LockstepAborted() : std::runtime_error("lockstep batch aborted") {}
};

using PointEvaluator = std::function<Evaluation(const std::vector<double>& x)>;
using BatchEvaluator =
    std::function<std::vector<Evaluation>(const std::vector<std::vector<double>>& points)>;

// Runs search(k, evaluate) for k in [0, count), each on its own thread; `evaluate` blocks
// until the batch holding its point is evaluated. Returns when every search has returned;
// rethrows the first exception (the evaluator's, else the lowest k's).
void RunInLockstep(std::size_t count,
                   const std::function<void(std::size_t k, const PointEvaluator& evaluate)>& search,
                   const BatchEvaluator& evaluate_batch);

}  // namespace piezotune::internal
