// The start of identify's output-error fit: automatic (ARMAX or the paper's dynamics,
// hysteresis by variable projection on a grid, creep) or from --model.
#include "piezotune/internal/identification/start.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <numeric>
#include <set>

#include "piezotune/error.hpp"
#include "piezotune/identification/parameterization.hpp"
#include "piezotune/internal/identification/output_error_fit.hpp"
#include "piezotune/model/bouc_wen.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/parallel.hpp"

namespace piezotune::identification {

namespace {

constexpr double kCreepStartGain = 0.05;  // k_i start as a fraction of dp [-]
// Creep time constants start at a third of the longest record, then a decade apart each.
constexpr double kCreepStartFraction = 1.0 / 3.0;
constexpr double kMinCreepStart = 1e-6;  // [s], floor for the record length above
constexpr double kMinHalfRange = 1e-12;  // [V], a constant input still gives a finite grid
// Hysteresis start grid: B times the input half-range (B*U: the paper's 2.6 at 10 V)
// and C/B; together they span narrow to wide and fat to thin loops.
constexpr std::array<double, 5> kGridBTimesHalfRange = {0.3, 1.0, 2.5, 5.0, 10.0};
constexpr std::array<double, 3> kGridCOverB = {-0.5, 0.0, 0.5};
// Relative pivot below which the start's least-squares columns count as dependent.
constexpr double kStartRankThreshold = 1e-8;

double HalfRange(std::span<const Record> records, const VoltageRange& saturation) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Record& r : records)
    for (double u : r.u) {
      const double v = saturation.clamp(u);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  return std::max(0.5 * (hi - lo), kMinHalfRange);
}

// Which of dp, A and the record offsets the start's least-squares fit estimates.
struct StartUnknowns {
  bool dp_free = false, a_free = false;
  std::vector<int> offset_free;  // records whose offset is free
  int columns() const {
    return (dp_free ? 1 : 0) + (a_free ? 1 : 0) + static_cast<int>(offset_free.size());
  }
};

StartUnknowns StartUnknownsOf(const std::vector<bool>& free, const PlantParameters& p,
                              std::size_t num_records) {
  StartUnknowns unknowns;
  unknowns.dp_free = free[2];
  unknowns.a_free = free[3];
  const std::size_t plant_size = 6 + 2 * p.creep.size();
  for (std::size_t r = 0; r < num_records; ++r)
    if (free[plant_size + 2 * r]) unknowns.offset_free.push_back(static_cast<int>(r));
  return unknowns;
}

// Each record's input v and the linear dynamics' response L[v] to it (dp = 1, no
// hysteresis, no creep).
struct LinearResponses {
  PlantCoefficients<double> linear;
  std::vector<std::vector<double>> v, lv;
  std::size_t total = 0;  // samples over all records
};

LinearResponses LinearResponsesOf(std::span<const Record> records, const PlantParameters& p) {
  LinearResponses out{PlantCoefficients<double>::FromParameters(p),
                      std::vector<std::vector<double>>(records.size()),
                      std::vector<std::vector<double>>(records.size())};
  out.linear.num_creep = 0;
  out.linear.dp = 1.0;
  out.linear.A = 0.0;
  for (std::size_t r = 0; r < records.size(); ++r) {
    out.v[r] = PlantInput(records[r], p.U, 0);
    out.lv[r].reserve(out.v[r].size());
    ModelDeflection(out.linear, records[r].sample_time, records[r].intersample, out.v[r], 0.0,
                    std::back_inserter(out.lv[r]));
    out.total += out.v[r].size();
  }
  return out;
}

// The (B, C) points to try: the free ones on the grid, the held ones as they are.
std::vector<std::pair<double, double>> StartGrid(std::span<const Record> records,
                                                 const PlantParameters& p, bool b_free,
                                                 bool c_free) {
  std::vector<std::pair<double, double>> grid;
  const double half = HalfRange(records, p.U);
  if (b_free && c_free) {
    for (double bu : kGridBTimesHalfRange)
      for (double cb : kGridCOverB) grid.emplace_back(bu / half, cb * bu / half);
  } else if (b_free) {
    for (double bu : kGridBTimesHalfRange)
      if (bu / half > std::abs(p.C)) grid.emplace_back(bu / half, p.C);
  } else if (c_free) {
    for (double cb : kGridCOverB) grid.emplace_back(p.B, cb * p.B);
  }
  if (grid.empty()) grid.emplace_back(p.B, p.C);
  return grid;
}

struct GridFit {
  bool usable = false;  // full rank, dp > 0 and A > 0 where free, finite SSR
  double ssr = std::numeric_limits<double>::infinity();
  Eigen::VectorXd solution;  // the free ones of dp, A, then the free offsets
};

// y = dp L[v] - A L[g] + offset by linear least squares at one (B, C) point.
GridFit FitGridPoint(std::span<const Record> records, const LinearResponses& responses,
                     const StartUnknowns& unknowns, const PlantParameters& p,
                     std::pair<double, double> point) {
  const auto [B, C] = point;
  const int columns = unknowns.columns();
  const std::vector<int>& offset_free = unknowns.offset_free;
  PlantCoefficients<double> hysteretic = responses.linear;
  hysteretic.A = 1.0;
  hysteretic.B = B;
  hysteretic.C = C;
  Eigen::MatrixXd m(responses.total, std::max(columns, 1));
  Eigen::VectorXd rhs(responses.total);
  m.setZero();
  std::size_t row = 0;
  for (std::size_t r = 0; r < records.size(); ++r) {
    const std::vector<double>& v = responses.v[r];
    const std::vector<double>& lv = responses.lv[r];
    std::vector<double> lvg;
    lvg.reserve(v.size());
    ModelDeflection(hysteretic, records[r].sample_time, records[r].intersample, v, 0.0,
                    std::back_inserter(lvg));
    const auto offset_column =
        std::find(offset_free.begin(), offset_free.end(), static_cast<int>(r));
    for (std::size_t k = 0; k < v.size(); ++k, ++row) {
      const double lg = lv[k] - lvg[k];  // L[g]
      int col = 0;
      rhs(row) = records[r].y[k];
      if (unknowns.dp_free)
        m(row, col++) = lv[k];
      else
        rhs(row) -= p.dp * lv[k];
      if (unknowns.a_free)
        m(row, col++) = -lg;
      else
        rhs(row) += p.A * lg;
      if (offset_column != offset_free.end())
        m(row, col + static_cast<int>(offset_column - offset_free.begin())) = 1.0;
    }
  }
  Eigen::VectorXd solution = Eigen::VectorXd::Zero(std::max(columns, 1));
  if (columns > 0) {
    // A rank-deficient grid point (a lone step makes L[v] and L[g] proportional) says
    // nothing about dp and A: skip it rather than start from a basic solution.
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(m);
    qr.setThreshold(kStartRankThreshold);
    if (qr.rank() < columns) return {};
    solution = qr.solve(rhs);
  }
  const double ssr = (rhs - m * solution).squaredNorm();
  int col = 0;
  const bool dp_ok = !unknowns.dp_free || solution(col++) > 0.0;
  const bool a_ok = !unknowns.a_free || solution(col++) > 0.0;
  return {dp_ok && a_ok && std::isfinite(ssr), ssr, std::move(solution)};
}

// The best usable grid point in grid order (the first of equals): the same start on any
// thread count. None when no point is usable.
std::optional<std::size_t> BestGridPoint(const std::vector<GridFit>& fits) {
  double best_ssr = std::numeric_limits<double>::infinity();
  std::optional<std::size_t> best;
  for (std::size_t g = 0; g < fits.size(); ++g) {
    if (!fits[g].usable || !(fits[g].ssr < best_ssr)) continue;
    best_ssr = fits[g].ssr;
    best = g;
  }
  return best;
}

// Without a usable grid point, at least the level: dp from a linear static fit, A in the
// paper's ratio.
void LevelStart(std::span<const Record> records, const LinearResponses& responses,
                const StartUnknowns& unknowns, PlantParameters& p) {
  double num = 0.0, den = 0.0;
  for (std::size_t r = 0; r < records.size(); ++r) {
    const std::vector<double>& lv = responses.lv[r];
    for (std::size_t k = 0; k < responses.v[r].size(); ++k) {
      num += (records[r].y[k] - records[r].y[0]) * (lv[k] - lv[0]);
      den += (lv[k] - lv[0]) * (lv[k] - lv[0]);
    }
  }
  const double gain = den > 0.0 ? num / den : 0.0;  // dp - A (paper: A/dp = 0.45)
  const PlantParameters paper;
  if (gain > 0.0 && unknowns.dp_free && unknowns.a_free) {
    p.dp = gain / (1.0 - paper.A / paper.dp);
    p.A = p.dp * paper.A / paper.dp;
  }
}

// The hysteresis and offset start by variable projection on a (B, C) grid (header).
void HysteresisStart(std::span<const Record> records, const std::vector<bool>& free, int threads,
                     Start& start) {
  PlantParameters& p = start.plant;
  const StartUnknowns unknowns = StartUnknownsOf(free, p, records.size());
  const LinearResponses responses = LinearResponsesOf(records, p);
  const std::vector<std::pair<double, double>> grid = StartGrid(records, p, free[4], free[5]);
  std::vector<GridFit> fits(grid.size());
  ParallelFor(grid.size(), threads, [&](std::size_t g) {
    fits[g] = FitGridPoint(records, responses, unknowns, p, grid[g]);
  });
  const std::optional<std::size_t> best = BestGridPoint(fits);
  if (!best) {
    start.description +=
        "; hysteresis start: no grid point gave independent dp, A > 0, kept the seed paper's";
    if (unknowns.dp_free || unknowns.a_free) LevelStart(records, responses, unknowns, p);
    return;
  }
  const Eigen::VectorXd& solution = fits[*best].solution;
  int col = 0;
  if (unknowns.dp_free) p.dp = solution(col++);
  if (unknowns.a_free) p.A = solution(col++);
  p.B = grid[*best].first;
  p.C = grid[*best].second;
  for (std::size_t i = 0; i < unknowns.offset_free.size(); ++i)
    start.states[unknowns.offset_free[i]].offset = solution(col + i);
  start.description +=
      "; hysteresis start: linear least squares on a (B, C) grid, B = " + FormatNumber(p.B) +
      " 1/V, C = " + FormatNumber(p.C) + " 1/V";
}

}  // namespace

