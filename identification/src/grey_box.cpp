#include "piezotune/identification/grey_box.hpp"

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
#include "piezotune/internal/identification/identifiability.hpp"
#include "piezotune/internal/identification/output_error_fit.hpp"
#include "piezotune/internal/identification/start.hpp"
#include "piezotune/model/bouc_wen.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/sim/parallel.hpp"

namespace piezotune::identification {

namespace {

constexpr int kMaxIdentifiabilityRounds = 4;
constexpr std::size_t kMinRecordSamples = 10;
// B - |C| below this fraction of B: the constraint B > |C| is active (reported).
constexpr double kActiveMargin = 1e-3;
constexpr int kValidationIterations = 100;  // offset/h0 refit: 1-2 unknowns, converges in a few

bool Contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Which unknowns are estimated: structure minus --fix. Order as OutputErrorFit.
std::vector<bool> FreeMask(const IdentificationOptions& o, int num_creep, std::size_t num_records) {
  const std::vector<std::string> plant = PlantUnknownNames(num_creep);
  std::vector<bool> free(plant.size() + 2 * num_records, false);
  for (std::size_t i = 0; i < plant.size(); ++i) {
    const std::string& n = plant[i];
    const bool dynamics = n == "a" || n == "b";
    bool on = false;
    switch (o.structure) {
      case Structure::kDynamics:
        on = dynamics || n == "dp";
        break;
      case Structure::kHysteresis:
        on = !dynamics;
        break;
      case Structure::kJoint:
        on = true;
        break;
      case Structure::kArmax:
        on = false;
        break;
    }
    free[i] = on && !Contains(o.fixed, n);
  }
  for (std::size_t r = 0; r < num_records; ++r) {
    free[plant.size() + 2 * r] = !Contains(o.fixed, "offset");
    free[plant.size() + 2 * r + 1] = !Contains(o.fixed, "h0");
  }
  return free;
}

struct Fitted {
  std::unique_ptr<OutputErrorFit> fit;
  ceres::Solver::Summary summary;
};

// Ceres' cost is in the fit's length unit squared; reported in um^2 (kLengthScale).
double CostToSquareMicrometres(const OutputErrorFit& fit) {
  const double ratio = fit.length_unit() / kLengthScale;
  return ratio * ratio;
}

Fitted FitOnce(const Start& start, std::span<const Record> records, int delay,
               const std::vector<bool>& free, const IdentificationOptions& o) {
  const bool c_within_fixed_b = !free[4] && free[5];
  Fitted f;
  f.fit =
      std::make_unique<OutputErrorFit>(start.plant, start.states, c_within_fixed_b, records, delay);
  f.fit->SetFree(free);
  f.summary = f.fit->Solve(o.max_iterations);
  return f;
}

}  // namespace

std::string StructureName(Structure s) {
  switch (s) {
    case Structure::kArmax:
      return "armax";
    case Structure::kDynamics:
      return "dynamics";
    case Structure::kHysteresis:
      return "hysteresis";
    case Structure::kJoint:
      return "joint";
  }
  return "?";
}

Structure ParseStructure(std::string_view text, std::string_view what) {
  for (Structure s :
       {Structure::kArmax, Structure::kDynamics, Structure::kHysteresis, Structure::kJoint})
    if (text == StructureName(s)) return s;
  throw InputError(std::string(what) + " '" + std::string(text) +
                   "': expected armax, dynamics, hysteresis or joint");
}

void IdentificationOptions::Validate() const {
  detail::RequireInRange(max_delay, 0, kMaxInputDelay, "IdentificationOptions::max_delay");
  detail::RequireInRange(num_creep, 0, kMaxCreepElements, "IdentificationOptions::num_creep");
  if (initial) {
    const int given = initial->num_creep();
    // 0 takes the initial model's creep elements; another count must be theirs.
    const std::string rule =
        given == 0 ? "num_creep = 0" : "num_creep = 0 or num_creep = " + std::to_string(given);
    detail::Require(num_creep == 0 || num_creep == given, "IdentificationOptions::num_creep",
                    num_creep, rule + ", the initial model's creep elements");
  }
  detail::RequireAtLeast(max_iterations, 1, "IdentificationOptions::max_iterations");
  const int creep = initial ? initial->num_creep() : num_creep;
  std::vector<std::string> allowed = PlantUnknownNames(creep);
  allowed.push_back("offset");
  allowed.push_back("h0");
  for (const auto& name : fixed)
    if (!Contains(allowed, name))
      throw InputError("IdentificationOptions::fixed: unknown parameter '" + name +
                       "' (expected some of " + Join(allowed) + ")");
  armax.Validate();
  if (initial) initial->Validate();
}

namespace {

// A record's fit, its identity filled in: the file, its length and its sample time.
RecordFit FitOfRecord(const Record& record) {
  RecordFit f;
  f.file = record.file;
  f.output_column = record.output_column;
  f.output_unit = record.output_unit;
  f.samples = record.size();
  f.sample_time = record.sample_time;
  return f;
}

// The model's free-run and one-step fit of a record from its state.
RecordFit ScoredFit(const Record& record, const PlantParameters& parameters,
                    const RecordState& state) {
  RecordFit f = FitOfRecord(record);
  f.state = state;
  f.simulation = ComputeFit(record.y, SimulateRecord(parameters, state, record));
  f.one_step = ComputeFit(record.y, PredictRecordOneStep(parameters, state, record));
  return f;
}

}  // namespace

RecordFit ValidateRecord(const PlantParameters& parameters, const Record& record,
                         const ValidationOptions& options) {
  if (record.size() < kMinRecordSamples)
    throw InputError(record.file + ": " + std::to_string(record.size()) + " samples, at least " +
                     std::to_string(kMinRecordSamples) + " needed");
  RecordState state;
  state.delay = options.delay;
  if (options.refit_offset && !options.refit_h0) {
    state.offset = LeastSquaresOffset(parameters, state, record);  // linear: no solver needed
  } else if (options.refit_h0) {
    const std::size_t plant_size = 6 + 2 * parameters.creep.size();
    std::vector<bool> free(plant_size + 2, false);
    free[plant_size] = options.refit_offset;
    free[plant_size + 1] = options.refit_h0;
    const std::span<const Record> one(&record, 1);
    Start start = GivenStart(one, parameters, free);
    start.states.front().delay = options.delay;
    OutputErrorFit fit(parameters, start.states, false, one, options.delay);
    fit.SetFree(free);
    fit.Solve(kValidationIterations);
    state = fit.states().front();
  }
  RecordFit out = ScoredFit(record, parameters, state);
  out.held_out = true;
  return out;
}

namespace {

int CreepElements(const IdentificationOptions& o) {
  return o.initial ? o.initial->num_creep() : o.num_creep;
}

void RequireFittingRecords(std::span<const Record> records) {
  if (records.empty()) throw InputError("identify: no fitting records (--data)");
  for (const Record& r : records)
    if (r.size() < kMinRecordSamples || !(r.sample_time > 0.0))
      throw InputError(r.file + ": " + std::to_string(r.size()) + " samples, at least " +
                       std::to_string(kMinRecordSamples) + " with a positive sample time needed");
}

// The held-out records scored with `parameters`, their offset and h0 refitted unless fixed.
void AppendHeldOut(std::span<const Record> held_out, const PlantParameters& parameters,
                   const IdentificationOptions& o, int delay, std::vector<RecordFit>& records) {
  ValidationOptions vo{!Contains(o.fixed, "offset"), !Contains(o.fixed, "h0"), delay};
  for (const Record& r : held_out) records.push_back(ValidateRecord(parameters, r, vo));
}

// ---------------------------------------------------------------- structure armax

// The plant's unknowns: a, b, dp from the ARMAX fit, the others held at their start.
std::vector<ParameterEstimate> ArmaxEstimates(const PlantParameters& p, const ContinuousDynamics& c,
                                              const IdentificationOptions& o) {
  const std::vector<std::string> plant_names = PlantUnknownNames(CreepElements(o));
  const int plant_size = static_cast<int>(plant_names.size());
  const std::vector<double> se = {c.a_std_error, c.b_std_error, c.dp_std_error};
  PlantParameters start = o.initial ? *o.initial : PlantParameters{};
  const std::vector<double> initial_values = {start.a, start.b, start.dp};
  std::vector<ParameterEstimate> estimates;
  for (int i = 0; i < plant_size; ++i) {
    ParameterEstimate e;
    e.name = plant_names[i];
    e.unit = UnitOf(e.name);
    e.free = i < 3;
    e.identifiable = !e.free || c.valid;
    const std::vector<double> values = {p.a, p.b, p.dp, p.A, p.B, p.C};
    e.value = i < 6 ? values[i] : (i % 2 == 0 ? p.creep[(i - 6) / 2].tau : p.creep[(i - 6) / 2].k);
    e.initial = i < 3 ? initial_values[i] : e.value;
    if (i < 3 && c.valid) e.std_error = se[i];
    estimates.push_back(e);
  }
  return estimates;
}

// The covariance of a, b, dp, when the pole map gave one.
ParameterCovariance ArmaxCovariance(const ContinuousDynamics& c) {
  ParameterCovariance covariance;
  if (!c.valid || !std::isfinite(c.a_std_error)) return covariance;
  covariance.names = {"a", "b", "dp"};
  for (int r = 0; r < 3; ++r) {
    std::vector<double> row;
    for (int col = 0; col < 3; ++col) row.push_back(c.covariance(r, col));
    covariance.matrix.push_back(row);
  }
  return covariance;
}

std::vector<RecordFit> ArmaxRecordFits(std::span<const Record> records, const ArmaxResult& armax) {
  std::vector<RecordFit> fits;
  for (std::size_t r = 0; r < records.size(); ++r) {
    RecordFit f = FitOfRecord(records[r]);
    f.state.offset = armax.y_offsets[r];
    f.simulation = armax.simulation[r];
    f.one_step = armax.one_step[r];
    fits.push_back(f);
  }
  return fits;
}

IdentificationResult IdentifyArmax(std::span<const Record> records,
                                   std::span<const Record> held_out,
                                   const IdentificationOptions& o) {
  IdentificationResult result;
  PlantParameters p = o.initial ? *o.initial : PlantParameters{};
  ArmaxResult armax = FitArmax(records, o.armax);
  const ContinuousDynamics& c = armax.continuous;
  result.start = o.initial ? "from --model" : "seed paper values";
  if (!c.valid) {
    result.identifiability =
        "ARMAX " + o.armax.ToString() + ": no continuous dynamics: " + c.reason;
    result.not_identifiable = {"a", "b", "dp"};
  } else {
    p.a = c.a;
    p.b = c.b;
    p.dp = c.dp;
    result.identifiability = "a, b, dp from ARMAX " + o.armax.ToString() +
                             " by the ZOH pole map; dp is the record's small-signal static gain";
  }
  result.parameters = p;
  result.estimates = ArmaxEstimates(p, c, o);
  result.covariance = ArmaxCovariance(c);
  result.residual_std = armax.noise_std;
  result.solver = {
      armax.termination, armax.converged, armax.iterations, 0.0, armax.final_cost, 0.0};
  result.records = ArmaxRecordFits(records, armax);
  if (c.valid) AppendHeldOut(held_out, p, o, 0, result.records);
  result.num_residuals = 0;
  for (const Record& r : records) result.num_residuals += r.size();
  result.num_estimated = o.armax.num_coefficients() + static_cast<int>(records.size());
  result.armax = std::move(armax);
  return result;
}

// ---------------------------------------------------------------- output error

// The indices of the estimated unknowns.
std::vector<int> EstimatedSet(const std::vector<bool>& free) {
  std::vector<int> set;
  for (int u = 0; u < static_cast<int>(free.size()); ++u)
    if (free[u]) set.push_back(u);
  return set;
}

struct DelaySearch {
  Fitted best;
  int delay = 0;              // of `best` [samples]
  std::vector<double> costs;  // final cost for each delay [um^2]
};

// One independent fit per delay (each Ceres solve on one thread), a wave of one per
// thread at a time, so at most that many fits are held; the smallest cost wins, the
// shortest delay of equals.
DelaySearch SearchDelay(const Start& start, std::span<const Record> records,
                        const std::vector<bool>& free, const IdentificationOptions& o) {
  DelaySearch search;
  double best_cost = std::numeric_limits<double>::infinity();
  const int delays = o.max_delay + 1, wave = ResolveThreads(o.threads);
  for (int first = 0; first < delays; first += wave) {
    std::vector<Fitted> fits(static_cast<std::size_t>(std::min(wave, delays - first)));
    ParallelFor(fits.size(), wave, [&](std::size_t i) {
      const int d = first + static_cast<int>(i);
      Start s = start;
      for (auto& state : s.states) state.delay = d;
      fits[i] = FitOnce(s, records, d, free, o);
    });
    for (std::size_t i = 0; i < fits.size(); ++i) {
      const ceres::Solver::Summary& summary = fits[i].summary;
      const double cost =
          summary.IsSolutionUsable() ? summary.final_cost : std::numeric_limits<double>::infinity();
      search.costs.push_back(cost * CostToSquareMicrometres(*fits[i].fit));
      if (cost < best_cost) {
        best_cost = cost;
        search.best = std::move(fits[i]);
        search.delay = first + static_cast<int>(i);
      }
    }
  }
  if (!search.best.fit)
    throw InputError(records.front().file + ": the output-error fit failed (" +
                     std::string("no usable solution for any delay") + ")");
  return search;
}

// Identifiability rounds. An unresolved resonance: a, b back to their initial values
// and refit (the fitted ones are aliasing artefacts). A singular or undetermined
// direction: held where the fit left it, which changes neither the fit nor the rest.
// Returns the unknowns so held; they are no longer in `free`.
std::vector<Flag> HoldUnidentifiable(Fitted& best, const Start& initial,
                                     std::span<const Record> records, int delay,
                                     std::vector<bool>& free, const IdentificationOptions& o) {
  std::vector<Flag> held_by_data;
  for (int round = 0; round < kMaxIdentifiabilityRounds; ++round) {
    const std::vector<int> set = EstimatedSet(free);
    std::vector<Flag> flags = UnresolvedResonance(best.fit->parameters(), records, free);
    const bool reset_dynamics = !flags.empty();
    if (flags.empty())
      flags = FindUnidentifiable(*best.fit, set, UnknownScales(best.fit->parameters(), records));
    if (flags.empty()) break;
    for (Flag& f : flags) {
      f.note += reset_dynamics ? "; held at the initial value" : "; held at the fitted value";
      held_by_data.push_back(f);
      free[f.unknown] = false;
    }
    if (!reset_dynamics) {
      best.fit->SetFree(free);
      continue;
    }
    Start s;
    s.plant = best.fit->parameters();
    s.states = best.fit->states();
    s.plant.a = initial.plant.a;
    s.plant.b = initial.plant.b;
    best = FitOnce(s, records, delay, free, o);
  }
  return held_by_data;
}

void ReportFinalSolve(const Fitted& best, SolverReport& solver) {
  solver.termination = best.summary.message;
  solver.converged = best.summary.termination_type == ceres::CONVERGENCE;
  solver.iterations = static_cast<int>(best.summary.iterations.size());
  solver.final_cost = best.summary.final_cost * CostToSquareMicrometres(*best.fit);
  solver.seconds = best.summary.total_time_in_seconds;
}

// Covariance of the estimated unknowns, SI by the delta method: the sandwich
// (J'J)^-1 S (J'J)^-1 (reported) and the white-noise form sigma^2 (J'J)^-1, from the
// bread (J'J)^-1 (OutputErrorFit::Covariance).
struct Uncertainty {
  bool available = false;
  Eigen::MatrixXd sandwich, white;  // SI, rows and columns in the order of the estimated set
};

Uncertainty EstimateUncertainty(OutputErrorFit& fit, const std::vector<int>& set,
                                double sigma2_scaled) {
  Uncertainty u;
  if (set.empty()) return u;
  Eigen::MatrixXd bread;
  u.available = fit.Covariance(set, bread);
  if (!u.available) return u;
  Eigen::VectorXd residuals;
  const Eigen::MatrixXd jacobian = fit.Jacobian(set, &residuals);
  const Eigen::MatrixXd meat =
      fit.ScoreCovariance(jacobian, residuals) * DofFactor(fit.num_residuals(), set.size());
  const Eigen::MatrixXd si = fit.SiJacobian();
  const int m = static_cast<int>(set.size());
  Eigen::MatrixXd g(m, m);
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < m; ++c) g(r, c) = si(set[r], set[c]);
  u.sandwich = g * (bread * meat * bread) * g.transpose();
  u.white = sigma2_scaled * g * bread * g.transpose();
  return u;
}

// Every unknown of the fit: value, start, standard errors, and why it is held.
std::vector<ParameterEstimate> OutputErrorEstimates(const OutputErrorFit& fit, const Start& initial,
                                                    const std::vector<bool>& free,
                                                    const std::vector<Flag>& held_by_data,
                                                    const std::vector<int>& set,
                                                    const Uncertainty& u,
                                                    const PlantParameters& fitted) {
  const int plant_size = fit.plant_size();
  const std::vector<double> values = fit.SiValues();
  const std::vector<double> initial_values =
      OutputErrorFit::SiValuesOf(initial.plant, initial.states);
  std::vector<ParameterEstimate> estimates;
  for (int unknown = 0; unknown < fit.num_unknowns(); ++unknown) {
    ParameterEstimate e;
    e.name = fit.name(unknown);
    e.unit = UnitOf(unknown < plant_size ? e.name
                                         : (((unknown - plant_size) % 2 == 0) ? "offset" : "h0"));
    e.record = unknown < plant_size ? -1 : (unknown - plant_size) / 2;
    e.value = values[unknown];
    e.initial = initial_values[unknown];
    e.free = free[unknown];
    for (const Flag& f : held_by_data)
      if (f.unknown == unknown) {
        e.free = true;
        e.identifiable = false;
        e.note = f.note;
      }
    if (e.name == "B" && e.free && e.identifiable &&
        e.value - std::abs(fitted.C) < kActiveMargin * e.value)
      e.note = "at the boundary B > |C| (B - |C| = " + FormatNumber(e.value - std::abs(fitted.C)) +
               " 1/V): the data ask for B <= |C|";
    const auto at = std::find(set.begin(), set.end(), unknown);
    if (at != set.end() && u.available) {
      const auto i = at - set.begin();
      e.std_error = std::sqrt(std::max(0.0, u.sandwich(i, i)));
      e.std_error_white = std::sqrt(std::max(0.0, u.white(i, i)));
    }
    estimates.push_back(e);
  }
  return estimates;
}

// The correlation of the estimated unknowns and the covariance of the plant's among them.
void ReportCorrelation(const OutputErrorFit& fit, const std::vector<int>& set,
                       const Eigen::MatrixXd& covariance_si, IdentificationResult& result) {
  const int m = static_cast<int>(set.size());
  result.correlation.assign(m, std::vector<double>(m, 0.0));
  for (int r = 0; r < m; ++r) {
    result.correlation_names.push_back(fit.name(set[r]));
    for (int c = 0; c < m; ++c)
      result.correlation[r][c] =
          covariance_si(r, c) / std::sqrt(covariance_si(r, r) * covariance_si(c, c));
  }
  std::vector<int> plant_rows;
  for (int i = 0; i < m; ++i)
    if (set[i] < fit.plant_size()) plant_rows.push_back(i);
  for (int r : plant_rows) {
    result.covariance.names.push_back(fit.name(set[r]));
    std::vector<double> row;
    for (int c : plant_rows) row.push_back(covariance_si(r, c));
    result.covariance.matrix.push_back(row);
  }
}

// The one-line verdict on what the records could not determine.
std::string IdentifiabilityVerdict(const std::vector<std::string>& not_identifiable,
                                   bool covariance_missing) {
  std::vector<std::string> parts;
  std::vector<std::string> dynamics, others;
  for (const auto& n : not_identifiable) (n == "a" || n == "b" ? dynamics : others).push_back(n);
  if (!dynamics.empty())
    parts.push_back("dynamics not identifiable from these records (" + Join(dynamics) + " held)");
  if (!others.empty())
    parts.push_back(Join(others) + " not identifiable from these records (held)");
  if (covariance_missing) parts.push_back("covariance not available (J'J not invertible)");
  return parts.empty() ? "all estimated parameters are identifiable from these records"
                       : Join(parts, "; ");
}

std::vector<RecordFit> OutputErrorRecordFits(std::span<const Record> records,
                                             const PlantParameters& parameters,
                                             const std::vector<RecordState>& states) {
  std::vector<RecordFit> fits;
  for (std::size_t r = 0; r < records.size(); ++r) {
    fits.push_back(ScoredFit(records[r], parameters, states[r]));
  }
  return fits;
}

IdentificationResult IdentifyOutputError(std::span<const Record> records,
                                         std::span<const Record> held_out,
                                         const IdentificationOptions& o) {
  IdentificationResult result;
  std::vector<bool> free = FreeMask(o, CreepElements(o), records.size());
  const Start initial =
      o.initial ? GivenStart(records, *o.initial, free) : AutomaticStart(records, o, free);
  result.start = initial.description;
  result.armax = initial.armax;

  DelaySearch search = SearchDelay(initial, records, free, o);
  result.delay = search.delay;
  result.delay_costs = std::move(search.costs);
  Fitted best = std::move(search.best);
  result.solver.initial_cost = best.summary.initial_cost * CostToSquareMicrometres(*best.fit);
  const std::vector<Flag> held_by_data =
      HoldUnidentifiable(best, initial, records, result.delay, free, o);

  OutputErrorFit& fit = *best.fit;
  result.parameters = fit.parameters();
  ReportFinalSolve(best, result.solver);
  result.num_residuals = fit.num_residuals();
  const std::vector<int> set = EstimatedSet(free);
  result.num_estimated = static_cast<int>(set.size());
  const double dof = static_cast<double>(fit.num_residuals()) - static_cast<double>(set.size());
  const double sigma2_scaled = 2.0 * best.summary.final_cost / std::max(dof, 1.0);
  result.residual_std = std::sqrt(sigma2_scaled) * fit.length_unit();

  const Uncertainty u = EstimateUncertainty(fit, set, sigma2_scaled);
  if (u.available)
    result.residual_correlation_factor =
        std::sqrt(u.sandwich.diagonal().sum() / u.white.diagonal().sum());
  result.estimates =
      OutputErrorEstimates(fit, initial, free, held_by_data, set, u, result.parameters);
  if (u.available) ReportCorrelation(fit, set, u.sandwich, result);
  for (const Flag& f : held_by_data) result.not_identifiable.push_back(fit.name(f.unknown));
  result.identifiability =
      IdentifiabilityVerdict(result.not_identifiable, !u.available && !set.empty());

  result.records = OutputErrorRecordFits(records, result.parameters, fit.states());
  AppendHeldOut(held_out, result.parameters, o, result.delay, result.records);
  return result;
}

}  // namespace

IdentificationResult Identify(std::span<const Record> records, std::span<const Record> held_out,
                              const IdentificationOptions& o) {
  o.Validate();
  RequireFittingRecords(records);
  IdentificationResult result = o.structure == Structure::kArmax
                                    ? IdentifyArmax(records, held_out, o)
                                    : IdentifyOutputError(records, held_out, o);
  result.structure = o.structure;
  return result;
}

}  // namespace piezotune::identification
