// The three files as Python objects: Model (model.json), GainTable (gains.json) and Spec
// (spec.json), each read, built from a dict, turned back into one and written by the
// library's own readers and writers.
#include <pybind11/stl.h>

#include <filesystem>
#include <string>

#include "bindings.hpp"
#include "piezotune/io/sha256.hpp"

namespace piezotune::python {

namespace {

Model ReadModel(const py::object& path) {
  const std::string p = PathText(path);
  return {ReadModelFile(p), p, Sha256OfFile(p)};
}

// A model in memory has no file, so no checksum: a gain table tuned on it names it and
// carries none (as a table whose model was not a file), and no "another model" note is given.
Model ModelFromDict(const py::dict& d, const std::string& name) {
  return {ModelFromJson(FromPython(d, name, ""), name), name, ""};
}

void DefineModel(py::module_& m) {
  py::class_<Model>(m, "Model",
                    "model.json: the plant's parameters (SI), covariance and fit report")
      .def_static("read", &ReadModel, py::arg("path"), "Reads and validates a model.json")
      .def_static("from_dict", &ModelFromDict, py::arg("d"), py::arg("name") = "<dict>",
                  "A model from the dict form of model.json; errors name `name` and the JSON path")
      .def("to_dict", [](const Model& s) { return ToPython(ModelToJson(s.file)); })
      .def(
          "write",
          [](const Model& s, const py::object& path) { WriteModelFile(PathText(path), s.file); },
          py::arg("path"), "Writes atomically (nothing is left behind on failure)")
      .def_property_readonly(
          "parameters", [](const Model& s) { return ToPython(ModelToJson(s.file)["parameters"]); })
      .def_property_readonly("warnings", [](const Model& s) { return s.file.warnings; })
      .def_property_readonly("input_delay",
                             [](const Model& s) -> py::object {
                               if (!s.file.input_delay) return py::none();
                               return py::float_(s.file.input_delay->seconds());
                             })
      .def_property_readonly("name", [](const Model& s) { return s.name; })
      .def_property_readonly("sha256", [](const Model& s) { return s.sha256; })
      .def("__repr__", [](const Model& s) { return "<piezotune.Model " + s.name + ">"; });
}

void DefineGainTable(py::module_& m) {
  py::class_<Gains>(m, "GainTable", "gains.json: one column of tuned gains per reference")
      .def_static(
          "read",
          [](const py::object& path) {
            const std::string p = PathText(path);
            return Gains{ReadGainTable(p), p};
          },
          py::arg("path"))
      .def_static(
          "from_dict",
          [](const py::dict& d, const std::string& name) {
            return Gains{GainTableFromJson(FromPython(d, name, ""), name), name};
          },
          py::arg("d"), py::arg("name") = "<dict>")
      .def("to_dict", [](const Gains& s) { return ToPython(GainTableToJson(s.table)); })
      .def(
          "write",
          [](const Gains& s, const py::object& path) { WriteGainTable(PathText(path), s.table); },
          py::arg("path"))
      .def_property_readonly("columns", [](const Gains& s) { return ColumnNames(s.table.columns); })
      .def_property_readonly("sample_time", [](const Gains& s) { return s.table.sample_time; })
      .def_property_readonly(
          "saturation",
          [](const Gains& s) -> py::object {
            const VoltageRange& u = s.table.saturation;
            if (u.symmetric()) return py::float_(u.max);
            return py::make_tuple(u.min, u.max);
          },
          "U [V] for an amplifier range of +-U, else (u_min, u_max), as gains.json writes it")
      .def_property_readonly(
          "u_min", [](const Gains& s) { return s.table.saturation.min; }, "[V]")
      .def_property_readonly(
          "u_max", [](const Gains& s) { return s.table.saturation.max; }, "[V]")
      .def_property_readonly("complete", [](const Gains& s) { return s.table.complete; })
      .def_property_readonly("name", [](const Gains& s) { return s.name; })
      .def("__repr__", [](const Gains& s) { return "<piezotune.GainTable " + s.name + ">"; });
}

void DefineSpec(py::module_& m) {
  py::class_<Spec>(m, "Spec",
                   "spec.json: what to tune for, on which robust set, under which limits")
      .def_static(
          "read",
          [](const py::object& path) {
            const std::string p = PathText(path);
            return Spec{ReadSpecFile(p), p};
          },
          py::arg("path"))
      .def_static(
          "from_dict",
          [](const py::dict& d, const std::string& name, const py::object& folder) {
            const std::filesystem::path f = folder.is_none()
                                                ? std::filesystem::path()
                                                : std::filesystem::path(PathText(folder));
            return Spec{SpecFromJson(FromPython(d, name, ""), name, f), name};
          },
          py::arg("d"), py::arg("name") = "<dict>", py::arg("folder") = py::none(),
          "`folder`: where relative csv: references are found")
      .def("to_dict", [](const Spec& s) { return ToPython(SpecToJson(s.spec)); })
      .def(
          "write",
          [](const Spec& s, const py::object& path) { WriteSpecFile(PathText(path), s.spec); },
          py::arg("path"))
      .def_property_readonly("columns", [](const Spec& s) { return ColumnNames(s.spec.columns); })
      .def_property_readonly("name", [](const Spec& s) { return s.name; })
      .def("__repr__", [](const Spec& s) { return "<piezotune.Spec " + s.name + ">"; });
}

}  // namespace

void DefineFiles(py::module_& m) {
  DefineModel(m);
  DefineGainTable(m);
  DefineSpec(m);
}

}  // namespace piezotune::python
