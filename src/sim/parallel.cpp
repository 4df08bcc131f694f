#include "piezotune/sim/parallel.hpp"

#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <atomic>
#include <vector>

#include "piezotune/model/constraint.hpp"

// ThreadSanitizer cannot see the happens-before edges of Debian's uninstrumented TBB
// (task spawn and wait), so under TSan they are stated explicitly: the caller releases
// before it spawns, each worker acquires before it reads anything and releases after its
// last write, and the caller acquires after the wait. Only the caller spawns tasks (no
// work splitting on workers), so every task object a worker reads was written before the
// caller's release (tasks are built with defer() before any is spawned). Real races
// between workers stay visible. No effect in other builds.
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

void RequireThreads(int threads, const char* field) {
  detail::RequireInRange(threads, 0, kMaxThreads, field, "0: all hardware threads");
}

int ResolveThreads(int threads) { return threads > 0 ? threads : tbb::info::default_concurrency(); }

void ParallelFor(std::size_t count, int threads, const std::function<void(std::size_t)>& body) {
  threads = ResolveThreads(threads);
  const int workers =
      static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads), count));
  if (workers <= 1) {
    for (std::size_t i = 0; i < count; ++i) body(i);
    return;
  }
  // Dynamic scheduling: each worker takes the next unclaimed index. Which thread runs an
  // index varies; what the body computes for it does not.
  std::atomic<std::size_t> next{0};
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::task_group group;
    // Build every task first (defer), release, then spawn: the task objects are complete
    // before any worker can see them.
    std::vector<tbb::task_handle> tasks;
    for (int w = 0; w < workers; ++w) {
      tasks.push_back(group.defer([&] {
        PIEZOTUNE_TSAN_ACQUIRE(&tsan_tasks_written);
        for (std::size_t i = next.fetch_add(1); i < count; i = next.fetch_add(1)) body(i);
        PIEZOTUNE_TSAN_RELEASE(&tsan_work_done);
      }));
    }
    PIEZOTUNE_TSAN_RELEASE(&tsan_tasks_written);
    for (auto& task : tasks) group.run(std::move(task));
    group.wait();
  });
  PIEZOTUNE_TSAN_ACQUIRE(&tsan_work_done);
}

}  // namespace piezotune
