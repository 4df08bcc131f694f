#include "piezotune/tuning/spec_file.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/model/name_table.hpp"

namespace piezotune {

using detail::FindByName;
using detail::NameList;
using detail::NameOf;
using detail::NameTable;

namespace {

constexpr const char* kDefaultSweep = "sweep:from=1,to=1000,points=25,amplitude=5e-05";
constexpr const char* kDefaultStepTest = "step:height=5e-05,duration=0.1";
constexpr int kMaxEvaluations = 1000000;   // per stage and column: a sanity bound
constexpr int kMaxStarts = 256;           // multistart searches per column (a thread each)
constexpr int kMaxSamples = 100000;        // robust draws: a sanity bound
constexpr const char* kBoxParameters[] = {"a", "b", "dp", "A", "B", "C"};

template <typename E, std::size_t N>
E Choose(const JsonView& view, const NameTable<E, N>& choices) {
  const std::string text = view.string();
  if (const std::optional<E> value = FindByName(text, choices)) return *value;
  view.Fail("'" + text + "' is not one of: " + NameList(choices));
}

constexpr std::pair<const char*, Aggregate> kAggregates[] = {
    {"worst_case", Aggregate::kWorstCase}, {"mean", Aggregate::kMean}};
constexpr std::pair<const char*, RobustnessKind> kRobustness[] = {
    {"nominal", RobustnessKind::kNominal}, {"box", RobustnessKind::kBox},
    {"covariance", RobustnessKind::kCovariance}};
constexpr std::pair<const char*, InfeasiblePolicy> kInfeasible[] = {
    {"error", InfeasiblePolicy::kError}, {"exclude", InfeasiblePolicy::kExclude}};
constexpr std::pair<const char*, StartPoint> kStarts[] = {
    {"center", StartPoint::kCenter}, {"baseline", StartPoint::kBaseline}};
constexpr std::pair<const char*, GlobalAlgorithm> kGlobals[] = {
    {"none", GlobalAlgorithm::kNone},         {"isres", GlobalAlgorithm::kIsres},
    {"orig_direct_l", GlobalAlgorithm::kOrigDirectL}, {"direct_l", GlobalAlgorithm::kDirectL},
    {"crs2", GlobalAlgorithm::kCrs2},         {"mlsl_lds", GlobalAlgorithm::kMlslLds},
    {"multistart", GlobalAlgorithm::kMultistart}, {"cmaes", GlobalAlgorithm::kCmaes}};
constexpr std::pair<const char*, LocalAlgorithm> kLocals[] = {
    {"none", LocalAlgorithm::kNone},     {"cobyla", LocalAlgorithm::kCobyla},
    {"bobyqa", LocalAlgorithm::kBobyqa}, {"sbplx", LocalAlgorithm::kSbplx},
    {"neldermead", LocalAlgorithm::kNelderMead}};

Signal SignalFrom(const JsonView& view) {
  const std::string text = view.string();
  Signal s;
  try {
    s = ParseSignal(text, "signal");
    if (s.kind != SignalKind::kSweep) s.Validate("signal");
  } catch (const std::invalid_argument& e) {
    view.Fail(e.what());
  }
  return s;
}

double NonNegative(const JsonView& view) {
  return view.number_in(0.0, std::numeric_limits<double>::max(), "a number >= 0");
}

ObjectiveSpec ObjectiveFrom(const JsonView& view, ObjectiveSpec base) {
  CheckUnknownKeys(view, {"aggregate", "weights"});
  if (auto a = view.find("aggregate")) base.aggregate = Choose(*a, kAggregates);
  if (auto w = view.find("weights")) {
    CheckUnknownKeys(*w, {"error", "observer_convergence", "settling_time", "overshoot", "voltage", "bandwidth"});
    auto weight = [&](const char* key, double& out) {
      if (auto v = w->find(key)) out = NonNegative(*v);
    };
    weight("error", base.weights.error);
    weight("observer_convergence", base.weights.observer_convergence);
    weight("settling_time", base.weights.settling_time);
    weight("overshoot", base.weights.overshoot);
    weight("voltage", base.weights.voltage);
    weight("bandwidth", base.weights.bandwidth);
  }
  const ObjectiveWeights& w = base.weights;
  if (w.error + w.observer_convergence + w.settling_time + w.overshoot + w.voltage + w.bandwidth <= 0.0)
    view.Fail("expected at least one objective weight > 0");
  return base;
}

// [lower, upper], each end read by `number` (default: a positive number).
template <typename F>
Range RangeFrom(const JsonView& view, F number) {
  const auto e = view.elements();
  if (e.size() != 2) view.Fail("expected [lower, upper]");
  Range r{number(e[0]), number(e[1])};
  if (!(r.lower <= r.upper)) view.Fail("expected lower <= upper, got [" + FormatNumber(r.lower) +
                                       ", " + FormatNumber(r.upper) + "]");
  return r;
}

Range RangeFrom(const JsonView& view) {
  return RangeFrom(view, [](const JsonView& end) { return end.positive(); });
}

ColumnRequirements RequirementsFrom(const JsonView& view) {
  CheckUnknownKeys(view, {"max_error_percent", "settling_time", "max_overshoot_percent", "min_bandwidth",
                          "max_peaking_db", "max_velocity_estimate_error_percent"});
  ColumnRequirements r;
  if (auto v = view.find("max_error_percent")) r.max_error_percent = v->positive();
  if (auto v = view.find("settling_time")) r.settling_time = v->positive();
  if (auto v = view.find("max_overshoot_percent")) r.max_overshoot_percent = NonNegative(*v);
  if (auto v = view.find("min_bandwidth")) r.min_bandwidth = v->positive();
  if (auto v = view.find("max_peaking_db"))
    r.max_peaking_db = v->number_in(-1e3, 1e3, "a gain in dB (-1000..1000)");
  if (auto v = view.find("max_velocity_estimate_error_percent"))
    r.max_velocity_estimate_error_percent = v->positive();
  return r;
}

nlohmann::json WeightsToJson(const ObjectiveSpec& o) {
  return {{"aggregate", ToString(o.aggregate)},
          {"weights",
           {{"error", o.weights.error},
            {"observer_convergence", o.weights.observer_convergence},
            {"settling_time", o.weights.settling_time},
            {"overshoot", o.weights.overshoot},
            {"voltage", o.weights.voltage},
            {"bandwidth", o.weights.bandwidth}}}};
}

nlohmann::json RangeToJson(const Range& r) { return nlohmann::json::array({r.lower, r.upper}); }

}  // namespace

std::string ToString(Aggregate v) { return NameOf(v, kAggregates); }
std::string ToString(RobustnessKind v) { return NameOf(v, kRobustness); }
std::string ToString(GlobalAlgorithm v) { return NameOf(v, kGlobals); }
std::string ToString(LocalAlgorithm v) { return NameOf(v, kLocals); }
std::string ToString(StartPoint v) { return NameOf(v, kStarts); }
std::string ToString(InfeasiblePolicy v) { return NameOf(v, kInfeasible); }

std::vector<Variant> TuningSpec::variants_to_search() const {
  if (search_variants && !variant_candidates.empty()) return variant_candidates;
  return {variant};
}

void TuningSpec::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  detail::Require(positive(sample_time), "TuningSpec::sample_time", sample_time, "sample_time > 0 [s]");
  detail::Require(saturation.valid(), "TuningSpec::saturation", saturation.max,
                  "saturation > 0, or [min, max] with min < max [V]");
  detail::Require(u_range.valid(), "TuningSpec::u_range", u_range.max,
                  "max_abs_u > 0, or u_range [min, max] with min < max [V]");
  measurement.Validate();
  detail::Require(!delays.empty(), "TuningSpec::delays", 0.0, "at least one measurement delay");
  for (const int d : delays)
    detail::Require(d >= 0 && d <= kMaxMeasurementDelay, "TuningSpec::delays", d, "0 <= delay <= 64 [samples]");
  variant.Validate();
  for (const Variant& v : variant_candidates) v.Validate();
  detail::Require(!search_variants || !variant_candidates.empty(), "TuningSpec::search_variants", 1.0,
          "search_variants needs variant_candidates");
  detail::Require(!columns.empty(), "TuningSpec::columns", 0.0, "at least one column (reference)");
  for (const SpecColumn& c : columns) {
    if (c.variant) c.variant->Validate();
    detail::Require(c.reference.kind != SignalKind::kSweep && c.reference.kind != SignalKind::kCsv,
            "TuningSpec::columns." + c.name + ".reference", 0.0, "a sine, step, multisine or chirp reference");
  }
  const RobustnessSpec& r = robustness;
  detail::Require(r.percent >= 0.0 && r.percent <= 99.0, "TuningSpec::robustness.percent", r.percent, "0 <= percent <= 99");
  detail::Require(r.samples >= 0 && r.samples <= kMaxSamples, "TuningSpec::robustness.samples", r.samples,
          "0 <= samples <= " + std::to_string(kMaxSamples));
  detail::Require(r.noise_seeds >= 1 && r.noise_seeds <= 1000, "TuningSpec::robustness.noise_seeds", r.noise_seeds,
          "1 <= noise_seeds <= 1000");
  detail::Require(r.kind != RobustnessKind::kNominal || r.include_nominal, "TuningSpec::robustness.include_nominal", 0.0,
          "kind nominal needs include_nominal");
  const AlgorithmSpec& a = algorithm;
  detail::Require(a.global_evaluations >= 0 && a.global_evaluations <= kMaxEvaluations,
          "TuningSpec::algorithm.global_evaluations", a.global_evaluations, "0 <= global_evaluations <= 1000000");
  detail::Require(a.local_evaluations >= 0 && a.local_evaluations <= kMaxEvaluations,
          "TuningSpec::algorithm.local_evaluations", a.local_evaluations, "0 <= local_evaluations <= 1000000");
  detail::Require(a.population >= 0, "TuningSpec::algorithm.population", a.population, "population >= 0");
  detail::Require(a.starts >= 1 && a.starts <= kMaxStarts, "TuningSpec::algorithm.starts", a.starts,
          "1 <= starts <= " + std::to_string(kMaxStarts));
  detail::Require(a.local_step > 0.0 && a.local_step <= 10.0, "TuningSpec::algorithm.local_step", a.local_step,
          "0 < local_step <= 10 (log10 units)");
  detail::Require(a.xtol >= 0.0 && a.xtol <= 1.0, "TuningSpec::algorithm.xtol", a.xtol, "0 <= xtol <= 1");
  detail::Require((a.global != GlobalAlgorithm::kNone && a.global_evaluations > 0) ||
              (a.local != LocalAlgorithm::kNone && a.local_evaluations > 0),
          "TuningSpec::algorithm", 0.0, "a global or a local stage with evaluations > 0");
  const AnalysisSpec& n = analysis;
  detail::Require(n.rounds >= 0 && n.rounds <= 100, "TuningSpec::analysis.rounds", n.rounds, "0 <= rounds <= 100");
  detail::Require(n.initial_plants >= 0, "TuningSpec::analysis.initial_plants", n.initial_plants, "initial_plants >= 0");
  detail::Require(n.significance >= 0.0 && n.significance <= 10.0, "TuningSpec::analysis.significance", n.significance,
          "0 <= significance <= 10");
  detail::Require(n.search_evaluations >= 0, "TuningSpec::analysis.search_evaluations", n.search_evaluations,
          "search_evaluations >= 0");
  for (const auto* range : {&bounds.beta, &bounds.alpha, &bounds.lambda1, &bounds.lambda2, &bounds.gamma})
    detail::Require(range->lower > 0.0 && range->lower <= range->upper, "TuningSpec::bounds", range->lower,
            "0 < lower <= upper for every gain");
  // The internal model of the period is a column's own choice, and needs a period.
  detail::Require(variant.harmonics == 0, "TuningSpec::variant.harmonics", variant.harmonics,
                  "harmonics = 0 here: give them in a sine column's own variant");
  for (const Variant& candidate : variant_candidates)
    detail::Require(candidate.harmonics == 0, "TuningSpec::variant_candidates.harmonics", candidate.harmonics,
                    "harmonics = 0 here: give them in a sine column's own variant");
  for (const SpecColumn& c : columns)
    if (c.variant && c.variant->harmonics > 0)
      detail::Require(c.reference.periodic(), "TuningSpec::references.variant.harmonics", c.variant->harmonics,
                      "harmonics = 0 for a reference without a period (column '" + c.name + "': " +
                          c.reference.ToString() + ")");
  const Range hg = bounds.harmonic_gain_or_default(), hp = bounds.harmonic_phase_or_default();
  detail::Require(hg.lower > 0.0 && hg.lower <= hg.upper, "TuningSpec::bounds.harmonic_gain", hg.lower,
                  "0 < lower <= upper");
  detail::Require(-kMaxHarmonicPhase <= hp.lower && hp.lower <= hp.upper && hp.upper <= kMaxHarmonicPhase,
                  "TuningSpec::bounds.harmonic_phase", hp.lower,
                  "-" + FormatNumber(kMaxHarmonicPhase) + " <= lower <= upper <= " + FormatNumber(kMaxHarmonicPhase) +
                      " [rad]");
}

