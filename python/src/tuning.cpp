// tune() and verify(): the gain tuning of a spec on a model, and the check of a gain table
// against a spec, as `piezotune tune` and `piezotune verify` do them.
#include <pybind11/stl.h>

#include <cstdint>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>

#include "bindings.hpp"
#include "interruptible.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/report/verify.hpp"
#include "piezotune/tuning/gain_table_export.hpp"
#include "piezotune/tuning/margins.hpp"
#include "piezotune/tuning/sensitivity.hpp"
#include "piezotune/tuning/tune_run.hpp"
#include "piezotune/tuning/tune_summary.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune::python {

namespace {

struct TuneOutcome {
  std::optional<Gains> table;
  bool refused = false, feasible = false, complete = true;
  std::string summary;
  py::list infeasible;
  int evaluations = 0;
  double wall_seconds = 0.0;
};

struct VerifyOutcome {
  report::VerifyResult result;
  bool passed() const { return result.all_pass; }
};

// The outcome of a tune: what `piezotune tune` prints, and the table it would write.
TuneOutcome ToOutcome(const TuningSpec& spec, const Spec& spec_in, const Model& model,
                      const TuneResult& result, bool stopped, const std::string& delay_source,
                      int threads) {
  TuneOutcome out;
  out.refused = result.refused;
  out.feasible = result.feasible;
  out.complete = result.complete && !stopped;
  out.evaluations = result.evaluations;
  out.wall_seconds = result.wall_seconds;
  for (const InfeasiblePlant& p : result.infeasible)
    out.infeasible.append(py::dict(py::arg("column") = p.column, py::arg("plant") = p.plant,
                                   py::arg("bound_V") = p.bound));
  std::ostringstream text;
  if (result.refused)
    PrintInfeasiblePlants(text, spec, result);
  else
    PrintTuneSummary(text, spec, model.file, spec_in.name, model.name, result,
                     {!out.complete, delay_source, threads});
  // As the command line: a complete run with an infeasible column has no table; a stopped
  // one keeps its feasible columns, marked incomplete.
  if (HasGainTable(result, !out.complete))
    out.table = Gains{MakeGainTable(spec, model.name, model.sha256, result), "<tuned>"};
  out.summary = text.str();
  return out;
}

TuneOutcome RunTune(const Spec& spec_in, const Model& model, int threads,
                    std::optional<std::uint64_t> seed, const py::object& progress) {
  TuningSpec spec = spec_in.spec;
  const std::string delay_source = ApplyModelDelay(spec, model.file, model.name);
  if (seed) spec.search_seed = *seed;
  Callback callback(progress);
  TuneOptions options;
  options.threads = threads;
  options.stop = callback.stop();
  options.progress = [&callback](const TuneProgress& p) {
    callback(WorkShare(p), ProgressText(p));
  };
  const TuneResult result = RunInterruptibly(
      [&] { return Tune(spec, model.file, model.name, options); }, callback.stop());
  callback.Rethrow();
  return ToOutcome(spec, spec_in, model, result, callback.stopped(), delay_source, threads);
}

VerifyOutcome RunVerify(const Model& model, const Gains& gains, const Spec& spec_in, int threads,
                        bool margins, bool sensitivity, const py::object& progress) {
  TuningSpec spec = spec_in.spec;
  const std::string delay_source = ApplyModelDelay(spec, model.file, model.name);
  Callback callback(progress);
  report::VerifyOptions options;
  options.threads = threads;
  options.margins = margins;
  options.sensitivity = sensitivity;
  options.progress.mode = ProgressMode::kSilent;
  options.progress.listener = [&callback](std::int64_t done, std::int64_t total,
                                          std::string_view detail) {
    callback(total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 0.0,
             std::string(detail));
  };
  VerifyOutcome out;
  out.result = RunInterruptibly(
      [&] { return report::VerifyGainTable(model.file, model.name, gains.table, spec, options); });
  callback.Rethrow();
  if (!delay_source.empty()) out.result.notes.push_back("measurement delay " + delay_source);
  if (const std::string note = OtherModelNote(gains.table, gains.name, model.name, model.sha256);
      !note.empty())
    out.result.notes.push_back(note);
  if (!gains.table.complete)
    out.result.notes.push_back(gains.name + " is marked incomplete (an interrupted tune)");
  return out;
}

// Column name -> `to_json` of its entry, as `verify --json` writes a per-column block.
template <class PerColumn, class ToJson>
py::dict ByColumn(const std::vector<PerColumn>& entries, ToJson to_json) {
  py::dict out;
  for (const PerColumn& e : entries) out[py::str(e.column)] = ToPython(to_json(e));
  return out;
}

void DefineTune(py::module_& m) {
  py::class_<TuneOutcome>(m, "TuneOutcome", "What tune() did")
      .def_property_readonly(
          "table",
          [](const TuneOutcome& o) -> py::object {
            if (!o.table) return py::none();
            return py::cast(*o.table);
          },
          "the gain table (None when refused, or when no column is feasible)")
      .def_readonly("refused", &TuneOutcome::refused,
                    "plants above U and \"infeasible\": \"error\"")
      .def_readonly("feasible", &TuneOutcome::feasible)
      .def_readonly("complete", &TuneOutcome::complete,
                    "False when stopped by the progress callback")
      .def_readonly("summary", &TuneOutcome::summary, "what `piezotune tune` prints")
      .def_readonly("infeasible", &TuneOutcome::infeasible)
      .def_readonly("evaluations", &TuneOutcome::evaluations)
      .def_readonly("wall_seconds", &TuneOutcome::wall_seconds);
  m.def("tune", &RunTune, py::arg("spec"), py::arg("model"), py::kw_only(), py::arg("threads") = 0,
        py::arg("seed") = py::none(), py::arg("progress") = py::none(),
        "Tunes every spec reference (as `piezotune tune`). `progress(fraction, detail)` is called "
        "as the search "
        "goes (from worker threads, one call at a time); returning False stops it, and the outcome "
        "keeps the "
        "feasible columns found so far with complete = False. An exception it raises stops the run "
        "and is "
        "re-raised.");
}

void DefineVerify(py::module_& m) {
  py::class_<VerifyOutcome>(m, "VerifyOutcome", "What verify() found")
      .def_property_readonly("passed", &VerifyOutcome::passed)
      .def_property_readonly(
          "table", [](const VerifyOutcome& o) { return report::VerifyTable(o.result); },
          "the table `piezotune verify` prints")
      .def(
          "to_dict",
          [](const VerifyOutcome& o) { return ToPython(report::VerifyToJson(o.result)); },
          "the JSON of `piezotune verify --json`, without the file names")
      .def_property_readonly(
          "margins",
          [](const VerifyOutcome& o) { return ByColumn(o.result.margins, MarginsToJson); },
          "per column, its margins as `piezotune verify --margins --json` writes them under "
          "\"margins\" (empty without margins=True, unless the spec requires a margin)")
      .def_property_readonly(
          "sensitivity",
          [](const VerifyOutcome& o) { return ByColumn(o.result.sensitivity, SensitivityToJson); },
          "per column, its S and T as `piezotune verify --sensitivity --json` writes them under "
          "\"sensitivity\" (empty without sensitivity=True, unless the spec bounds "
          "max_sensitivity_db)");
  m.def("verify", &RunVerify, py::arg("model"), py::arg("gains"), py::arg("spec"), py::kw_only(),
        py::arg("threads") = 0, py::arg("margins") = false, py::arg("sensitivity") = false,
        py::arg("progress") = py::none(),
        "Checks a gain table against a spec over its robust set (as `piezotune verify`). "
        "margins=True also finds every column's delay, gain, uncertainty and noise margins "
        "(as `verify --margins`; .margins), sensitivity=True every column's sensitivity S and "
        "complementary sensitivity T over the robust set (as `verify --sensitivity`; "
        ".sensitivity). `progress(fraction, detail)` is told after each "
        "column.");
}

}  // namespace

void DefineTuning(py::module_& m) {
  DefineTune(m);
  DefineVerify(m);
}

}  // namespace piezotune::python
