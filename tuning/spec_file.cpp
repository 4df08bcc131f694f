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
// Where the defaults a spec may leave out are described, for the lines that say so.
constexpr const char* kDefaultsDoc = "docs/formats.md \"The default variant and search\"";

template <typename E, std::size_t N>
E Choose(const JsonView& view, const NameTable<E, N>& choices) {
  const std::string text = view.string();
  if (const std::optional<E> value = FindByName(text, choices)) return *value;
  view.Fail("'" + text + "' is not one of: " + NameList(choices));
}

constexpr std::pair<const char*, Aggregate> kAggregates[] = {{"worst_case", Aggregate::kWorstCase},
                                                             {"mean", Aggregate::kMean}};
constexpr std::pair<const char*, RobustnessKind> kRobustness[] = {
    {"nominal", RobustnessKind::kNominal},
    {"box", RobustnessKind::kBox},
    {"covariance", RobustnessKind::kCovariance}};
constexpr std::pair<const char*, InfeasiblePolicy> kInfeasible[] = {
    {"error", InfeasiblePolicy::kError}, {"exclude", InfeasiblePolicy::kExclude}};
constexpr std::pair<const char*, StartPoint> kStarts[] = {{"center", StartPoint::kCenter},
                                                          {"baseline", StartPoint::kBaseline}};
constexpr std::pair<const char*, GlobalAlgorithm> kGlobals[] = {
    {"none", GlobalAlgorithm::kNone},
    {"isres", GlobalAlgorithm::kIsres},
    {"orig_direct_l", GlobalAlgorithm::kOrigDirectL},
    {"direct_l", GlobalAlgorithm::kDirectL},
    {"crs2", GlobalAlgorithm::kCrs2},
    {"mlsl_lds", GlobalAlgorithm::kMlslLds},
    {"multistart", GlobalAlgorithm::kMultistart},
    {"cmaes", GlobalAlgorithm::kCmaes}};
constexpr std::pair<const char*, LocalAlgorithm> kLocals[] = {
    {"none", LocalAlgorithm::kNone},
    {"cobyla", LocalAlgorithm::kCobyla},
    {"bobyqa", LocalAlgorithm::kBobyqa},
    {"sbplx", LocalAlgorithm::kSbplx},
    {"neldermead", LocalAlgorithm::kNelderMead}};

// A section whose JSON keys are its fields' names (VisitFields): read and written from
// the one field list.

using piezotune::ReadValue;
void ReadValue(const JsonView& v, GlobalAlgorithm& out) { out = Choose(v, kGlobals); }
void ReadValue(const JsonView& v, LocalAlgorithm& out) { out = Choose(v, kLocals); }

// The fields `view` gives, over `section`'s defaults; an unknown key fails.
template <typename T>
T SectionFrom(const JsonView& view, T section) {
  CheckUnknownKeys(view, FieldNames<T>());
  VisitFields(
      [&](const char* key, auto& field) {
        if (auto v = view.find(key)) ReadValue(*v, field);
      },
      section);
  return section;
}

template <typename T>
void Write(nlohmann::json& out, const char* key, const T& v) {
  out[key] = v;
}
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

bool ColumnRequirements::any_margin() const {
  return min_delay_margin_samples || min_gain_margin_db || min_uncertainty_scale || min_noise_std;
}

std::vector<Variant> TuningSpec::variants_to_search() const {
  if (search_variants && !variant_candidates.empty()) return variant_candidates;
  return {variant};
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
  nlohmann::json variant_json = VariantToJson(spec.variant);
  if (auto v = root.find("variant")) {
    spec.variant = VariantFromJson(*v);
    variant_json = v->value();
  } else {
    spec.defaults_applied.push_back(std::string("variant: not in the spec; using the default "
                                                "tuned variant (") +
                                    kDefaultsDoc + "): " + variant_json.dump());
  }
  if (auto list = root.find("variant_candidates"))
    for (const JsonView& c : list->elements())
      spec.variant_candidates.push_back(PatchedVariant(variant_json, c));
  if (auto s = root.find("search_variants")) spec.search_variants = s->boolean();
  return variant_json;
}

// Column `index` of the spec; a step column of a spec without "variant" that gives none of
// its own runs kDefaultStepVariant (said in spec.defaults_applied).
SpecColumn ColumnFrom(const JsonView& r, std::size_t index, TuningSpec& spec,
                      const nlohmann::json& variant_json, bool variant_given) {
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
  if (auto v = r.find("variant")) {
    c.variant = PatchedVariant(variant_json, *v);
  } else if (!variant_given && c.reference.kind == SignalKind::kStep) {
    c.variant = kDefaultStepVariant;
    spec.defaults_applied.push_back(
        "references[" + std::to_string(index) + "].variant (step column " + c.name +
        "): not in the spec; using the default step variant (" + kDefaultsDoc +
        "): the default tuned variant with \"nominal_term\": \"none\"");
  }
  return c;
}

