#pragma once
// The one parallel loop of piezotune (batch runner, tuner columns, identification), on
// TBB: body(i) for i in [0, count) on up to `threads` threads (0: all hardware threads).
// Each index is claimed by exactly one worker; bodies that write only their own result
// slot give results that are bit-identical for any thread count. Calls nest (a tuner
// column runs its batches in ParallelFor too). The first exception a body throws is
// rethrown.

#include <cstddef>
#include <functional>

namespace piezotune {

// The largest thread count any option takes (0 is "all hardware threads"): a sanity bound.
inline constexpr int kMaxThreads = 4096;

// Throws InputError unless 0 <= threads <= kMaxThreads, naming `field`.
void RequireThreads(int threads, const char* field);

void ParallelFor(std::size_t count, int threads, const std::function<void(std::size_t)>& body);

// The number of threads ParallelFor uses for `threads` (0: all hardware threads).
int ResolveThreads(int threads);

}  // namespace piezotune
