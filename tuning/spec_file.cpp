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

// A section whose JSON keys are its fields' names (VisitFields): read and written from
// the one field list.
template <typename T>
std::vector<const char*> FieldNames() {
  std::vector<const char*> names;
  T section{};
  VisitFields([&](const char* name, const auto&) { names.push_back(name); }, section);
  return names;
}

void Read(const JsonView& v, double& out) { out = v.number(); }
void Read(const JsonView& v, int& out) { out = v.count(); }
void Read(const JsonView& v, std::optional<double>& out) { out = v.number(); }
void Read(const JsonView& v, GlobalAlgorithm& out) { out = Choose(v, kGlobals); }
void Read(const JsonView& v, LocalAlgorithm& out) { out = Choose(v, kLocals); }

// The fields `view` gives, over `section`'s defaults; an unknown key fails.
template <typename T>
T SectionFrom(const JsonView& view, T section) {
  CheckUnknownKeys(view, FieldNames<T>());
  VisitFields(
      [&](const char* key, auto& field) {
        if (auto v = view.find(key)) Read(*v, field);
      },
      section);
  return section;
}

void Write(nlohmann::json& out, const char* key, double v) { out[key] = v; }
void Write(nlohmann::json& out, const char* key, int v) { out[key] = v; }
void Write(nlohmann::json& out, const char* key, const std::optional<double>& v) {
  if (v) out[key] = *v;  // only what is set
}
void Write(nlohmann::json& out, const char* key, GlobalAlgorithm v) { out[key] = ToString(v); }
void Write(nlohmann::json& out, const char* key, LocalAlgorithm v) { out[key] = ToString(v); }

template <typename T>
nlohmann::json SectionToJson(const T& section) {
  nlohmann::json out = nlohmann::json::object();
  VisitFields([&](const char* key, const auto& field) { Write(out, key, field); }, section);
  return out;
}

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

ObjectiveSpec ObjectiveFrom(const JsonView& view, ObjectiveSpec base) {
  CheckUnknownKeys(view, {"aggregate", "weights"});
  if (auto a = view.find("aggregate")) base.aggregate = Choose(*a, kAggregates);
  if (auto w = view.find("weights")) base.weights = SectionFrom(*w, base.weights);
  return base;
}

// [lower, upper] (TuningSpec::Validate checks the ends).
Range RangeFrom(const JsonView& view) {
  const auto e = view.elements();
  if (e.size() != 2) view.Fail("expected [lower, upper]");
  return Range{e[0].number(), e[1].number()};
}

nlohmann::json WeightsToJson(const ObjectiveSpec& o) {
  return {{"aggregate", ToString(o.aggregate)}, {"weights", SectionToJson(o.weights)}};
}

nlohmann::json RangeToJson(const Range& r) { return nlohmann::json::array({r.lower, r.upper}); }

}  // namespace

std::string ToString(Aggregate v) { return NameOf(v, kAggregates); }
std::string ToString(RobustnessKind v) { return NameOf(v, kRobustness); }
std::string ToString(GlobalAlgorithm v) { return NameOf(v, kGlobals); }
std::string ToString(LocalAlgorithm v) { return NameOf(v, kLocals); }
std::string ToString(StartPoint v) { return NameOf(v, kStarts); }
std::string ToString(InfeasiblePolicy v) { return NameOf(v, kInfeasible); }

bool ColumnRequirements::empty() const {
  bool none = true;
  VisitFields([&](const char*, const std::optional<double>& v) { none = none && !v; }, *this);
  return none;
}

std::vector<Variant> TuningSpec::variants_to_search() const {
  if (search_variants && !variant_candidates.empty()) return variant_candidates;
  return {variant};
}