double Spread(const std::vector<double>& y) {
  double mean = 0.0;
  for (double v : y) mean += v;
  mean /= static_cast<double>(y.size());
  double s = 0.0;
  for (double v : y) s += (v - mean) * (v - mean);
  return std::sqrt(s / static_cast<double>(y.size()));
}

Start AutomaticStart(std::span<const Record> records, const IdentificationOptions& o,
                     const std::vector<bool>& free) {
  Start start;
  PlantParameters& p = start.plant;  // the seed paper's values
  start.states.assign(records.size(), RecordState{});
  start.description = "automatic";
  if (free[0] || free[1]) {
    std::size_t fastest = 0;
    for (std::size_t r = 1; r < records.size(); ++r)
      if (records[r].sample_time < records[fastest].sample_time) fastest = r;
    std::string why;
    try {
      ArmaxResult armax = FitArmax(records.subspan(fastest, 1), ArmaxOrders{});
      const ContinuousDynamics& c = armax.continuous;
      if (!c.valid)
        why = c.reason;
      else if (!(c.b < 2.0 * std::sqrt(c.a)))
        why = "over-damped poles";
      else if (!(armax.simulation.front().fit_percent >= kArmaxStartMinFit))
        why = "free-run fit " + FormatNumber(armax.simulation.front().fit_percent) + "% < " +
              FormatNumber(kArmaxStartMinFit) + "%";
      if (why.empty()) {
        p.a = c.a;
        p.b = c.b;
        start.description += "; a, b from ARMAX(2,2,2,1) on " + records[fastest].file;
      }
      start.armax = std::move(armax);
    } catch (const InputError& e) {
      why = e.what();
    }
    if (!why.empty())
      start.description += "; a, b: seed paper values (ARMAX start rejected: " + why + ")";
  } else {
    start.description += "; a, b: seed paper values";
  }
  double length = 0.0;
  for (const Record& r : records) length = std::max(length, r.t.back() - r.t.front());
  for (int i = 0; i < o.num_creep; ++i)
    p.creep.push_back(
        {std::max(length, kMinCreepStart) * kCreepStartFraction * std::pow(10.0, -i), 0.0});
  HysteresisStart(records, free, o.threads, start);
  for (auto& element : p.creep) element.k = kCreepStartGain * p.dp;
  p.Validate();
  return start;
}

double LeastSquaresOffset(const PlantParameters& parameters, RecordState state,
                          const Record& record) {
  state.offset = 0.0;
  const std::vector<double> y_hat = SimulateRecord(parameters, state, record);
  double sum = 0.0;
  for (std::size_t k = record.scored_from; k < y_hat.size(); ++k) sum += record.y[k] - y_hat[k];
  return sum / static_cast<double>(record.scored_size());
}

Start GivenStart(std::span<const Record> records, const PlantParameters& initial,
                 const std::vector<bool>& free) {
  Start start;
  start.plant = initial;
  start.description = "from --model";
  const std::size_t plant_size = 6 + 2 * initial.creep.size();
  for (std::size_t r = 0; r < records.size(); ++r) {
    RecordState s;
    if (free[plant_size + 2 * r]) s.offset = LeastSquaresOffset(initial, s, records[r]);
    start.states.push_back(s);
  }
  return start;
}

}  // namespace piezotune::identification
