#include "piezotune/sim/cluster.hpp"

#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

#include "piezotune/error.hpp"
#include "piezotune/sim/parallel.hpp"

#if defined(PIEZOTUNE_WITH_MPI)
#include <mpi.h>
#endif

namespace piezotune::cluster {

namespace {
int rank = 0, size = 1;
bool started = false;  // MPI_Init_thread was called by this process's Session
const std::atomic<bool>* stop_raw = nullptr;
std::atomic<bool>* stop_agreed = nullptr;

#if defined(PIEZOTUNE_WITH_MPI)
bool LaunchedByMpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(name) != nullptr) return true;
  return false;
}

void Check(int code, const char* what) {
  if (code != MPI_SUCCESS)
    throw std::runtime_error(std::string("MPI: ") + what + " failed (code " + std::to_string(code) +
                             ")");
}
#endif
}  // namespace

Session::Session(int* argc, char*** argv) {
#if defined(PIEZOTUNE_WITH_MPI)
  if (!LaunchedByMpi()) return;
  int provided = 0;
  Check(MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided), "MPI_Init_thread");
  started = true;
  if (provided < MPI_THREAD_SERIALIZED) {
    MPI_Finalize();
    started = false;
    throw std::runtime_error("MPI: the library gives no MPI_THREAD_SERIALIZED support");
  }
  Check(MPI_Comm_rank(MPI_COMM_WORLD, &rank), "MPI_Comm_rank");
  Check(MPI_Comm_size(MPI_COMM_WORLD, &size), "MPI_Comm_size");
#else
  (void)argc;
  (void)argv;
#endif
}

Session::~Session() {
#if defined(PIEZOTUNE_WITH_MPI)
  if (started) MPI_Finalize();
#endif
}

int Rank() { return rank; }
int Size() { return size; }

void Abort(int code) {
#if defined(PIEZOTUNE_WITH_MPI)
  if (started) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::_Exit(code);
}

void ShareStop(const std::atomic<bool>* raw, std::atomic<bool>* agreed) {
  stop_raw = raw;
  stop_agreed = agreed;
}

std::uint64_t AgreeOnBatch(std::uint64_t fingerprint) {
  std::uint64_t values[2] = {fingerprint, stop_raw && stop_raw->load() ? 1U : 0U};
#if defined(PIEZOTUNE_WITH_MPI)
  if (size > 1) Check(MPI_Bcast(values, 2, MPI_UINT64_T, 0, MPI_COMM_WORLD), "MPI_Bcast");
#endif
  if (stop_agreed && values[1] != 0) stop_agreed->store(true);
  return values[0];
}

std::vector<unsigned char> AllGather(const std::vector<unsigned char>& mine,
                                     std::vector<std::size_t>& offsets) {
  offsets.assign(static_cast<std::size_t>(size) + 1, 0);
  if (size == 1) {
    offsets[1] = mine.size();
    return mine;
  }
#if defined(PIEZOTUNE_WITH_MPI)
  if (mine.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw std::runtime_error("MPI: a rank's part of a batch exceeds 2 GB");
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size)),
      displacements(static_cast<std::size_t>(size));
  Check(MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD),
        "MPI_Allgather");
  std::size_t total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[static_cast<std::size_t>(r)] = total;
    displacements[static_cast<std::size_t>(r)] = static_cast<int>(total);
    total += static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]);
    if (total > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw std::runtime_error("MPI: a gathered batch exceeds 2 GB");
  }
  offsets.back() = total;
  std::vector<unsigned char> all(total);
  Check(MPI_Allgatherv(mine.data(), count, MPI_UNSIGNED_CHAR, all.data(), counts.data(),
                       displacements.data(), MPI_UNSIGNED_CHAR, MPI_COMM_WORLD),
        "MPI_Allgatherv");
  return all;
#else
  return mine;
#endif
}

void ThrowDifferentInputs(const std::string& what) {
  throw InputError(
      "rank " + std::to_string(rank) + " holds another " + what +
      " than rank 0: the ranks read different inputs (every rank must see the same files) or "
      "run another SIMD lane width (PIEZOTUNE_LANES, or a CPU without AVX2 among them: set "
      "PIEZOTUNE_LANES=sse2 on every rank)");
}

void AgreeOnMap(std::size_t count, std::uint64_t fingerprint) {
  Hash64 check;
  check.Add(fingerprint);
  check.Add(static_cast<std::uint64_t>(count));
  if (AgreeOnBatch(check.value) != check.value) ThrowDifferentInputs("set of values to compute");
}

}  // namespace piezotune::cluster
