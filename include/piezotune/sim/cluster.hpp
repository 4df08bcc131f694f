#pragma once
// The MPI world piezotune runs in (docs/scale-out.md). Every rank runs the same program
// on the same inputs (SPMD); the work that scales, RunBatch, splits each batch's scenarios
// across the ranks by index and gathers every result on every rank, so each rank goes on
// with the same numbers and the outputs do not depend on the number of ranks. Only rank 0
// writes files and prints (AtomicFile, the apps).
//
// A build without MPI (PIEZOTUNE_WITH_MPI=OFF), or a process not started by mpirun or
// srun, is a one-rank world: nothing here calls MPI, and RunBatch runs as it always has.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "piezotune/sim/parallel.hpp"

namespace piezotune::cluster {

// For main(), once: MPI_Init_thread (MPI_THREAD_SERIALIZED) when the process was started
// by an MPI launcher, MPI_Finalize at the end. The launcher is recognised by its
// environment (OMPI_COMM_WORLD_SIZE, PMI_SIZE, PMIX_RANK), so a plain run never starts MPI.
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

int Rank();  // 0 in a one-rank world
int Size();  // 1 in a one-rank world
inline bool IsOutputRank() { return Rank() == 0; }

// Ends the whole job (every rank) with exit code `code`: MPI_Abort, or std::_Exit in a
// one-rank world. For an error on one rank, which the others may never see.
[[noreturn]] void Abort(int code);

// A stop request (tune's SIGINT) must reach every rank at the same point of the work, or
// the ranks would part ways: the app's handler sets `raw`, the tuner polls `agreed`, and
// each multi-rank batch (AgreeOnBatch) sets `agreed` to rank 0's `raw` on every rank.
// Null pointers: no stop flag.
void ShareStop(const std::atomic<bool>* raw, std::atomic<bool>* agreed);

// Collectives. Every rank must call them in the same order (RunBatch calls them one batch
// at a time, never from two threads at once).
// Rank 0's fingerprint of the batch, on every rank; also passes on rank 0's stop request.
std::uint64_t AgreeOnBatch(std::uint64_t fingerprint);
// Every rank's bytes, concatenated in rank order, on every rank; offsets[r] is where rank
// r's part starts (offsets has Size() + 1 entries).
std::vector<unsigned char> AllGather(const std::vector<unsigned char>& mine,
                                     std::vector<std::size_t>& offsets);

// Every rank's values (trivially copyable), by rank, on every rank.
template <class T>
std::vector<std::vector<T>> AllGatherValues(const std::vector<T>& mine) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::vector<unsigned char> bytes(mine.size() * sizeof(T));
  if (!mine.empty()) std::memcpy(bytes.data(), mine.data(), bytes.size());
  std::vector<std::size_t> offsets;
  const std::vector<unsigned char> all = AllGather(bytes, offsets);
  std::vector<std::vector<T>> out(offsets.size() - 1);
  for (std::size_t r = 0; r + 1 < offsets.size(); ++r) {
    const std::size_t n = offsets[r + 1] - offsets[r];
    if (n % sizeof(T) != 0)
      throw std::logic_error("cluster::AllGatherValues: a part of another type");
    out[r].resize(n / sizeof(T));
    if (n > 0) std::memcpy(out[r].data(), all.data() + offsets[r], n);
  }
  return out;
}

// values[i] = f(i) for i in [0, count), on every rank: rank r computes the i with
// i % Size() == r, on `threads` threads (ParallelFor), and the ranks exchange them.
// `fingerprint` hashes what f computes from (Hash64); it is checked against rank 0's
// first, as a batch is, and a rank that differs throws InputError.
template <class T>
std::vector<T> Map(std::size_t count, int threads, const std::function<T(std::size_t)>& f,
                   std::uint64_t fingerprint);

// Map's check that every rank computes the same set.
void AgreeOnMap(std::size_t count, std::uint64_t fingerprint);

// FNV-1a, 64 bits: the fingerprints the ranks compare.
struct Hash64 {
  std::uint64_t value = 14695981039346656037ULL;
  void Bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) value = (value ^ p[i]) * 1099511628211ULL;
  }
  void Add(double v) { Bytes(&v, sizeof v); }
  void Add(std::uint64_t v) { Bytes(&v, sizeof v); }
  void Add(const std::string& text) {
    Add(static_cast<std::uint64_t>(text.size()));
    Bytes(text.data(), text.size());
  }
};

// The InputError of a rank whose fingerprint differs from rank 0's.
[[noreturn]] void ThrowDifferentInputs(const std::string& what);

template <class T>
std::vector<T> Map(std::size_t count, int threads, const std::function<T(std::size_t)>& f,
                   std::uint64_t fingerprint) {
  static_assert(std::is_trivially_copyable_v<T>);
  const auto ranks = static_cast<std::size_t>(Size()), me = static_cast<std::size_t>(Rank());
  if (ranks > 1) AgreeOnMap(count, fingerprint);
  const std::size_t mine = count > me ? (count - me + ranks - 1) / ranks : 0;
  std::vector<T> part(mine);
  ParallelFor(mine, threads, [&](std::size_t k) { part[k] = f(me + k * ranks); });
  if (ranks == 1) return part;
  const std::vector<std::vector<T>> parts = AllGatherValues(part);
  std::vector<T> values(count);
  for (std::size_t r = 0; r < ranks; ++r) {
    const std::size_t theirs = count > r ? (count - r + ranks - 1) / ranks : 0;
    if (parts[r].size() != theirs)
      throw std::logic_error("cluster::Map: rank " + std::to_string(r) +
                             " sent another number of values");
    for (std::size_t k = 0; k < theirs; ++k) values[r + k * ranks] = parts[r][k];
  }
  return values;
}

}  // namespace piezotune::cluster