const SpecColumn& TuningSpec::column(const std::string& name) const {
  for (const auto& c : columns)
    if (c.name == name) return c;
  throw InputError(file + ": no reference named '" + name + "'");
}

TuningSpec SpecFromJson(const nlohmann::json& doc, const std::string& file,
                        const std::filesystem::path& folder) {
  const JsonView root(doc, file);
  RequireSchema(root, kSpecSchema, kSpecSchemaVersion);
  CheckUnknownKeys(root, {"schema", "version", "description", "sample_time", "saturation",
                          "measurement", "variant", "variant_candidates", "search_variants",
                          "references", "robustness", "objective", "bounds", "algorithm",
                          "seed", "start", "requirements", "sweep", "step_test", "baseline", "units",
                          "infeasible", "analysis"});
  TuningSpec spec;
  spec.file = file;
  spec.description = root.string_or("description", "");
  spec.sample_time = root.positive("sample_time");
  spec.saturation = root.at("saturation").voltage_range();

  if (auto m = root.find("measurement")) {
    CheckUnknownKeys(*m, {"quantization", "noise_std", "delay"});
    if (auto v = m->find("quantization")) spec.measurement.quantization = NonNegative(*v);
    if (auto v = m->find("noise_std")) spec.measurement.noise_std = NonNegative(*v);
    if (auto v = m->find("delay")) {
      auto one = [](const JsonView& d) {
        const auto value = d.integer();
        if (value < 0 || value > kMaxMeasurementDelay)
          d.Fail("expected 0.." + std::to_string(kMaxMeasurementDelay) + " samples, got " + std::to_string(value));
        return static_cast<int>(value);
      };
      spec.delays.clear();
      if (v->value().is_array()) {
        for (const JsonView& d : v->elements()) {
          const int delay = one(d);
          if (std::find(spec.delays.begin(), spec.delays.end(), delay) != spec.delays.end())
            d.Fail("delay " + std::to_string(delay) + " is listed twice");
          spec.delays.push_back(delay);
        }
        if (spec.delays.empty()) v->Fail("expected at least one delay");
      } else {
        spec.delays.push_back(one(*v));
      }
      spec.measurement.delay = spec.delays.front();
      spec.delays_given = true;
    }
  }
  if (auto p = root.find("infeasible")) spec.infeasible = Choose(*p, kInfeasible);
  if (auto a = root.find("analysis")) {
    CheckUnknownKeys(*a, {"rounds", "initial_plants", "significance", "search_evaluations"});
    AnalysisSpec& g = spec.analysis;
    auto count = [&](const char* key, int& out, int lo, int hi) {
      if (auto v = a->find(key)) {
        const auto n = v->integer();
        if (n < lo || n > hi)
          v->Fail("expected " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " + std::to_string(n));
        out = static_cast<int>(n);
      }
    };
    count("rounds", g.rounds, 0, 100);
    count("initial_plants", g.initial_plants, 0, kMaxSamples);
    count("search_evaluations", g.search_evaluations, 0, kMaxEvaluations);
    if (auto v = a->find("significance")) g.significance = v->number_in(0.0, 10.0, "0 <= significance <= 10");
  }

  nlohmann::json variant_json = nlohmann::json::object();
  if (auto v = root.find("variant")) {
    spec.variant = VariantFromJson(*v);
    variant_json = v->value();
  }
  if (auto list = root.find("variant_candidates")) {
    for (const JsonView& c : list->elements()) {
      spec.variant_candidates.push_back(PatchedVariant(variant_json, c));
    }
  }
  if (auto s = root.find("search_variants")) spec.search_variants = s->boolean();
  if (spec.search_variants && spec.variant_candidates.empty())
    root.at("search_variants").Fail("search_variants is true but variant_candidates is empty");

  if (auto o = root.find("objective")) spec.objective = ObjectiveFrom(*o, spec.objective);

  const JsonView references = root.at("references");
  const auto refs = references.elements();
  if (refs.empty()) references.Fail("expected at least one reference");
  std::set<std::string> names;
  for (const JsonView& r : refs) {
    CheckUnknownKeys(r, {"name", "reference", "requirements", "objective", "variant"});
    SpecColumn c;
    c.name = r.string("name");
    if (c.name.empty()) r.at("name").Fail("expected a non-empty name");
    if (!names.insert(c.name).second) r.at("name").Fail("duplicate reference name '" + c.name + "'");
    c.reference = SignalFrom(r.at("reference"));
    if (c.reference.kind == SignalKind::kSweep || c.reference.kind == SignalKind::kCsv)
      r.at("reference").Fail("expected a sine, step, multisine or chirp reference (one column each)");
    if (auto q = r.find("requirements")) c.requirements = RequirementsFrom(*q);
    c.objective = spec.objective;
    if (auto o = r.find("objective")) {
      c.objective = ObjectiveFrom(*o, spec.objective);
      c.objective_overridden = true;
    }
    if (auto v = r.find("variant")) {
      c.variant = PatchedVariant(variant_json, *v);
    }
    if (c.objective.weights.bandwidth > 0.0 && !c.requirements.min_bandwidth)
      r.Fail("objective weight 'bandwidth' needs requirements/min_bandwidth (the target it is measured against)");
    spec.columns.push_back(std::move(c));
  }

  if (auto rb = root.find("robustness")) {
    CheckUnknownKeys(*rb, {"kind", "percent", "parameters", "samples", "scale", "include_nominal", "noise_seeds",
                           "corners"});
    RobustnessSpec& r = spec.robustness;
    r.kind = Choose(rb->at("kind"), kRobustness);
    if (r.kind == RobustnessKind::kBox) {
      r.percent = rb->at("percent").number_in(0.0, 99.0, "0 <= percent <= 99");
      if (auto p = rb->find("parameters")) {
        for (const JsonView& name : p->elements()) {
          const std::string n = name.string();
          if (std::none_of(std::begin(kBoxParameters), std::end(kBoxParameters),
                           [&](const char* k) { return n == k; }))
            name.Fail("'" + n + "' is not one of: a, b, dp, A, B, C");
          r.parameters.push_back(n);
        }
      } else {
        r.parameters.assign(std::begin(kBoxParameters), std::end(kBoxParameters));
      }
      r.corners = rb->boolean_or("corners", true);
    } else if (auto c = rb->find("corners")) {
      c->Fail("corners are a property of a box (kind \"box\")");
    }
    if (r.kind == RobustnessKind::kCovariance) {
      if (auto v = rb->find("scale")) r.scale = v->number_in(1e-6, 10.0, "0 < scale <= 10 standard deviations");
    }
    if (r.kind != RobustnessKind::kNominal) {
      // A box with its corners may have no random draws.
      const int lowest = r.kind == RobustnessKind::kBox && r.corners ? 0 : 1;
      const auto n = rb->at("samples").integer();
      if (n < lowest || n > kMaxSamples)
        rb->at("samples").Fail("expected " + std::to_string(lowest) + ".." + std::to_string(kMaxSamples) + " samples");
      r.samples = static_cast<int>(n);
    }
    r.include_nominal = rb->boolean_or("include_nominal", true);
    if (r.kind == RobustnessKind::kNominal && !r.include_nominal)
      rb->at("include_nominal").Fail("kind 'nominal' needs include_nominal = true");
    const auto seeds = rb->integer_or("noise_seeds", 1);
    if (seeds < 1 || seeds > 1000) rb->at("noise_seeds").Fail("expected 1..1000 noise seeds");
    r.noise_seeds = static_cast<int>(seeds);
  }

  if (auto b = root.find("bounds")) {
    CheckUnknownKeys(*b, {"beta", "alpha", "lambda1", "lambda2", "gamma", "lambda1_equals_lambda2", "theta_max",
                          "harmonic_gain", "harmonic_phase"});
    GainBounds& g = spec.bounds;
    if (auto v = b->find("beta")) g.beta = RangeFrom(*v);
    if (auto v = b->find("alpha")) g.alpha = RangeFrom(*v);
    if (auto v = b->find("lambda1")) g.lambda1 = RangeFrom(*v);
    if (auto v = b->find("lambda2")) g.lambda2 = RangeFrom(*v);
    if (auto v = b->find("gamma")) g.gamma = RangeFrom(*v);
    g.lambda1_equals_lambda2 = b->boolean_or("lambda1_equals_lambda2", false);
    if (auto v = b->find("theta_max")) g.theta_max = RangeFrom(*v);
    if (auto v = b->find("harmonic_gain")) g.harmonic_gain = RangeFrom(*v);
    if (auto v = b->find("harmonic_phase")) {
      const std::string bound = "|phase| <= " + FormatNumber(kMaxHarmonicPhase) + " rad";
      g.harmonic_phase = RangeFrom(*v, [&](const JsonView& end) {
        return end.number_in(-kMaxHarmonicPhase, kMaxHarmonicPhase, bound);
      });
    }
  }

  if (auto a = root.find("algorithm")) {
    CheckUnknownKeys(*a, {"global", "global_evaluations", "population", "starts", "local", "local_evaluations", "local_step", "xtol"});
    AlgorithmSpec& g = spec.algorithm;
    if (auto v = a->find("global")) g.global = Choose(*v, kGlobals);
    if (auto v = a->find("local")) g.local = Choose(*v, kLocals);
    auto count = [&](const char* key, int& out, int lo) {
      if (auto v = a->find(key)) {
        const auto n = v->integer();
        if (n < lo || n > kMaxEvaluations)
          v->Fail("expected " + std::to_string(lo) + ".." + std::to_string(kMaxEvaluations) + ", got " + std::to_string(n));
        out = static_cast<int>(n);
      }
    };
    count("global_evaluations", g.global_evaluations, 0);
    count("local_evaluations", g.local_evaluations, 0);
    count("population", g.population, 0);
    if (auto v = a->find("starts")) {
      const auto n = v->integer();
      if (n < 1 || n > kMaxStarts)
        v->Fail("expected 1.." + std::to_string(kMaxStarts) + ", got " + std::to_string(n));
      g.starts = static_cast<int>(n);
    }
    if (auto v = a->find("local_step")) g.local_step = v->number_in(1e-6, 10.0, "1e-6 <= local_step <= 10 (log10 units)");
    if (auto v = a->find("xtol")) g.xtol = v->number_in(0.0, 1.0, "0 <= xtol <= 1 (log10 units)");
    if ((g.global == GlobalAlgorithm::kNone || g.global_evaluations == 0) &&
        (g.local == LocalAlgorithm::kNone || g.local_evaluations == 0))
      a->Fail("expected a global or a local stage with evaluations > 0");
  }

  if (auto s = root.find("seed")) {
    const auto seed = s->integer();
    if (seed < 0) s->Fail("expected a seed >= 0");
    spec.seed = static_cast<std::uint64_t>(seed);
  }

  spec.u_range = spec.saturation;
  if (auto q = root.find("requirements")) {
    CheckUnknownKeys(*q, {"max_abs_u", "u_range"});
    if (q->has("max_abs_u") && q->has("u_range")) q->at("u_range").Fail("give max_abs_u or u_range, not both");
    if (auto v = q->find("max_abs_u")) spec.u_range = VoltageRange(v->positive());
    if (auto v = q->find("u_range")) {
      if (!v->value().is_array()) v->Fail("expected [min, max] [V]");
      spec.u_range = v->voltage_range();
    }
  }

  {
    static const nlohmann::json kSweepText = kDefaultSweep;
    const nlohmann::json* sweep = root.has("sweep") ? &doc.at("sweep") : &kSweepText;
    const JsonView view(*sweep, file, "/sweep");
    spec.sweep = SignalFrom(view);
    if (spec.sweep.kind != SignalKind::kSweep) view.Fail("expected a sweep:from=..,to=..,points=.. signal");
    static const nlohmann::json kStepText = kDefaultStepTest;
    const nlohmann::json* step = root.has("step_test") ? &doc.at("step_test") : &kStepText;
    const JsonView step_view(*step, file, "/step_test");
    spec.step_test = SignalFrom(step_view);
    if (spec.step_test.kind != SignalKind::kStep) step_view.Fail("expected a step:height=.. signal");
  }

  if (auto b = root.find("baseline")) {
    CheckUnknownKeys(*b, {"file", "variant"});
    BaselineSpec baseline;
    baseline.file_text = b->string("file");
    baseline.file = std::filesystem::path(baseline.file_text);
    if (baseline.file.is_relative() && !folder.empty()) baseline.file = folder / baseline.file;
    const std::string which = b->string_or("variant", "table");
    if (which != "table" && which != "spec") b->at("variant").Fail("expected \"table\" or \"spec\", got \"" + which + "\"");
    baseline.use_spec_variant = which == "spec";
    spec.baseline = baseline;
  }
  if (auto s = root.find("start")) {
    spec.start = Choose(*s, kStarts);
    if (spec.start == StartPoint::kBaseline && !spec.baseline)
      s->Fail("start \"baseline\" needs a \"baseline\" gain table");
  }
  return spec;
}

std::string ApplyModelDelay(TuningSpec& spec, const ModelFile& model, const std::string& model_file) {
  if (spec.delays_given || !model.input_delay || model.input_delay->samples == 0) return "";
  const double seconds = model.input_delay->seconds();
  const double samples = std::round(seconds / spec.sample_time);
  if (samples > kMaxMeasurementDelay)
    throw InputError(model_file + ": /input_delay: the identified input delay " + FormatNumber(seconds) + " s is " +
                     FormatNumber(samples) + " controller samples at Ts = " + FormatNumber(spec.sample_time) +
                     " s, more than the " + std::to_string(kMaxMeasurementDelay) +
                     " the sensor model holds; give measurement.delay in " + spec.file);
  const int delay = static_cast<int>(samples);
  spec.delays = {delay};
  spec.measurement.delay = delay;
  return std::to_string(delay) + (delay == 1 ? " sample" : " samples") + ", from " + model_file +
         "'s identified input delay " + FormatNumber(seconds * 1e3) + " ms";
}

TuningSpec ReadSpecFile(const std::filesystem::path& path) {
  const nlohmann::json doc = ParseJsonFile(path);
  return SpecFromJson(doc, path.string(), path.parent_path());
}

nlohmann::json SpecToJson(const TuningSpec& spec) {
  nlohmann::json refs = nlohmann::json::array();
  for (const SpecColumn& c : spec.columns) {
    nlohmann::json r = {{"name", c.name}, {"reference", c.reference.ToString()}};
    nlohmann::json q = nlohmann::json::object();
    if (c.requirements.max_error_percent) q["max_error_percent"] = *c.requirements.max_error_percent;
    if (c.requirements.settling_time) q["settling_time"] = *c.requirements.settling_time;
    if (c.requirements.max_overshoot_percent) q["max_overshoot_percent"] = *c.requirements.max_overshoot_percent;
    if (c.requirements.min_bandwidth) q["min_bandwidth"] = *c.requirements.min_bandwidth;
    if (c.requirements.max_peaking_db) q["max_peaking_db"] = *c.requirements.max_peaking_db;
    if (c.requirements.max_velocity_estimate_error_percent)
      q["max_velocity_estimate_error_percent"] = *c.requirements.max_velocity_estimate_error_percent;
    if (!q.empty()) r["requirements"] = q;
    if (c.objective_overridden) r["objective"] = WeightsToJson(c.objective);
    if (c.variant) r["variant"] = VariantToJson(*c.variant);
    refs.push_back(r);
  }
  nlohmann::json doc = {{"schema", kSpecSchema},
                        {"version", kSpecSchemaVersion},
                        {"sample_time", spec.sample_time},
                        {"saturation", VoltageRangeJson(spec.saturation)},
                        {"measurement",
                         {{"quantization", spec.measurement.quantization},
                          {"noise_std", spec.measurement.noise_std},
                          {"delay", spec.delays}}},
                        {"infeasible", ToString(spec.infeasible)},
                        {"analysis",
                         {{"rounds", spec.analysis.rounds},
                          {"initial_plants", spec.analysis.initial_plants},
                          {"significance", spec.analysis.significance},
                          {"search_evaluations", spec.analysis.search_evaluations}}},
                        {"variant", VariantToJson(spec.variant)},
                        {"search_variants", spec.search_variants},
                        {"references", refs},
                        {"objective", WeightsToJson(spec.objective)},
                        {"seed", spec.seed},
                        {"start", ToString(spec.start)},
                        {"requirements", spec.u_range.symmetric() ? nlohmann::json{{"max_abs_u", spec.u_range.max}}
                                                                  : nlohmann::json{{"u_range", VoltageRangeJson(spec.u_range)}}},
                        {"sweep", spec.sweep.ToString()},
                        {"step_test", spec.step_test.ToString()}};
  if (!spec.description.empty()) doc["description"] = spec.description;
  if (!spec.variant_candidates.empty()) {
    nlohmann::json list = nlohmann::json::array();
    for (const Variant& v : spec.variant_candidates) list.push_back(VariantToJson(v));
    doc["variant_candidates"] = list;
  }
  const RobustnessSpec& r = spec.robustness;
  nlohmann::json robustness = {{"kind", ToString(r.kind)},
                               {"include_nominal", r.include_nominal},
                               {"noise_seeds", r.noise_seeds}};
  if (r.kind == RobustnessKind::kBox) {
    robustness["percent"] = r.percent;
    robustness["parameters"] = r.parameters;
    robustness["corners"] = r.corners;
  }
  if (r.kind == RobustnessKind::kCovariance) robustness["scale"] = r.scale;
  if (r.kind != RobustnessKind::kNominal) robustness["samples"] = r.samples;
  doc["robustness"] = robustness;
  const GainBounds& b = spec.bounds;
  doc["bounds"] = {{"beta", RangeToJson(b.beta)},       {"alpha", RangeToJson(b.alpha)},
                   {"lambda1", RangeToJson(b.lambda1)}, {"lambda2", RangeToJson(b.lambda2)},
                   {"gamma", RangeToJson(b.gamma)},
                   {"lambda1_equals_lambda2", b.lambda1_equals_lambda2},
                   {"theta_max", b.theta_max ? RangeToJson(*b.theta_max) : nlohmann::json(nullptr)}};
  if (b.harmonic_gain) doc["bounds"]["harmonic_gain"] = RangeToJson(*b.harmonic_gain);
  if (b.harmonic_phase) doc["bounds"]["harmonic_phase"] = RangeToJson(*b.harmonic_phase);
  const AlgorithmSpec& a = spec.algorithm;
  doc["algorithm"] = {{"global", ToString(a.global)},
                      {"global_evaluations", a.global_evaluations},
                      {"population", a.population},
                      {"starts", a.starts},
                      {"local", ToString(a.local)},
                      {"local_evaluations", a.local_evaluations},
                      {"local_step", a.local_step},
                      {"xtol", a.xtol}};
  if (spec.baseline)
    doc["baseline"] = {{"file", spec.baseline->file_text.empty() ? spec.baseline->file.string()
                                                                  : spec.baseline->file_text},
                       {"variant", spec.baseline->use_spec_variant ? "spec" : "table"}};
  return doc;
}

void WriteSpecFile(const std::filesystem::path& path, const TuningSpec& spec) {
  const nlohmann::json doc = SpecToJson(spec);
  try {
    SpecFromJson(doc, path.string());
  } catch (const InputError& e) {
    throw InputError(std::string("refusing to write an invalid spec: ") + e.what());
  }
  WriteFileAtomically(path, doc.dump(2) + "\n");
}

}  // namespace piezotune
