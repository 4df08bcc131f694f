// identify(): the plant from records given as CSV paths or as arrays, as `piezotune
// identify` fits it.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "interruptible.hpp"
#include "piezotune/error.hpp"
#include "piezotune/identification/fit_report.hpp"
#include "piezotune/identification/grey_box.hpp"
#include "piezotune/identification/identify_inputs.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/sha256.hpp"

namespace piezotune::python {

namespace {

bool IsPath(const py::handle& item) {
  return py::isinstance<py::str>(item) || py::isinstance<py::bytes>(item) ||
         py::hasattr(item, "__fspath__");
}

// The checksum model.json records for a record: of the file, or of the samples in memory.
std::string RecordChecksum(const py::handle& item, const Record& r) {
  if (IsPath(item)) return Sha256OfFile(r.file);
  std::string bytes;
  for (const std::vector<double>* v : {&r.t, &r.u, &r.y})
    bytes.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(double));
  return Sha256Hex(bytes);
}

Record ToRecord(const py::handle& item, std::size_t index, const CsvOptions& csv) {
  if (IsPath(item)) return ReadRecord(PathText(py::reinterpret_borrow<py::object>(item)), csv);
  const std::string name = "record " + std::to_string(index);
  auto column = [&](const char* key, int position) {
    py::object v = py::isinstance<py::dict>(item)
                       ? py::reinterpret_borrow<py::dict>(item)[key]
                       : py::reinterpret_borrow<py::object>(item)[py::int_(position)];
    return py::array_t<double, py::array::c_style | py::array::forcecast>(v)
        .cast<std::vector<double>>();
  };
  try {
    return RecordFromSamples(name, column("t", 0), column("u", 1), column("y", 2), csv);
  } catch (const py::error_already_set&) {
    throw InputError(name +
                     ": expected a CSV path, a dict with arrays t, u, y or a tuple (t, u, y)");
  }
}

// The records to fit and the held-out ones, each with its checksum.
identification::IdentifyRecords ToRecords(const py::list& data, const py::list& validate,
                                          const CsvOptions& csv) {
  identification::IdentifyRecords records;
  std::size_t index = 0;
  for (const auto& [items, set] :
       {std::pair{&data, &records.fit}, std::pair{&validate, &records.held_out}})
    for (const auto& item : *items) {
      set->push_back(ToRecord(item, index++, csv));
      records.checksums.push_back(RecordChecksum(item, set->back()));
    }
  return records;
}

struct Identification {
  Model model;
  std::string report;
  bool written = true;  // false: armax without a continuous model (identify writes nothing)
};

Identification Identify(const py::list& data, const py::list& validate,
                        const std::string& structure, const std::string& armax,
                        const py::object& initial, const std::vector<std::string>& fixed, int creep,
                        int max_delay, int threads, const py::object& intersample, bool resample,
                        const std::string& time_column, const std::string& input_column,
                        const std::string& output_column, const std::string& time_unit,
                        const std::string& input_unit, const std::string& output_unit) {
  // The CSV reader's options, named as identify()'s arguments (and as the library's messages).
  CsvOptions csv;
  csv.time_column = time_column;
  csv.input_column = input_column;
  csv.output_column = output_column;
  csv.time_unit = time_unit;
  csv.input_unit = input_unit;
  csv.output_unit = output_unit;
  csv.resample = resample;
  identification::IdentificationOptions options =
      identification::ToIdentificationOptions({structure, armax, fixed, creep, max_delay, threads});
  std::optional<SourceFile> initial_source;
  if (!initial.is_none()) {
    const Model& start = initial.cast<const Model&>();
    options.initial = start.file.parameters;
    initial_source = SourceFile{start.name, start.sha256, {}, ""};
  }
  identification::IdentifyRecords records = ToRecords(data, validate, csv);
  const std::vector<SourceFile> sources = identification::IdentifySources(
      records,
      py::isinstance<py::str>(intersample)
          ? std::vector<std::string>{intersample.cast<std::string>()}
          : intersample.cast<std::vector<std::string>>(),
      initial_source);
  const identification::IdentificationResult result = RunInterruptibly(
      [&] { return identification::Identify(records.fit, records.held_out, options); });
  const std::string description = identification::IdentifiedDescription(
      "piezotune.identify(structure=" + structure + ")", records.fit);
  // In memory, like a model from a dict: named, without a file's checksum.
  return {{identification::ToModelFile(result, sources, description), "<identified>", ""},
          identification::FormatFitReport(result),
          identification::HasModel(result)};
}

}  // namespace

void DefineIdentification(py::module_& m) {
  py::class_<Identification>(m, "Identification", "What identify() found")
      .def_readonly("model", &Identification::model)
      .def_readonly("report", &Identification::report, "the fit report `piezotune identify` prints")
      .def_readonly(
          "usable", &Identification::written,
          "False for an ARMAX fit without a continuous-time plant (identify writes no model)");
  m.def("identify", &Identify, py::arg("data"), py::arg("validate") = py::list(), py::kw_only(),
        py::arg("structure") = "joint", py::arg("armax") = "2,2,2,1",
        py::arg("initial") = py::none(), py::arg("fixed") = std::vector<std::string>{},
        py::arg("creep") = 0, py::arg("max_delay") = 0, py::arg("threads") = 0,
        py::arg("intersample") = "zoh", py::arg("resample") = false, py::arg("time_column") = "",
        py::arg("input_column") = "", py::arg("output_column") = "", py::arg("time_unit") = "",
        py::arg("input_unit") = "", py::arg("output_unit") = "",
        "Fits the plant (as `piezotune identify`) to records, each a CSV path, a dict {t, u, y} or "
        "a tuple (t, u, y) of arrays in SI units (s, V, m); `validate`: held-out records. "
        "`intersample`: 'zoh' or 'foh' for all records, or a list with one per record (data, then "
        "validate). The CSV files' columns and units, as identify's --time-col ... --output-unit: "
        "`time_column`, `input_column`, `output_column` (the header's name; default: found by "
        "name), `time_unit` (s, ms, us, ns), `input_unit` (V, mV, kV), `output_unit` (m, mm, um, "
        "nm), each needed when the header gives no unit. Returns an Identification (model, "
        "report).");
}

}  // namespace piezotune::python
