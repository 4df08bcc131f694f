#include "piezotune/sim/batch.hpp"

#include <algorithm>
#include <atomic>

#include <tbb/task_arena.h>
#include <tbb/task_group.h>

// ThreadSanitizer cannot see the happens-before edges of Debian's uninstrumented TBB
// (task spawn and wait), so under TSan they are stated explicitly: the caller releases
// before it spawns, each worker acquires before it reads anything and releases after its
// last write, and the caller acquires after the wait. Only the caller spawns tasks (no
// work splitting on workers), so every task object a worker reads was written before the
// caller's release (tasks are built with defer() before any is spawned). Real races between workers stay visible. No effect in other builds.
#if defined(__SANITIZE_THREAD__)
extern "C" void __tsan_acquire(void* address);
extern "C" void __tsan_release(void* address);
#define PIEZOTUNE_TSAN_ACQUIRE(address) __tsan_acquire(address)
#define PIEZOTUNE_TSAN_RELEASE(address) __tsan_release(address)
#else
#define PIEZOTUNE_TSAN_ACQUIRE(address) ((void)(address))
#define PIEZOTUNE_TSAN_RELEASE(address) ((void)(address))
#endif

namespace piezotune {

namespace {
// TSan synchronisation addresses only. File-static, so a worker acquires before it reads
// anything of its task object (the closure below).
char tsan_tasks_written = 0, tsan_work_done = 0;
}  // namespace

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options) {
  std::vector<ScenarioResult> results(scenarios.size());
  const int threads = options.threads > 0 ? options.threads : tbb::info::default_concurrency();
  const int workers = static_cast<int>(std::min<std::size_t>(threads, scenarios.size()));
  // Dynamic scheduling: each worker takes the next unclaimed scenario. Which thread runs
  // a scenario varies; what it computes does not (the scenario owns its state and seed,
  // and writes only results[i]).
  std::atomic<std::size_t> next{0};
  tbb::task_arena arena(std::max(threads, 1));
  arena.execute([&] {
    tbb::task_group group;
    // Build every task first (defer), release, then spawn: the task objects are complete
    // before any worker can see them.
    std::vector<tbb::task_handle> tasks;
    for (int w = 0; w < workers; ++w) {
      tasks.push_back(group.defer([&] {
        PIEZOTUNE_TSAN_ACQUIRE(&tsan_tasks_written);
        for (std::size_t i = next.fetch_add(1); i < scenarios.size(); i = next.fetch_add(1))
          results[i] = SimulateScenario(scenarios[i]);
        PIEZOTUNE_TSAN_RELEASE(&tsan_work_done);
      }));
    }
    PIEZOTUNE_TSAN_RELEASE(&tsan_tasks_written);
    for (auto& task : tasks) group.run(std::move(task));
    group.wait();
  });
  PIEZOTUNE_TSAN_ACQUIRE(&tsan_work_done);
  return results;
}

}  // namespace piezotune
