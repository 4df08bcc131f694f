#include "piezotune/sim/batch.hpp"

#include <algorithm>

#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/parallel.hpp"
#include "sim/lanes_internal.hpp"

namespace piezotune {

inline constexpr int kMaxThreads = 4096;  // a sanity bound

void BatchOptions::Validate() const {
  detail::Require(threads >= 0 && threads <= kMaxThreads, "BatchOptions::threads", threads,
          "0 <= threads <= 4096 (0: all hardware threads)");
}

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
  // Groups of one kind (a robust set larger than W) share one tabulated reference.
  std::vector<std::vector<double>> tables;
  std::vector<std::size_t> table_of(items.size(), 0);
  {
    std::vector<std::size_t> first_item;  // per table: the item it was made for
    std::vector<int> uses;
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (items[i].size() < 2) continue;
      std::size_t t = 0;
      while (t < first_item.size() && !SameLaneGroup(*items[first_item[t]].front(), *items[i].front())) ++t;
      if (t == first_item.size()) {
        first_item.push_back(i);
        uses.push_back(0);
      }
      ++uses[t];
      table_of[i] = t + 1;  // 0: no table
    }
    tables.resize(first_item.size() + 1);
    for (std::size_t t = 0; t < first_item.size(); ++t)
      if (uses[t] >= 2) tables[t + 1] = internal::ReferenceTable(*items[first_item[t]].front());
  }
  ParallelFor(items.size(), options.threads, [&](std::size_t i) {
    const auto& group = items[i];
    if (group.size() == 1) {
      results[slots[i][0]] = SimulateScenario(*group[0]);
      return;
    }
    ScenarioResult out[8];
    internal::SimulateLanes(group.data(), static_cast<int>(group.size()), out, options.lanes, tables[table_of[i]]);
    for (std::size_t l = 0; l < group.size(); ++l) results[slots[i][l]] = out[l];
  });
  return results;
}

}  // namespace piezotune