namespace {

using detail::Require;
using detail::RequireInRange;
using detail::RequireText;

std::string Indexed(const std::string& field, std::size_t i) { return field + "[" + std::to_string(i) + "]"; }

void ValidateSetting(const TuningSpec& s) {
  detail::RequirePositive(s.sample_time, "TuningSpec::sample_time", "s");
  Require(s.saturation.valid(), "TuningSpec::saturation", s.saturation.max,
          "saturation > 0, or [min, max] with min < max [V]");
  Require(s.u_range.valid(), "TuningSpec::u_range", s.u_range.max,
          "max_abs_u > 0, or u_range [min, max] with min < max [V]");
  detail::Within("TuningSpec::measurement", [&] { s.measurement.Validate(); });
  Require(!s.delays.empty(), "TuningSpec::delays", 0.0, "at least one measurement delay");
  for (std::size_t i = 0; i < s.delays.size(); ++i) {
    const std::string field = Indexed("TuningSpec::delays", i);
    RequireInRange(s.delays[i], 0, kMaxMeasurementDelay, field, "samples");
    RequireText(std::find(s.delays.begin(), s.delays.end(), s.delays[i]) == s.delays.begin() + i, field,
                std::to_string(s.delays[i]) + ", listed before", "each delay listed once");
  }
  RequireText(s.sweep.kind == SignalKind::kSweep, "TuningSpec::sweep", s.sweep.ToString(),
              "a sweep:from=..,to=..,points=.. signal");
  RequireText(s.step_test.kind == SignalKind::kStep, "TuningSpec::step_test", s.step_test.ToString(),
              "a step:height=.. signal");
  RequireText(s.start != StartPoint::kBaseline || s.baseline.has_value(), "TuningSpec::start", "no baseline",
              "a \"baseline\" gain table for start \"baseline\"");
}

void ValidateVariants(const TuningSpec& s) {
  detail::Within("TuningSpec::variant", [&] { s.variant.Validate(); });
  // The internal model of the period is a column's own choice, and needs a period.
  const char* kColumnsOwn = "harmonics = 0 here: give them in a sine column's own variant";
  Require(s.variant.harmonics == 0, "TuningSpec::variant.harmonics", s.variant.harmonics, kColumnsOwn);
  for (std::size_t i = 0; i < s.variant_candidates.size(); ++i) {
    const std::string field = Indexed("TuningSpec::variant_candidates", i);
    detail::Within(field, [&] { s.variant_candidates[i].Validate(); });
    Require(s.variant_candidates[i].harmonics == 0, field + ".harmonics", s.variant_candidates[i].harmonics,
            kColumnsOwn);
  }
  RequireText(!s.search_variants || !s.variant_candidates.empty(), "TuningSpec::search_variants", "true",
              "variant_candidates to search");
}

void ValidateObjective(const ObjectiveSpec& o, const std::string& field) {
  const ObjectiveWeights& w = o.weights;
  const std::pair<const char*, double> weights[] = {
      {"error", w.error},          {"observer_convergence", w.observer_convergence},
      {"settling_time", w.settling_time}, {"overshoot", w.overshoot},
      {"voltage", w.voltage},      {"bandwidth", w.bandwidth}};
  double sum = 0.0;
  for (const auto& [name, weight] : weights) {
    detail::RequireAtLeast(weight, 0, field + ".weights." + name);
    sum += weight;
  }
  Require(sum > 0.0, field + ".weights", sum, "at least one objective weight > 0");
}

void ValidateRequirements(const ColumnRequirements& r, const std::string& field) {
  auto positive = [&](const std::optional<double>& v, const char* name) {
    if (v) detail::RequirePositive(*v, field + "." + name);
  };
  positive(r.max_error_percent, "max_error_percent");
  positive(r.settling_time, "settling_time");
  if (r.max_overshoot_percent) detail::RequireAtLeast(*r.max_overshoot_percent, 0, field + ".max_overshoot_percent");
  positive(r.min_bandwidth, "min_bandwidth");
  if (r.max_peaking_db) RequireInRange(*r.max_peaking_db, -kMaxPeakingDb, kMaxPeakingDb, field + ".max_peaking_db", "dB");
  positive(r.max_velocity_estimate_error_percent, "max_velocity_estimate_error_percent");
}

void ValidateColumn(const TuningSpec& s, std::size_t i) {
  const SpecColumn& c = s.columns[i];
  const std::string field = Indexed("TuningSpec::columns", i);
  RequireText(!c.name.empty(), field + ".name", "\"\"", "a non-empty name");
  for (std::size_t j = 0; j < i; ++j)
    RequireText(s.columns[j].name != c.name, field + ".name", "'" + c.name + "'", "a name no other reference has");
  RequireText(c.reference.kind != SignalKind::kSweep && c.reference.kind != SignalKind::kCsv, field + ".reference",
              c.reference.ToString(), "a sine, step, multisine or chirp reference (one column each)");
  ValidateRequirements(c.requirements, field + ".requirements");
  if (c.objective_overridden) ValidateObjective(c.objective, field + ".objective");
  RequireText(c.objective.weights.bandwidth == 0.0 || c.requirements.min_bandwidth.has_value(),
              field + ".requirements.min_bandwidth", "unset",
              "a target for the objective weight 'bandwidth' (the target it is measured against)");
  if (!c.variant) return;
  detail::Within(field + ".variant", [&] { c.variant->Validate(); });
  if (c.variant->harmonics > 0)
    Require(c.reference.periodic(), field + ".variant.harmonics", c.variant->harmonics,
            "harmonics = 0 for a reference without a period (" + c.reference.ToString() + ")");
}

void ValidateRobustness(const RobustnessSpec& r) {
  RequireInRange(r.percent, 0, kMaxBoxPercent, "TuningSpec::robustness.percent", "%");
  for (std::size_t i = 0; i < r.parameters.size(); ++i)
    RequireText(std::any_of(std::begin(kBoxParameters), std::end(kBoxParameters),
                            [&](const char* k) { return r.parameters[i] == k; }),
                Indexed("TuningSpec::robustness.parameters", i), "'" + r.parameters[i] + "'",
                "one of a, b, dp, A, B, C");
  // A box with its corners may have no random draws; other kinds but nominal need some.
  const bool draws = r.kind == RobustnessKind::kCovariance || (r.kind == RobustnessKind::kBox && !r.corners);
  RequireInRange(r.samples, draws ? 1 : 0, kMaxSamples, "TuningSpec::robustness.samples");
  RequireInRange(r.scale, kMinCovarianceScale, kMaxCovarianceScale, "TuningSpec::robustness.scale",
                 "standard deviations");
  RequireInRange(r.noise_seeds, 1, kMaxNoiseSeeds, "TuningSpec::robustness.noise_seeds");
  RequireText(r.kind != RobustnessKind::kNominal || r.include_nominal, "TuningSpec::robustness.include_nominal",
              "false", "include_nominal = true with kind nominal");
}

void ValidateSearch(const TuningSpec& s) {
  const AlgorithmSpec& a = s.algorithm;
  RequireInRange(a.global_evaluations, 0, kMaxEvaluations, "TuningSpec::algorithm.global_evaluations");
  RequireInRange(a.local_evaluations, 0, kMaxEvaluations, "TuningSpec::algorithm.local_evaluations");
  RequireInRange(a.population, 0, kMaxEvaluations, "TuningSpec::algorithm.population");
  RequireInRange(a.starts, 1, kMaxStarts, "TuningSpec::algorithm.starts");
  RequireInRange(a.local_step, kMinLocalStep, kMaxLocalStep, "TuningSpec::algorithm.local_step", "log10 units");
  RequireInRange(a.xtol, 0, kMaxXtol, "TuningSpec::algorithm.xtol", "log10 units");
  Require((a.global != GlobalAlgorithm::kNone && a.global_evaluations > 0) ||
              (a.local != LocalAlgorithm::kNone && a.local_evaluations > 0),
          "TuningSpec::algorithm", 0.0, "a global or a local stage with evaluations > 0");
  const AnalysisSpec& n = s.analysis;
  RequireInRange(n.rounds, 0, kMaxAnalysisRounds, "TuningSpec::analysis.rounds");
  RequireInRange(n.initial_plants, 0, kMaxSamples, "TuningSpec::analysis.initial_plants");
  RequireInRange(n.significance, 0, kMaxSignificance, "TuningSpec::analysis.significance");
  RequireInRange(n.search_evaluations, 0, kMaxEvaluations, "TuningSpec::analysis.search_evaluations");
}

void ValidateBounds(const GainBounds& b) {
  auto range = [](const Range& r, const char* field) {
    Require(r.lower > 0.0 && r.lower <= r.upper, field, r.lower,
            "0 < lower <= upper = " + FormatNumber(r.upper));
  };
  range(b.beta, "TuningSpec::bounds.beta");
  range(b.alpha, "TuningSpec::bounds.alpha");
  range(b.lambda1, "TuningSpec::bounds.lambda1");
  range(b.lambda2, "TuningSpec::bounds.lambda2");
  range(b.gamma, "TuningSpec::bounds.gamma");
  if (b.theta_max) range(*b.theta_max, "TuningSpec::bounds.theta_max");
  range(b.harmonic_gain_or_default(), "TuningSpec::bounds.harmonic_gain");
  const Range phase = b.harmonic_phase_or_default();
  Require(-kMaxHarmonicPhase <= phase.lower && phase.lower <= phase.upper && phase.upper <= kMaxHarmonicPhase,
          "TuningSpec::bounds.harmonic_phase", phase.lower,
          FormatNumber(-kMaxHarmonicPhase) + " <= lower <= upper = " + FormatNumber(phase.upper) +
              " <= " + FormatNumber(kMaxHarmonicPhase) + " [rad]");
}

}  // namespace