RobustnessSpec RobustnessFrom(const JsonView& rb) {
  CheckUnknownKeys(rb, {"kind", "percent", "parameters", "samples", "scale", "include_nominal",
                        "noise_seeds", "corners"});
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
  CheckUnknownKeys(b, {"beta", "alpha", "lambda1", "lambda2", "gamma", "lambda1_equals_lambda2",
                       "theta_max", "harmonic_gain", "harmonic_phase"});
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
  if (q.has("max_abs_u") && q.has("u_range"))
    q.at("u_range").Fail("give max_abs_u or u_range, not both");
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
  baseline.folder = folder;
  if (baseline.file.is_relative() && !folder.empty()) baseline.file = folder / baseline.file;
  const std::string which = b.string_or("variant", "table");
  if (which != "table" && which != "spec")
    b.at("variant").Fail("expected \"table\" or \"spec\", got \"" + which + "\"");
  baseline.use_spec_variant = which == "spec";
  return baseline;
}

std::uint64_t SeedFrom(const JsonView& s) {
  const auto seed = s.integer();
  if (seed < 0) s.Fail("expected a seed >= 0");
  return static_cast<std::uint64_t>(seed);
}

}  // namespace

TuningSpec SpecFromJson(const nlohmann::json& doc, const std::string& file,
                        const std::filesystem::path& folder) {
  const JsonView root(doc, file);
  RequireSchema(root, kSpecSchema, kSpecSchemaVersion);
  CheckUnknownKeys(root, {"schema",
                          "version",
                          "description",
                          "sample_time",
                          "saturation",
                          "measurement",
                          "variant",
                          "variant_candidates",
                          "search_variants",
                          "references",
                          "robustness",
                          "objective",
                          "bounds",
                          "algorithm",
                          "seed",
                          "search_seed",
                          "start",
                          "requirements",
                          "sweep",
                          "step_test",
                          "baseline",
                          "units",
                          "infeasible",
                          "analysis",
                          "actuator_gain",
                          "sensitivity_sweep"});
  TuningSpec spec;
  spec.file = file;
  spec.description = root.string_or("description", "");
  spec.sample_time = root.number("sample_time");
  spec.saturation = root.at("saturation").voltage_range();
  if (auto m = root.find("measurement")) MeasurementFrom(*m, spec);
  if (auto p = root.find("infeasible")) spec.infeasible = Choose(*p, kInfeasible);
  if (auto k = root.find("actuator_gain")) spec.actuator_gain = k->number();
  if (auto a = root.find("analysis")) spec.analysis = SectionFrom(*a, AnalysisSpec{});
  const nlohmann::json variant_json = VariantsFrom(root, spec);
  if (auto o = root.find("objective")) spec.objective = ObjectiveFrom(*o, spec.objective);
  for (const JsonView& r : root.at("references").elements())
    spec.columns.push_back(
        ColumnFrom(r, spec.columns.size(), spec, variant_json, root.has("variant")));
  if (auto rb = root.find("robustness")) spec.robustness = RobustnessFrom(*rb);
  if (auto b = root.find("bounds")) spec.bounds = BoundsFrom(*b);
  if (auto a = root.find("algorithm"))
    spec.algorithm = SectionFrom(*a, AlgorithmSpec{});
  else
    spec.defaults_applied.push_back(std::string("algorithm: not in the spec; using the default "
                                                "search (") +
                                    kDefaultsDoc + "): " + SectionToJson(spec.algorithm).dump());
  if (auto s = root.find("seed")) spec.seed = SeedFrom(*s);
  if (auto s = root.find("search_seed")) spec.search_seed = SeedFrom(*s);
  spec.u_range = spec.saturation;
  if (auto q = root.find("requirements")) spec.u_range = URangeFrom(*q, spec.saturation);
  spec.sweep = SignalOr(root, "sweep", kDefaultSweep);
  spec.step_test = SignalOr(root, "step_test", kDefaultStepTest);
  if (root.has("sensitivity_sweep"))
    spec.sensitivity_sweep = SignalOr(root, "sensitivity_sweep", kDefaultSweep);
  if (auto b = root.find("baseline")) spec.baseline = BaselineFrom(*b, folder);
  if (auto s = root.find("start")) spec.start = Choose(*s, kStarts);
  // A delay given as one number is delays[0].
  const bool delay_list = root.has("measurement") && root.at("measurement").has("delay") &&
                          root.at("measurement").at("delay").value().is_array();
  ValidateAt(root, [&] { spec.Validate(); },
             {{delay_list ? "delays" : "delays/0", "/measurement/delay"},
              {"columns", "/references"},
              {"u_range", "/requirements"}});
  return spec;
}

