#include "piezotune/sim/batch.hpp"

#include <algorithm>
#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <type_traits>

#include "piezotune/error.hpp"
#include "piezotune/internal/sim/lanes_group.hpp"
#include "piezotune/internal/sim/lanes_internal.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/sim/parallel.hpp"

namespace piezotune {

void BatchOptions::Validate() const { RequireThreads(threads, "BatchOptions::threads"); }

namespace {

// Every field of a scenario (its VisitFields lists), into the fingerprint of a batch.
struct FingerprintFields {
  cluster::Hash64& h;
  template <typename T>
  void operator()(const char*, const T& field) {
    Add(field);
  }
  void Add(double v) { h.Add(v); }
  template <typename T>
  requires(std::is_integral_v<T> || std::is_enum_v<T>) void Add(T v) {
    h.Add(static_cast<std::uint64_t>(v));
  }
  void Add(const std::string& text) { h.Add(text); }
  void Add(
      const std::shared_ptr<const CubicSpline>& samples) {  // a csv signal: its extent and peak
    Add(samples != nullptr);
    if (!samples) return;
    h.Add(samples->start());
    h.Add(samples->end());
    h.Add(samples->max_abs());
  }
  template <typename T>
  void Add(const std::optional<T>& v) {
    Add(v.has_value());
    if (v) Add(*v);
  }
  template <typename T>
  void Add(const std::vector<T>& v) {
    Add(v.size());
    for (const T& x : v) Add(x);
  }
  template <HasFields T>
  void Add(const T& v) {
    VisitFields(*this, v);
  }
};

}  // namespace

std::uint64_t ScenarioFingerprint(const Scenario& s) {
  cluster::Hash64 h;
  FingerprintFields{h}.Add(s);
  return h.value;
}

namespace {

// One rank's share of the work, in scalar-run equivalents: a lockstep group of n costs
// about as much as 1 + 0.3 n single runs of its length (docs/scale-out.md has the
// measurement).
double ItemCost(const std::vector<const Scenario*>& item) {
  std::int64_t samples = 0;
  for (const Scenario* s : item) samples = std::max(samples, s->num_samples());
  const double per_sample = item.size() == 1 ? 1.0 : 1.0 + 0.3 * static_cast<double>(item.size());
  return per_sample * static_cast<double>(samples);
}

// Reference tables by lane-group kind (SameLaneGroup decides; the exemplar keeps a csv
// reference's samples alive), the newest kept up to kTableCacheBytes. A table holds what
// the kernel would compute, so a cached one gives the same results as a fresh one.
constexpr std::size_t kTableCacheBytes = std::size_t{64} << 20;
std::shared_ptr<const std::vector<double>> CachedReferenceTable(const Scenario& s) {
  struct Entry {
    Scenario exemplar;
    std::shared_ptr<const std::vector<double>> table;
  };
  static std::mutex mutex;
  static std::deque<Entry> cache;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (const Entry& e : cache)
      if (SameLaneGroup(e.exemplar, s)) return e.table;
  }
  auto table = std::make_shared<const std::vector<double>>(internal::ReferenceTable(s));
  if (table->empty()) return table;  // too long to tabulate: nothing to keep
  const std::lock_guard<std::mutex> lock(mutex);
  cache.push_back({s, table});
  std::size_t bytes = 0;
  for (const Entry& e : cache) bytes += e.table->size() * sizeof(double);
  while (bytes > kTableCacheBytes && cache.size() > 1) {
    bytes -= cache.front().table->size() * sizeof(double);
    cache.pop_front();
  }
  return table;
}

// Fewer items than ranks are split (a group of 8 into two of 4) so that every rank has
// work; then each item goes to one rank, fixed by cost and index (longest first, to the
// least loaded rank, the lower rank on a tie), never by timing. Returns each item's rank.
std::vector<int> SplitAcrossRanks(std::vector<std::vector<const Scenario*>>& items,
                                  std::vector<std::vector<std::size_t>>& slots, int ranks) {
  while (!items.empty() && items.size() < static_cast<std::size_t>(ranks)) {
    std::size_t largest = 0;
    for (std::size_t i = 1; i < items.size(); ++i)
      if (items[i].size() > items[largest].size()) largest = i;
    if (items[largest].size() < 2) break;
    const auto half = static_cast<std::ptrdiff_t>((items[largest].size() + 1) / 2);
    const auto after = static_cast<std::ptrdiff_t>(largest) + 1;
    items.insert(items.begin() + after,
                 std::vector<const Scenario*>(items[largest].begin() + half, items[largest].end()));
    slots.insert(slots.begin() + after,
                 std::vector<std::size_t>(slots[largest].begin() + half, slots[largest].end()));
    items[largest].resize(static_cast<std::size_t>(half));
    slots[largest].resize(static_cast<std::size_t>(half));
  }
  std::vector<int> owner(items.size(), 0);
  std::vector<double> cost(items.size()), load(static_cast<std::size_t>(ranks), 0.0);
  for (std::size_t i = 0; i < items.size(); ++i) cost[i] = ItemCost(items[i]);
  std::vector<std::size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
  for (const std::size_t i : order) {
    const auto least = std::min_element(load.begin(), load.end());
    owner[i] = static_cast<int>(least - load.begin());
    *least += cost[i];
  }
  return owner;
}

// Every rank's results, in its items' order, to every rank (results holds this rank's).
void GatherFromRanks(const std::vector<std::vector<const Scenario*>>& items,
                     const std::vector<std::vector<std::size_t>>& slots,
                     const std::vector<int>& owner, const std::vector<std::size_t>& mine, int ranks,
                     std::vector<ScenarioResult>& results) {
  std::vector<ScenarioResult> part;
  for (const std::size_t i : mine)
    for (const std::size_t slot : slots[i]) part.push_back(results[slot]);
  const std::vector<std::vector<ScenarioResult>> parts = cluster::AllGatherValues(part);
  for (int r = 0; r < ranks; ++r) {
    const std::vector<ScenarioResult>& theirs = parts[static_cast<std::size_t>(r)];
    std::size_t at = 0;
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (owner[i] != r) continue;
      for (const std::size_t slot : slots[i]) {
        if (at == theirs.size())
          throw std::logic_error("RunBatch: a rank sent fewer results than it owns");
        results[slot] = theirs[at++];
      }
    }
    if (at != theirs.size())
      throw std::logic_error("RunBatch: a rank sent more results than it owns");
  }
}

