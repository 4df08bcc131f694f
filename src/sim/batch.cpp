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
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/sim/parallel.hpp"
#include "sim/lanes_group.hpp"
#include "sim/lanes_internal.hpp"

namespace piezotune {

void BatchOptions::Validate() const { RequireThreads(threads, "BatchOptions::threads"); }

namespace {

// Every field of a scenario, into the fingerprint of a batch: equal on two ranks only if
// they hold the same batch (same inputs, same candidate gains), which RunBatch checks
// before it splits the work.
void AddScenario(cluster::Hash64& h, const Scenario& s) {
  auto plant = [&](const PlantParameters& p) {
    for (const double v : {p.a, p.b, p.dp, p.A, p.B, p.C, p.U.min, p.U.max}) h.Add(v);
    h.Add(static_cast<std::uint64_t>(p.creep.size()));
    for (const CreepElement& e : p.creep) {
      h.Add(e.tau);
      h.Add(e.k);
    }
  };
  auto signal = [&](const Signal& x) {
    h.Add(x.ToString());
    if (x.samples) {  // a csv signal: its extent and peak (the path is in the text)
      h.Add(x.samples->start());
      h.Add(x.samples->end());
      h.Add(x.samples->max_abs());
    }
  };
  auto flag = [&](auto v) { h.Add(static_cast<std::uint64_t>(v)); };
  plant(s.plant);
  plant(s.model);
  signal(s.reference);
  flag(s.input.has_value());
  if (s.input) signal(*s.input);
  h.Add(s.measurement.quantization);
  h.Add(s.measurement.noise_std);
  flag(s.measurement.delay);
  flag(s.measurement.noise_before_quantization);
  h.Add(s.sample_time);
  h.Add(s.duration.value_or(-1.0));
  const GainSet& g = s.gains;
  for (const double v : {g.beta, g.alpha, g.lambda1, g.lambda2, g.gamma, g.theta_max, g.harmonic_gain}) h.Add(v);
  h.Add(static_cast<std::uint64_t>(g.harmonic_phase.size()));
  for (const double v : g.harmonic_phase) h.Add(v);
  const Variant& v = s.variant;
  flag(v.control_law);
  flag(v.nominal_term);
  flag(v.hysteresis_feedforward);
  flag(v.observer_model);
  flag(v.discretization);
  flag(v.substeps);
  flag(v.delay_compensation);
  h.Add(v.compensated_delay);
  flag(v.harmonics);
  flag(s.mode);
  h.Add(s.seed);
}

// One rank's share of the work, in scalar-run equivalents: a lockstep group of n costs
// about as much as 1 + 0.3 n single runs of its length (measured on AVX-512: 0.7 + 0.28 n
// ms against 0.95 ms for one 10 Hz run; docs/scale-out.md).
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
    items.insert(items.begin() + after, std::vector<const Scenario*>(items[largest].begin() + half, items[largest].end()));
    slots.insert(slots.begin() + after, std::vector<std::size_t>(slots[largest].begin() + half, slots[largest].end()));
    items[largest].resize(static_cast<std::size_t>(half));
    slots[largest].resize(static_cast<std::size_t>(half));
  }
  std::vector<int> owner(items.size(), 0);
  std::vector<double> cost(items.size()), load(static_cast<std::size_t>(ranks), 0.0);
  for (std::size_t i = 0; i < items.size(); ++i) cost[i] = ItemCost(items[i]);
  std::vector<std::size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
  for (const std::size_t i : order) {
    const auto least = std::min_element(load.begin(), load.end());
    owner[i] = static_cast<int>(least - load.begin());
    *least += cost[i];
  }
  return owner;
}

// Every rank's results, in its items' order, to every rank (results holds this rank's).
void GatherFromRanks(const std::vector<std::vector<const Scenario*>>& items,
                     const std::vector<std::vector<std::size_t>>& slots, const std::vector<int>& owner,
                     const std::vector<std::size_t>& mine, int ranks, std::vector<ScenarioResult>& results) {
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
        if (at == theirs.size()) throw std::logic_error("RunBatch: a rank sent fewer results than it owns");
        results[slot] = theirs[at++];
      }
    }
    if (at != theirs.size()) throw std::logic_error("RunBatch: a rank sent more results than it owns");
  }
}