std::string ApplyModelDelay(TuningSpec& spec, const ModelFile& model,
                            const std::string& model_file) {
  if (spec.delays_given || !model.input_delay || model.input_delay->samples == 0) return "";
  const double seconds = model.input_delay->seconds();
  const double samples = model.input_delay->samples_at(spec.sample_time);
  if (samples > kMaxMeasurementDelay)
    throw InputError(model_file + ": /input_delay: the identified input delay " +
                     FormatNumber(seconds) + " s is " + FormatNumber(samples) +
                     " controller samples at Ts = " + FormatNumber(spec.sample_time) +
                     " s, more than the " + std::to_string(kMaxMeasurementDelay) +
                     " the sensor model holds; give measurement.delay in " + spec.file);
  const int delay = static_cast<int>(samples);
  spec.delays = {delay};
  spec.measurement.delay = delay;
  return std::to_string(delay) + (delay == 1 ? " sample" : " samples") + ", from " + model_file +
         "'s identified input delay " + FormatNumber(seconds * 1e3) + " ms";
}

namespace {

std::string Names(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

GainTable ReadBaseline(const TuningSpec& spec) {
  const BaselineSpec& b = *spec.baseline;
  const std::string at = spec.file + ": /baseline/file: ";
  if (!std::filesystem::exists(b.file)) {
    if (!std::filesystem::path(b.file_text).is_relative())
      throw InputError(at + "no file '" + b.file_text + "'");
    const std::filesystem::path folder =
        b.folder.empty() ? std::filesystem::current_path() : std::filesystem::absolute(b.folder);
    throw InputError(at + "no file '" + b.file_text + "' in " + folder.string() +
                     " (a relative baseline.file is read from the spec's folder)");
  }
  GainTable table = ReadGainTable(b.file);
  std::vector<std::string> table_names, spec_names;
  bool any = false;
  for (const GainColumn& t : table.columns) table_names.push_back(t.name);
  for (const SpecColumn& c : spec.columns) {
    spec_names.push_back(c.name);
    any = any || std::find(table_names.begin(), table_names.end(), c.name) != table_names.end();
  }
  if (!any)
    throw InputError(at + "none of the columns of '" + b.file_text + "' (" + Names(table_names) +
                     ") is a reference of the spec (" + Names(spec_names) +
                     "); baseline columns are matched to references by name");
  return table;
}

TuningSpec ReadSpecFile(const std::filesystem::path& path) {
  const nlohmann::json doc = ParseJsonFile(path);
  return SpecFromJson(doc, path.string(), path.parent_path());
}

Signal DefaultSweep() { return ParseSignal(kDefaultSweep, "sweep"); }
Signal DefaultStepTest() { return ParseSignal(kDefaultStepTest, "step_test"); }

nlohmann::json SpecToJson(const TuningSpec& spec) {
  nlohmann::json refs = nlohmann::json::array();
  for (const SpecColumn& c : spec.columns) {
    nlohmann::json r = {{"name", c.name}, {"reference", c.reference.ToString()}};
    if (!c.requirements.empty()) r["requirements"] = SectionToJson(c.requirements);
    if (c.objective_overridden) r["objective"] = WeightsToJson(c.objective);
    if (c.variant) r["variant"] = VariantToJson(*c.variant);
    refs.push_back(r);
  }
  nlohmann::json doc = {
      {"schema", kSpecSchema},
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
      {"requirements", spec.u_range.symmetric()
                           ? nlohmann::json{{"max_abs_u", spec.u_range.max}}
                           : nlohmann::json{{"u_range", VoltageRangeJson(spec.u_range)}}},
      {"sweep", spec.sweep.ToString()},
      {"step_test", spec.step_test.ToString()}};
  if (!spec.description.empty()) doc["description"] = spec.description;
  if (spec.actuator_gain != 1.0) doc["actuator_gain"] = spec.actuator_gain;
  if (spec.search_seed) doc["search_seed"] = *spec.search_seed;
  if (spec.sensitivity_sweep) doc["sensitivity_sweep"] = spec.sensitivity_sweep->ToString();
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
  doc["bounds"] = {
      {"beta", RangeToJson(b.beta)},
      {"alpha", RangeToJson(b.alpha)},
      {"lambda1", RangeToJson(b.lambda1)},
      {"lambda2", RangeToJson(b.lambda2)},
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