void TuningSpec::Validate() const {
  ValidateSetting(*this);
  ValidateVariants(*this);
  Require(!columns.empty(), "TuningSpec::columns", 0.0, "at least one column (reference)");
  ValidateObjective(objective, "TuningSpec::objective");
  for (std::size_t i = 0; i < columns.size(); ++i) ValidateColumn(*this, i);
  ValidateRobustness(robustness);
  ValidateSearch(*this);
  ValidateBounds(bounds);
}

const SpecColumn& TuningSpec::column(const std::string& name) const {
  for (const auto& c : columns)
    if (c.name == name) return c;
  throw InputError(file + ": no reference named '" + name + "'");
}

namespace {

void MeasurementFrom(const JsonView& m, TuningSpec& spec) {
  CheckUnknownKeys(m, {"quantization", "noise_std", "delay"});
  if (auto v = m.find("quantization")) spec.measurement.quantization = v->number();
  if (auto v = m.find("noise_std")) spec.measurement.noise_std = v->number();
  if (auto v = m.find("delay")) {
    spec.delays.clear();
    if (v->value().is_array()) {
      for (const JsonView& d : v->elements()) spec.delays.push_back(d.count());
    } else {
      spec.delays.push_back(v->count());
    }
    if (!spec.delays.empty()) spec.measurement.delay = spec.delays.front();
    spec.delays_given = true;
  }
}

// The spec-wide variant, the candidates (each a patch of it) and whether to search them;
// returns the spec-wide variant's JSON, which each column's variant patches.
nlohmann::json VariantsFrom(const JsonView& root, TuningSpec& spec) {
  nlohmann::json variant_json = nlohmann::json::object();
  if (auto v = root.find("variant")) {
    spec.variant = VariantFromJson(*v);
    variant_json = v->value();
  }
  if (auto list = root.find("variant_candidates"))
    for (const JsonView& c : list->elements()) spec.variant_candidates.push_back(PatchedVariant(variant_json, c));
  if (auto s = root.find("search_variants")) spec.search_variants = s->boolean();
  return variant_json;
}

SpecColumn ColumnFrom(const JsonView& r, const TuningSpec& spec, const nlohmann::json& variant_json) {
  CheckUnknownKeys(r, {"name", "reference", "requirements", "objective", "variant"});
  SpecColumn c;
  c.name = r.string("name");
  c.reference = SignalFrom(r.at("reference"));
  if (auto q = r.find("requirements")) c.requirements = SectionFrom(*q, ColumnRequirements{});
  c.objective = spec.objective;
  if (auto o = r.find("objective")) {
    c.objective = ObjectiveFrom(*o, spec.objective);
    c.objective_overridden = true;
  }
  if (auto v = r.find("variant")) c.variant = PatchedVariant(variant_json, *v);
  return c;
}

RobustnessSpec RobustnessFrom(const JsonView& rb) {
  CheckUnknownKeys(rb, {"kind", "percent", "parameters", "samples", "scale", "include_nominal", "noise_seeds",
                        "corners"});
  RobustnessSpec r;
  r.kind = Choose(rb.at("kind"), kRobustness);
  if (r.kind == RobustnessKind::kBox) {
    r.percent = rb.at("percent").number();
    if (auto p = rb.find("parameters")) {
      for (const JsonView& name : p->elements()) r.parameters.push_back(name.string());
    } else {
      r.parameters.assign(std::begin(kBoxParameters), std::end(kBoxParameters));
    }
    r.corners = rb.boolean_or("corners", true);
  } else if (auto c = rb.find("corners")) {
    c->Fail("corners are a property of a box (kind \"box\")");
  }
  if (r.kind == RobustnessKind::kCovariance)
    if (auto v = rb.find("scale")) r.scale = v->number();
  if (r.kind != RobustnessKind::kNominal) r.samples = rb.at("samples").count();
  r.include_nominal = rb.boolean_or("include_nominal", true);
  if (auto v = rb.find("noise_seeds")) r.noise_seeds = v->count();
  return r;
}

GainBounds BoundsFrom(const JsonView& b) {
  CheckUnknownKeys(b, {"beta", "alpha", "lambda1", "lambda2", "gamma", "lambda1_equals_lambda2", "theta_max",
                       "harmonic_gain", "harmonic_phase"});
  GainBounds g;
  if (auto v = b.find("beta")) g.beta = RangeFrom(*v);
  if (auto v = b.find("alpha")) g.alpha = RangeFrom(*v);
  if (auto v = b.find("lambda1")) g.lambda1 = RangeFrom(*v);
  if (auto v = b.find("lambda2")) g.lambda2 = RangeFrom(*v);
  if (auto v = b.find("gamma")) g.gamma = RangeFrom(*v);
  g.lambda1_equals_lambda2 = b.boolean_or("lambda1_equals_lambda2", false);
  if (auto v = b.find("theta_max")) g.theta_max = RangeFrom(*v);
  if (auto v = b.find("harmonic_gain")) g.harmonic_gain = RangeFrom(*v);
  if (auto v = b.find("harmonic_phase")) g.harmonic_phase = RangeFrom(*v);
  return g;
}

VoltageRange URangeFrom(const JsonView& q, const VoltageRange& saturation) {
  CheckUnknownKeys(q, {"max_abs_u", "u_range"});
  if (q.has("max_abs_u") && q.has("u_range")) q.at("u_range").Fail("give max_abs_u or u_range, not both");
  if (auto v = q.find("max_abs_u")) return VoltageRange(v->positive());
  if (auto v = q.find("u_range")) {
    if (!v->value().is_array()) v->Fail("expected [min, max] [V]");
    return v->voltage_range();
  }
  return saturation;
}

// A signal given as text, or the default text when the key is absent.
Signal SignalOr(const JsonView& root, const char* key, const char* default_text) {
  const nlohmann::json text = default_text;
  const nlohmann::json* value = root.has(key) ? &root.value().at(key) : &text;
  return SignalFrom(JsonView(*value, root.file(), std::string("/") + key));
}

BaselineSpec BaselineFrom(const JsonView& b, const std::filesystem::path& folder) {
  CheckUnknownKeys(b, {"file", "variant"});
  BaselineSpec baseline;
  baseline.file_text = b.string("file");
  baseline.file = std::filesystem::path(baseline.file_text);
  if (baseline.file.is_relative() && !folder.empty()) baseline.file = folder / baseline.file;
  const std::string which = b.string_or("variant", "table");
  if (which != "table" && which != "spec") b.at("variant").Fail("expected \"table\" or \"spec\", got \"" + which + "\"");
  baseline.use_spec_variant = which == "spec";
  return baseline;
}

std::uint64_t SeedFrom(const JsonView& s) {
  const auto seed = s.integer();
  if (seed < 0) s.Fail("expected a seed >= 0");
  return static_cast<std::uint64_t>(seed);
}

}  // namespace