// A multi-rank RunBatch's collectives must come in the same order on every rank, which
// two threads calling at once would not give: such a call is refused.
std::atomic<bool> collective_in_flight{false};

// Work items: lockstep groups of up to `width` compatible scenarios, in order of first
// appearance, and single scenarios (not laneable, or alone in their group), which run
// through SimulateScenario; slots[i] holds each item's scenario indices.
struct WorkItems {
  std::vector<std::vector<const Scenario*>> items;
  std::vector<std::vector<std::size_t>> slots;
};

WorkItems GroupIntoItems(const std::vector<Scenario>& scenarios, int width) {
  WorkItems w;
  if (width <= 1) {
    for (std::size_t i = 0; i < scenarios.size(); ++i) {
      w.items.push_back({&scenarios[i]});
      w.slots.push_back({i});
    }
    return w;
  }
  std::vector<std::size_t> open;  // items still filling, one per group kind
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const Scenario& s = scenarios[i];
    std::size_t item = w.items.size();
    if (Laneable(s)) {
      for (std::size_t j = 0; j < open.size(); ++j) {
        if (SameLaneGroup(*w.items[open[j]].front(), s)) {
          item = open[j];
          if (static_cast<int>(w.items[item].size()) + 1 == width)
            open.erase(open.begin() + static_cast<std::ptrdiff_t>(j));
          break;
        }
      }
      if (item == w.items.size() && width > 1) open.push_back(item);
    }
    if (item == w.items.size()) {
      w.items.emplace_back();
      w.slots.emplace_back();
    }
    w.items[item].push_back(&s);
    w.slots[item].push_back(i);
  }
  return w;
}

// Held from a multi-rank batch's first collective to its last.
struct CollectiveGuard {
  bool held = false;
  ~CollectiveGuard() {
    if (held) collective_in_flight = false;
  }
};

// Each item's rank: on R > 1 ranks (cluster.hpp) every rank holds the same batch (checked
// against rank 0's fingerprint; the grouping depends on the lane width, so the ranks must
// share it too) and runs its share of the items.
std::vector<int> OwnersOfItems(const std::vector<Scenario>& scenarios, int width, WorkItems& w,
                               int ranks, CollectiveGuard& guard) {
  std::vector<int> owner(w.items.size(), 0);
  if (ranks <= 1) return owner;
  if (collective_in_flight.exchange(true))
    throw std::logic_error("RunBatch on several ranks was called from two threads at once");
  guard.held = true;
  cluster::Hash64 fingerprint;
  fingerprint.Add(static_cast<std::uint64_t>(scenarios.size()));
  fingerprint.Add(static_cast<std::uint64_t>(width));
  for (const Scenario& s : scenarios) fingerprint.Add(ScenarioFingerprint(s));
  if (cluster::AgreeOnBatch(fingerprint.value) != fingerprint.value)
    cluster::ThrowDifferentInputs("batch");
  return SplitAcrossRanks(w.items, w.slots, ranks);
}

// This rank's items, on the pool: a group in the lanes, a single scenario alone. Each lane
// group reads its reference from a table (ReferenceTable), shared by every group of its
// kind and kept across calls (the tuner's evaluations repeat the kind).
void RunItems(const WorkItems& w, const std::vector<std::size_t>& mine, const BatchOptions& options,
              std::vector<ScenarioResult>& results) {
  std::vector<std::shared_ptr<const std::vector<double>>> tables(w.items.size());
  for (const std::size_t i : mine)
    if (w.items[i].size() > 1) tables[i] = CachedReferenceTable(*w.items[i].front());
  ParallelFor(mine.size(), options.threads, [&](std::size_t m) {
    const std::size_t i = mine[m];
    const auto& group = w.items[i];
    if (group.size() == 1) {
      results[w.slots[i][0]] = SimulateScenario(*group[0]);
      return;
    }
    ScenarioResult out[internal::kMaxLanes];
    internal::SimulateLanes(group.data(), static_cast<int>(group.size()), out, options.lanes,
                            *tables[i]);
    for (std::size_t l = 0; l < group.size(); ++l) results[w.slots[i][l]] = out[l];
  });
}

}  // namespace

// Every scenario writes only its own results[i], and a lane's result does not depend on
// its group (lanes.hpp), nor on its rank, so results are bit-identical for any thread
// count, width, grouping and rank count; every rank gathers every result.
std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options) {
  options.Validate();
  for (const Scenario& s : scenarios) s.Validate();
  std::vector<ScenarioResult> results(scenarios.size());
  const int width = LaneWidth(options.lanes);
  WorkItems w = GroupIntoItems(scenarios, width);
  const int ranks = cluster::Size();
  CollectiveGuard guard;
  const std::vector<int> owner = OwnersOfItems(scenarios, width, w, ranks, guard);
  const int rank = cluster::Rank();
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < w.items.size(); ++i)
    if (owner[i] == rank) mine.push_back(i);
  RunItems(w, mine, options, results);
  if (ranks > 1) GatherFromRanks(w.items, w.slots, owner, mine, ranks, results);
  return results;
}

}  // namespace piezotune