// A multi-rank RunBatch's collectives must come in the same order on every rank, which
// two threads calling at once would not give: such a call is refused.
std::atomic<bool> collective_in_flight{false};

}  // namespace

std::vector<ScenarioResult> RunBatch(const std::vector<Scenario>& scenarios,
                                     const BatchOptions& options) {
  options.Validate();
  for (const Scenario& s : scenarios) s.Validate();
  std::vector<ScenarioResult> results(scenarios.size());
  // Work items: lockstep groups of up to W compatible scenarios, in order of first
  // appearance, and single scenarios (not laneable, or alone in their group), which run
  // through SimulateScenario. Every scenario writes only its own results[i], and a lane's
  // result does not depend on its group (lanes.hpp), so results are bit-identical for
  // any thread count, width and grouping.
  const int width = LaneWidth(options.lanes);
  std::vector<std::vector<const Scenario*>> items;
  std::vector<std::vector<std::size_t>> slots;
  if (width > 1) {
    std::vector<std::size_t> open;  // items still filling, one per group kind
    for (std::size_t i = 0; i < scenarios.size(); ++i) {
      const Scenario& s = scenarios[i];
      std::size_t item = items.size();
      if (Laneable(s)) {
        for (std::size_t j = 0; j < open.size(); ++j) {
          if (SameLaneGroup(*items[open[j]].front(), s)) {
            item = open[j];
            if (static_cast<int>(items[item].size()) + 1 == width) open.erase(open.begin() + static_cast<std::ptrdiff_t>(j));
            break;
          }
        }
        if (item == items.size() && width > 1) open.push_back(item);
      }
      if (item == items.size()) {
        items.emplace_back();
        slots.emplace_back();
      }
      items[item].push_back(&s);
      slots[item].push_back(i);
    }
  } else {
    for (std::size_t i = 0; i < scenarios.size(); ++i) {
      items.push_back({&scenarios[i]});
      slots.push_back({i});
    }
  }
  // On R > 1 ranks (cluster.hpp) every rank holds the same batch (checked against rank
  // 0's fingerprint), runs its share of the items and gathers every result. A scenario's
  // result does not depend on its group or rank, so the results are bit-identical to one
  // rank's.
  const int ranks = cluster::Size();
  struct CollectiveGuard {  // held from the first collective to the last
    bool held = false;
    ~CollectiveGuard() {
      if (held) collective_in_flight = false;
    }
  } guard;
  std::vector<int> owner(items.size(), 0);
  if (ranks > 1) {
    if (collective_in_flight.exchange(true))
      throw std::logic_error("RunBatch on several ranks was called from two threads at once");
    guard.held = true;
    // The grouping depends on the lane width, so the ranks must share it too.
    cluster::Hash64 fingerprint;
    fingerprint.Add(static_cast<std::uint64_t>(scenarios.size()));
    fingerprint.Add(static_cast<std::uint64_t>(width));
    for (const Scenario& s : scenarios) AddScenario(fingerprint, s);
    if (cluster::AgreeOnBatch(fingerprint.value) != fingerprint.value) cluster::ThrowDifferentInputs("batch");
    owner = SplitAcrossRanks(items, slots, ranks);
  }
  const int rank = cluster::Rank();
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < items.size(); ++i)
    if (owner[i] == rank) mine.push_back(i);

  // Each lane group reads its reference from a table (ReferenceTable), shared by every
  // group of its kind and kept across calls (the tuner's evaluations repeat the kind).
  std::vector<std::shared_ptr<const std::vector<double>>> tables(items.size());
  for (const std::size_t i : mine)
    if (items[i].size() > 1) tables[i] = CachedReferenceTable(*items[i].front());
  ParallelFor(mine.size(), options.threads, [&](std::size_t m) {
    const std::size_t i = mine[m];
    const auto& group = items[i];
    if (group.size() == 1) {
      results[slots[i][0]] = SimulateScenario(*group[0]);
      return;
    }
    ScenarioResult out[internal::kMaxLanes];
    internal::SimulateLanes(group.data(), static_cast<int>(group.size()), out, options.lanes, *tables[i]);
    for (std::size_t l = 0; l < group.size(); ++l) results[slots[i][l]] = out[l];
  });
  if (ranks > 1) GatherFromRanks(items, slots, owner, mine, ranks, results);
  return results;
}

}  // namespace piezotune