TuningSpec SpecFromJson(const nlohmann::json& doc, const std::string& file, const std::filesystem::path& folder) {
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
  spec.sample_time = root.number("sample_time");
  spec.saturation = root.at("saturation").voltage_range();
  if (auto m = root.find("measurement")) MeasurementFrom(*m, spec);
  if (auto p = root.find("infeasible")) spec.infeasible = Choose(*p, kInfeasible);
  if (auto a = root.find("analysis")) spec.analysis = SectionFrom(*a, AnalysisSpec{});
  const nlohmann::json variant_json = VariantsFrom(root, spec);
  if (auto o = root.find("objective")) spec.objective = ObjectiveFrom(*o, spec.objective);
  for (const JsonView& r : root.at("references").elements()) spec.columns.push_back(ColumnFrom(r, spec, variant_json));
  if (auto rb = root.find("robustness")) spec.robustness = RobustnessFrom(*rb);
  if (auto b = root.find("bounds")) spec.bounds = BoundsFrom(*b);
  if (auto a = root.find("algorithm")) spec.algorithm = SectionFrom(*a, AlgorithmSpec{});
  if (auto s = root.find("seed")) spec.seed = SeedFrom(*s);
  spec.u_range = spec.saturation;
  if (auto q = root.find("requirements")) spec.u_range = URangeFrom(*q, spec.saturation);
  spec.sweep = SignalOr(root, "sweep", kDefaultSweep);
  spec.step_test = SignalOr(root, "step_test", kDefaultStepTest);
  if (auto b = root.find("baseline")) spec.baseline = BaselineFrom(*b, folder);
  if (auto s = root.find("start")) spec.start = Choose(*s, kStarts);
  // A delay given as one number is delays[0].
  const bool delay_list = root.has("measurement") && root.at("measurement").has("delay") &&
                          root.at("measurement").at("delay").value().is_array();
  ValidateAt(root, [&] { spec.Validate(); },
             {{delay_list ? "delays" : "delays/0", "/measurement/delay"}, {"columns", "/references"},
              {"u_range", "/requirements"}});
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
    if (!c.requirements.empty()) r["requirements"] = SectionToJson(c.requirements);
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
                        {"analysis", SectionToJson(spec.analysis)},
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
  doc["algorithm"] = SectionToJson(spec.algorithm);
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
