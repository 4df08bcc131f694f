#include "piezotune/io/model_file.hpp"

#include <cmath>

#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune {

ModelFile ReadModelFile(const std::filesystem::path& path) {
  return ModelFromJson(ParseJsonFile(path), path.string());
}

ModelFile ModelFromJson(const nlohmann::json& doc, const std::string& file) {
  const JsonView root(doc, file);
  RequireSchema(root, kModelSchema, kModelSchemaVersion);
  // A typo in an optional field must not pass as its default (docs/formats.md lists them).
  CheckUnknownKeys(root, {"schema", "version", "units", "description", "parameters", "covariance",
                          "fit_report", "sources", "input_delay", "warnings", "toolkit_version"});
  ModelFile model;
  const JsonView p = root.at("parameters");
  CheckUnknownKeys(p, {"a", "b", "dp", "A", "B", "C", "U", "creep"});
  PlantParameters& q = model.parameters;
  q.a = p.number("a");
  q.b = p.number("b");
  q.dp = p.number("dp");
  q.A = p.number("A");
  q.B = p.number("B");
  q.C = p.number("C");
  q.U = p.at("U").voltage_range();
  if (const auto creep = p.find("creep")) {
    for (const JsonView& element : creep->elements()) {
      CreepElement c;
      CheckUnknownKeys(element, {"tau", "k"});
      c.tau = element.number("tau");
      c.k = element.number("k");
      q.creep.push_back(c);
    }
  }
  ValidateAt(p, [&] { q.Validate(); });
  if (const auto cov = root.find("covariance")) {
    CheckUnknownKeys(*cov, {"parameters", "matrix"});
    for (const JsonView& name : cov->at("parameters").elements())
      model.covariance.names.push_back(name.string());
    const auto rows = cov->at("matrix").elements();
    if (rows.size() != model.covariance.names.size())
      cov->at("matrix").Fail("expected " + std::to_string(model.covariance.names.size()) + " rows");
    for (const JsonView& row : rows) {
      std::vector<double> values;
      for (const JsonView& v : row.elements()) values.push_back(v.number());
      if (values.size() != rows.size())
        row.Fail("expected " + std::to_string(rows.size()) + " columns");
      model.covariance.matrix.push_back(values);
    }
  }
  if (root.has("fit_report")) model.fit_report = doc.at("fit_report");
  if (const auto sources = root.find("sources")) {
    for (const JsonView& s : sources->elements()) {
      CheckUnknownKeys(s, {"file", "sha256", "columns", "intersample"});
      SourceFile source{
          s.string("file"), s.string_or("sha256", ""), {}, s.string_or("intersample", "")};
      if (!source.intersample.empty() && source.intersample != "zoh" && source.intersample != "foh")
        s.at("intersample").Fail("expected zoh or foh");
      if (const auto columns = s.find("columns"))
        for (const char* role : {"time", "input", "output"})
          if (const auto c = columns->find(role))
            source.columns.push_back({role, c->string("name"), c->string("unit")});
      model.sources.push_back(source);
    }
  }
  if (const auto delay = root.find("input_delay")) {
    CheckUnknownKeys(*delay, {"samples", "sample_time", "seconds"});
    InputDelay d;
    const auto samples = delay->at("samples").integer();
    if (samples < 0 || samples > 1000) delay->at("samples").Fail("expected 0..1000 samples");
    d.samples = static_cast<int>(samples);
    d.sample_time = delay->positive("sample_time");
    model.input_delay = d;
  }
  if (const auto warnings = root.find("warnings"))
    for (const JsonView& w : warnings->elements()) model.warnings.push_back(w.string());
  model.description = root.string_or("description", "");
  try {
    q.Validate();
  } catch (const std::invalid_argument& e) {
    root.at("parameters").Fail(e.what());
  }
  return model;
}

nlohmann::json ModelToJson(const ModelFile& model) {
  const PlantParameters& q = model.parameters;
  nlohmann::json creep = nlohmann::json::array();
  for (const auto& c : q.creep) creep.push_back({{"tau", c.tau}, {"k", c.k}});
  nlohmann::json doc = {
      {"schema", kModelSchema},
      {"version", kModelSchemaVersion},
      {"units", "SI: a [s^2], b [s], dp [m/V], A [m/V], B [1/V], C [1/V], U [V], tau [s], k [m/V]"},
      {"parameters",
       {{"a", q.a},
        {"b", q.b},
        {"dp", q.dp},
        {"A", q.A},
        {"B", q.B},
        {"C", q.C},
        {"U", VoltageRangeJson(q.U)},
        {"creep", creep}}},
  };
  if (!model.description.empty()) doc["description"] = model.description;
  if (!model.covariance.empty())
    doc["covariance"] = {{"parameters", model.covariance.names},
                         {"matrix", model.covariance.matrix}};
  if (!model.fit_report.is_null()) doc["fit_report"] = model.fit_report;
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& s : model.sources) {
    nlohmann::json source = {{"file", s.file}, {"sha256", s.sha256}};
    for (const SourceColumn& c : s.columns)
      source["columns"][c.role] = {{"name", c.name}, {"unit", c.unit}};
    if (!s.intersample.empty()) source["intersample"] = s.intersample;
    sources.push_back(source);
  }
  doc["sources"] = sources;
  if (model.input_delay)
    doc["input_delay"] = {{"samples", model.input_delay->samples},
                          {"sample_time", model.input_delay->sample_time},
                          {"seconds", model.input_delay->seconds()}};
  if (!model.warnings.empty()) doc["warnings"] = model.warnings;
  doc["toolkit_version"] = ToolkitVersion();
  return doc;
}

void WriteModelFile(const std::filesystem::path& path, const ModelFile& model) {
  model.parameters.Validate();
  for (const auto& row : model.covariance.matrix)
    for (double v : row)
      if (!std::isfinite(v))
        throw InputError(path.string() +
                         ": /covariance/matrix: refusing to write a non-finite value");
  WriteFileAtomically(path, ModelToJson(model).dump(2) + "\n");
}

}  // namespace piezotune
