#pragma once
// What the binding files of the Python module share (module.cpp): JSON <-> Python, the
// three files as objects, and one Define function per area, each binding its part.
#include <pybind11/pybind11.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace py = pybind11;

namespace piezotune::python {

// ---- JSON <-> Python ------------------------------------------------------------------

py::object ToPython(const nlohmann::json& j);
// `where` is the JSON path so far, for the message of a value JSON cannot hold.
nlohmann::json FromPython(py::handle h, const std::string& file, const std::string& where);

// ---- the three files as objects ---------------------------------------------------------

std::string PathText(const py::object& path);  // str, bytes or os.PathLike, as a path

struct Model {
  ModelFile file;
  std::string name;    // the path it was read from, or the name given to from_dict
  std::string sha256;  // of that file, or of the dict's canonical JSON
};

struct Gains {
  GainTable table;
  std::string name;
};

struct Spec {
  TuningSpec spec;
  std::string name;
};

// The names of a gain table's or a spec's columns, in order.
template <typename Columns>
std::vector<std::string> ColumnNames(const Columns& columns) {
  std::vector<std::string> names;
  for (const auto& c : columns) names.push_back(c.name);
  return names;
}

// One area each: the files (Model, GainTable, Spec), simulate and batch, identify, tune
// and verify.
void DefineFiles(py::module_& m);
void DefineSimulation(py::module_& m);
void DefineIdentification(py::module_& m);
void DefineTuning(py::module_& m);

}  // namespace piezotune::python
