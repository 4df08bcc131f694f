// The Python module piezotune._piezotune (docs/python.md): the library's own readers,
// simulator, batch runner, identification, tuner and verify, with numpy arrays in and
// out. Nothing here re-implements an equation: every call goes to the C++ function the
// command line uses. Long calls release the GIL; the batch runs on TBB's threads and in
// SIMD lanes. InputError (bad input, exit code 2 on the command line) becomes
// piezotune.InputError, a ValueError with the same one-line message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "piezotune/error.hpp"
#include "piezotune/identification/fit_report.hpp"
#include "piezotune/identification/grey_box.hpp"
#include "piezotune/io/csv.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/results_io.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/report/verify.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/simulator.hpp"
#include "piezotune/tuning/gain_table_export.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tune_summary.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace py = pybind11;

namespace piezotune::python {

namespace {

// ---- JSON <-> Python ------------------------------------------------------------------

py::object ToPython(const nlohmann::json& j) {
  using T = nlohmann::json::value_t;
  switch (j.type()) {
    case T::null: return py::none();
    case T::boolean: return py::bool_(j.get<bool>());
    case T::number_integer: return py::int_(j.get<std::int64_t>());
    case T::number_unsigned: return py::int_(j.get<std::uint64_t>());
    case T::number_float: return py::float_(j.get<double>());
    case T::string: return py::str(j.get_ref<const std::string&>());
    case T::array: {
      py::list list;
      for (const auto& e : j) list.append(ToPython(e));
      return list;
    }
    case T::object: {
      py::dict dict;
      for (const auto& [key, value] : j.items()) dict[py::str(key)] = ToPython(value);
      return dict;
    }
    default: throw std::logic_error("ToPython: a JSON value without a Python form");
  }
}

// `where` is the JSON path so far, for the message of a value JSON cannot hold.
nlohmann::json FromPython(py::handle h, const std::string& file, const std::string& where) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) {
    try {
      return h.cast<std::int64_t>();
    } catch (const py::cast_error&) {
      throw InputError(file, where, "integer out of the range of a 64-bit integer");
    }
  }
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    nlohmann::json object = nlohmann::json::object();
    for (const auto& [key, value] : h.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key))
        throw InputError(file, where.empty() ? "/" : where, "keys must be strings, got " + std::string(py::repr(key)));
      const std::string name = key.cast<std::string>();
      object[name] = FromPython(value, file, where + "/" + name);
    }
    return object;
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    nlohmann::json array = nlohmann::json::array();
    std::size_t i = 0;
    for (const auto& e : h) array.push_back(FromPython(e, file, where + "/" + std::to_string(i++)));
    return array;
  }
  if (py::hasattr(h, "tolist"))  // numpy arrays and scalars
    return FromPython(h.attr("tolist")(), file, where);
  throw InputError(file, where.empty() ? "/" : where,
                   "a " + py::type::of(h).attr("__name__").cast<std::string>() + " has no JSON form");
}

// ---- the three files as objects ---------------------------------------------------------

std::string PathText(const py::object& path) { return py::str(py::module_::import("os").attr("fsdecode")(path)); }

struct Model {
  ModelFile file;
  std::string name;    // the path it was read from, or the name given to from_dict
  std::string sha256;  // of that file, or of the dict's canonical JSON
};

Model ReadModel(const py::object& path) {
  const std::string p = PathText(path);
  return {ReadModelFile(p), p, Sha256OfFile(p)};
}

// A model in memory has no file, so no checksum: a gain table tuned on it names it and
// carries none (as a table whose model was not a file), and no "another model" note is given.
Model ModelFromDict(const py::dict& d, const std::string& name) {
  return {ModelFromJson(FromPython(d, name, ""), name), name, ""};
}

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

// ---- scenarios ------------------------------------------------------------------------

// simulate() holds its trace: 12 doubles a sample, 4.8 GB at this many samples.
constexpr std::int64_t kMaxTraceSamples = 50'000'000;

// A plant parameter by name: "U" sets the range to +-U, "U_min" and "U_max" one end.
using PlantSetter = void (*)(PlantParameters&, double);
constexpr std::pair<const char*, PlantSetter> kPlantFields[] = {
    {"a", [](PlantParameters& p, double v) { p.a = v; }},
    {"b", [](PlantParameters& p, double v) { p.b = v; }},
    {"dp", [](PlantParameters& p, double v) { p.dp = v; }},
    {"A", [](PlantParameters& p, double v) { p.A = v; }},
    {"B", [](PlantParameters& p, double v) { p.B = v; }},
    {"C", [](PlantParameters& p, double v) { p.C = v; }},
    {"U", [](PlantParameters& p, double v) { p.U = VoltageRange(v); }},
    {"U_min", [](PlantParameters& p, double v) { p.U.min = v; }},
    {"U_max", [](PlantParameters& p, double v) { p.U.max = v; }}};

PlantSetter PlantField(const std::string& name, const std::string& where) {
  for (const auto& [n, setter] : kPlantFields)
    if (name == n) return setter;
  throw InputError(where + ": unknown plant parameter '" + name + "' (expected a, b, dp, A, B, C, U, U_min or U_max)");
}

LaneIsa ParseLanes(const std::string& text) {
  for (LaneIsa isa : {LaneIsa::kAuto, LaneIsa::kScalar, LaneIsa::kSse2, LaneIsa::kAvx2, LaneIsa::kAvx512})
    if (text == ToString(isa)) return isa;
  throw InputError("lanes: '" + text + "' is not one of: auto, scalar, sse2, avx2, avx512");
}

struct RunSettings {
  std::optional<std::string> reference;
  std::optional<double> duration, sample_time, quantization, noise_std;
  std::optional<int> delay;
  py::object variant;  // None or a dict merged over the column's variant
};

// The closed loop of one gain-table column on the model, as `piezotune simulate` builds it.
Scenario ColumnScenario(const Model& model, const Gains& gains, const std::string& column,
                        const RunSettings& s) {
  const GainColumn& c = gains.table.column(column);
  Scenario base = ScenarioForColumn(model.file.parameters, gains.table, c);
  if (s.reference) base.reference = ParseSignal(*s.reference, "reference");
  if (base.reference.kind == SignalKind::kSweep)
    throw InputError("reference: a sweep is a set of runs; give its sines to batch() instead");
  if (base.reference.kind == SignalKind::kCsv) LoadCsvReference(base.reference);
  base.duration = s.duration ? *s.duration : DefaultDuration(base.reference);
  if (s.sample_time) base.sample_time = *s.sample_time;
  if (s.quantization) base.measurement.quantization = *s.quantization;
  if (s.noise_std) base.measurement.noise_std = *s.noise_std;
  if (s.delay) base.measurement.delay = *s.delay;
  if (!s.variant.is_none()) {
    const nlohmann::json patch = FromPython(s.variant, "variant", "");
    if (!patch.is_object()) throw InputError("variant: expected a dict such as {'control_law': 'lyapunov'}");
    base.variant = PatchedVariant(VariantToJson(base.variant), JsonView(patch, "variant"));
  }
  return base;
}

// ScenarioMetrics as a dict of floats (NaN where not measured), from the JSON form
// the command line writes, so the names are the same.
py::dict ResultDict(const ScenarioResult& result) { return ToPython(ResultToJson(result)); }

// ---- progress callbacks -------------------------------------------------------------------

// Calls a Python progress callback from the worker thread that reports, with the GIL.
// The first exception it raises is kept (rethrown when the call returns) and stops the
// work; so does a return value of False.
class Callback {
 public:
  explicit Callback(py::object f) : f_(std::move(f)) {}
  void operator()(double fraction, const std::string& detail) {
    if (f_.is_none() || stop_.load()) return;
    py::gil_scoped_acquire gil;
    try {
      const py::object r = f_(fraction, detail);
      if (!r.is_none() && !PyObject_IsTrue(r.ptr())) stop_ = true;  // False, numpy.False_, 0
    } catch (py::error_already_set& e) {
      error_ = std::make_unique<py::error_already_set>(std::move(e));
      stop_ = true;
    }
  }
  std::atomic<bool>* stop() { return &stop_; }
  bool stopped() const { return stop_.load(); }
  void Rethrow() {  // with the GIL held
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
  }

 private:
  py::object f_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<py::error_already_set> error_;
};

// Runs `work` with the GIL released on a thread of its own while this thread waits,
// checking for Python signals every 50 ms. Ctrl-C sets *stop (if given: the tuner's stop
// flag) and its KeyboardInterrupt is raised once the work has returned; without a stop
// flag the work runs to its end first. Returns the work's result, or rethrows its error.
template <typename F>
auto RunInterruptibly(F work, std::atomic<bool>* stop = nullptr) {
  using Result = decltype(work());
  std::optional<Result> result;
  std::exception_ptr failure;
  std::mutex mutex;
  std::condition_variable finished;
  bool done = false, interrupted = false;
  {
    py::gil_scoped_release release;
    std::thread worker([&] {
      try {
        result.emplace(work());
      } catch (...) {
        failure = std::current_exception();
      }
      const std::lock_guard lock(mutex);
      done = true;
      finished.notify_one();
    });
    std::unique_lock lock(mutex);
    while (!finished.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) {
      if (interrupted) continue;
      lock.unlock();
      {
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {  // the error (KeyboardInterrupt) stays set
          interrupted = true;
          if (stop) stop->store(true);
        }
      }
      lock.lock();
    }
    lock.unlock();
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  if (failure) std::rethrow_exception(failure);
  return std::move(*result);
}

// ---- identify, tune, verify ---------------------------------------------------------------

bool IsPath(const py::handle& item) {
  return py::isinstance<py::str>(item) || py::isinstance<py::bytes>(item) || py::hasattr(item, "__fspath__");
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
    py::object v = py::isinstance<py::dict>(item) ? py::reinterpret_borrow<py::dict>(item)[key]
                                                   : py::reinterpret_borrow<py::object>(item)[py::int_(position)];
    return py::array_t<double, py::array::c_style | py::array::forcecast>(v).cast<std::vector<double>>();
  };
  try {
    return RecordFromSamples(name, column("t", 0), column("u", 1), column("y", 2), csv);
  } catch (const py::error_already_set&) {
    throw InputError(name + ": expected a CSV path, a dict with arrays t, u, y or a tuple (t, u, y)");
  }
}

// The arguments of batch(): each a 1-D array of the batch's length or a scalar for every
// run. The first array sets the length; an empty one is refused (a batch has a run).
class BatchArguments {
 public:
  std::vector<double> Numbers(const py::handle& value, const std::string& what) {
    py::array a = Array(value, what);
    const char kind = a.dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
      throw InputError(what + ": expected numbers, got an array of dtype " + std::string(py::str(a.dtype())));
    return Values<double>(a, what);
  }
  // Sensor-noise seeds: integers 0 .. 2^64 - 1.
  std::vector<std::uint64_t> Seeds(const py::handle& value) {
    py::array a = Integers(value, "seeds");
    if (a.dtype().kind() == 'u') return Values<std::uint64_t>(a, "seeds");
    std::vector<std::uint64_t> out;
    std::size_t i = 0;
    for (const std::int64_t v : Values<std::int64_t>(a, "seeds")) {
      if (v < 0) throw InputError("seeds[" + std::to_string(i) + "] = " + std::to_string(v) + ": expected >= 0");
      out.push_back(static_cast<std::uint64_t>(v));
      ++i;
    }
    return out;
  }
  // Measurement delays [samples], checked before they are narrowed to int.
  std::vector<std::int64_t> Delays(const py::handle& value) {
    py::array a = Integers(value, "delays");
    std::vector<std::int64_t> out;
    if (a.dtype().kind() == 'u') {
      for (const std::uint64_t v : Values<std::uint64_t>(a, "delays"))
        out.push_back(v > static_cast<std::uint64_t>(kMaxMeasurementDelay) ? kMaxMeasurementDelay + 1
                                                                           : static_cast<std::int64_t>(v));
    } else {
      out = Values<std::int64_t>(a, "delays");
    }
    for (std::size_t i = 0; i < out.size(); ++i)
      if (out[i] < 0 || out[i] > kMaxMeasurementDelay)
        throw InputError("delays[" + std::to_string(i) + "]: expected 0.." + std::to_string(kMaxMeasurementDelay) +
                         " samples");
    return out;
  }
  std::size_t length() const { return n_.value_or(1); }

 private:
  py::array Array(const py::handle& value, const std::string& what) {
    py::array a = py::array::ensure(value);
    if (!a) {
      PyErr_Clear();
      throw InputError(what + ": expected an array or a scalar");
    }
    if (a.ndim() > 1) throw InputError(what + ": expected a 1-D array or a scalar, got " + std::to_string(a.ndim()) + " dimensions");
    if (a.ndim() == 1) {
      const auto size = static_cast<std::size_t>(a.shape(0));
      if (size == 0) throw InputError(what + ": an empty array (a batch has at least one run)");
      if (n_ && size != *n_)
        throw InputError(what + ": " + std::to_string(size) + " values, the batch has " + std::to_string(*n_));
      n_ = size;
    }
    return a;
  }
  py::array Integers(const py::handle& value, const std::string& what) {
    py::array a = Array(value, what);
    const char kind = a.dtype().kind();
    if (kind != 'i' && kind != 'u' && kind != 'b')
      throw InputError(what + ": expected integers, got an array of dtype " + std::string(py::str(a.dtype())));
    return a;
  }
  template <typename T>
  std::vector<T> Values(const py::array& a, const std::string& what) {
    const auto typed = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!typed) {
      PyErr_Clear();
      throw InputError(what + ": cannot be read as " + (std::is_floating_point_v<T> ? "numbers" : "integers"));
    }
    return std::vector<T>(typed.data(), typed.data() + typed.size());
  }
  std::optional<std::size_t> n_;
};

struct Identification {
  Model model;
  std::string report;
  bool written = true;  // false: armax without a continuous model (identify writes nothing)
};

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

}  // namespace

}  // namespace piezotune::python

using namespace piezotune;
using namespace piezotune::python;

PYBIND11_MODULE(_piezotune, m) {
  m.doc() = "piezotune: identify, simulate, tune and verify a piezo actuator's closed loop";
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  m.attr("__version__") = PIEZOTUNE_VERSION;

  py::class_<Model>(m, "Model", "model.json: the plant's parameters (SI), covariance and fit report")
      .def_static("read", &ReadModel, py::arg("path"), "Reads and validates a model.json")
      .def_static("from_dict", &ModelFromDict, py::arg("d"), py::arg("name") = "<dict>",
                  "A model from the dict form of model.json; errors name `name` and the JSON path")
      .def("to_dict", [](const Model& s) { return ToPython(ModelToJson(s.file)); })
      .def("write", [](const Model& s, const py::object& path) { WriteModelFile(PathText(path), s.file); },
           py::arg("path"), "Writes atomically (nothing is left behind on failure)")
      .def_property_readonly("parameters",
                             [](const Model& s) { return ToPython(ModelToJson(s.file)["parameters"]); })
      .def_property_readonly("warnings", [](const Model& s) { return s.file.warnings; })
      .def_property_readonly("input_delay",
                             [](const Model& s) -> py::object {
                               if (!s.file.input_delay) return py::none();
                               return py::float_(s.file.input_delay->seconds());
                             })
      .def_property_readonly("name", [](const Model& s) { return s.name; })
      .def_property_readonly("sha256", [](const Model& s) { return s.sha256; })
      .def("__repr__", [](const Model& s) { return "<piezotune.Model " + s.name + ">"; });

  py::class_<Gains>(m, "GainTable", "gains.json: one column of tuned gains per reference")
      .def_static("read", [](const py::object& path) { const std::string p = PathText(path); return Gains{ReadGainTable(p), p}; },
                  py::arg("path"))
      .def_static("from_dict",
                  [](const py::dict& d, const std::string& name) {
                    return Gains{GainTableFromJson(FromPython(d, name, ""), name), name};
                  },
                  py::arg("d"), py::arg("name") = "<dict>")
      .def("to_dict", [](const Gains& s) { return ToPython(GainTableToJson(s.table)); })
      .def("write", [](const Gains& s, const py::object& path) { WriteGainTable(PathText(path), s.table); },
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
      .def_property_readonly("u_min", [](const Gains& s) { return s.table.saturation.min; }, "[V]")
      .def_property_readonly("u_max", [](const Gains& s) { return s.table.saturation.max; }, "[V]")
      .def_property_readonly("complete", [](const Gains& s) { return s.table.complete; })
      .def_property_readonly("name", [](const Gains& s) { return s.name; })
      .def("__repr__", [](const Gains& s) { return "<piezotune.GainTable " + s.name + ">"; });

  py::class_<Spec>(m, "Spec", "spec.json: what to tune for, on which robust set, under which limits")
      .def_static("read", [](const py::object& path) { const std::string p = PathText(path); return Spec{ReadSpecFile(p), p}; },
                  py::arg("path"))
      .def_static("from_dict",
                  [](const py::dict& d, const std::string& name, const py::object& folder) {
                    const std::filesystem::path f = folder.is_none() ? std::filesystem::path() : std::filesystem::path(PathText(folder));
                    return Spec{SpecFromJson(FromPython(d, name, ""), name, f), name};
                  },
                  py::arg("d"), py::arg("name") = "<dict>", py::arg("folder") = py::none(),
                  "`folder`: where relative csv: references are found")
      .def("to_dict", [](const Spec& s) { return ToPython(SpecToJson(s.spec)); })
      .def("write", [](const Spec& s, const py::object& path) { WriteSpecFile(PathText(path), s.spec); },
           py::arg("path"))
      .def_property_readonly("columns", [](const Spec& s) { return ColumnNames(s.spec.columns); })
      .def_property_readonly("name", [](const Spec& s) { return s.name; })
      .def("__repr__", [](const Spec& s) { return "<piezotune.Spec " + s.name + ">"; });

  m.def(
      "simulate",
      [](const Model& model, const Gains& gains, const std::string& column, std::optional<std::string> reference,
         std::optional<double> duration, std::uint64_t seed, std::optional<double> sample_time,
         std::optional<double> quantization, std::optional<double> noise_std, std::optional<int> delay,
         const py::object& variant, const py::object& plant) {
        Scenario s = ColumnScenario(model, gains, column,
                                    {reference, duration, sample_time, quantization, noise_std, delay, variant});
        s.seed = seed;
        if (!plant.is_none())
          for (const auto& [key, value] : plant.cast<py::dict>())
            PlantField(key.cast<std::string>(), "plant")(s.plant, value.cast<double>());
        Trace trace;
        if (s.num_samples() > kMaxTraceSamples)
          throw InputError("duration: " + FormatNumber(s.run_length()) + " s is " + std::to_string(s.num_samples()) +
                           " samples; simulate() keeps the trace in memory (14 arrays), at most " +
                           std::to_string(kMaxTraceSamples) + " samples: use batch() for the metrics alone");
        const ScenarioResult result = RunInterruptibly([&] { return SimulateScenario(s, &trace); });
        py::dict t;
        const std::pair<const char*, const std::vector<double>*> columns[] = {
            {"t", &trace.t}, {"xd", &trace.xd}, {"x", &trace.x}, {"y", &trace.y},
            {"x1_hat", &trace.x1_hat}, {"x2_hat", &trace.x2_hat}, {"x_dot", &trace.x_dot},
            {"x_dot_mean", &trace.x_dot_mean}, {"u_cmd", &trace.u_cmd}, {"u_applied", &trace.u_applied},
            {"h", &trace.h}, {"theta_hat", &trace.theta_hat}, {"harmonic_p", &trace.harmonic_p},
            {"harmonic_q", &trace.harmonic_q}};
        for (const auto& [name, values] : columns) t[name] = py::array_t<double>(values->size(), values->data());
        return py::make_tuple(t, ResultDict(result));
      },
      py::arg("model"), py::arg("gains"), py::arg("column") = "0", py::kw_only(), py::arg("reference") = py::none(),
      py::arg("duration") = py::none(), py::arg("seed") = 1, py::arg("sample_time") = py::none(),
      py::arg("quantization") = py::none(), py::arg("noise_std") = py::none(), py::arg("delay") = py::none(),
      py::arg("variant") = py::none(), py::arg("plant") = py::none(),
      "One closed-loop run of a gain-table column (as `piezotune simulate`): returns (trace, result), the "
      "trace a dict of numpy arrays (t, xd, x, y, x1_hat, x2_hat, x_dot, x_dot_mean, u_cmd, u_applied, h, "
      "theta_hat) and the result a dict (diverged, samples, seed, metrics). `plant`: parameters of the "
      "simulated plant that differ from the model (which the controller keeps).");

  m.def(
      "batch",
      [](const Model& model, const Gains& gains, const std::string& column, const py::object& plants,
         const py::object& seeds, const py::object& delays, std::optional<std::string> reference,
         std::optional<double> duration, std::optional<double> quantization, std::optional<double> noise_std,
         int threads, const std::string& lanes) {
        const Scenario base =
            ColumnScenario(model, gains, column, {reference, duration, {}, quantization, noise_std, {}, py::none()});
        // Every argument is an array of the batch's length n or a scalar for all runs.
        BatchArguments arguments;
        std::vector<std::pair<PlantSetter, std::vector<double>>> fields;
        if (!plants.is_none())
          for (const auto& [key, value] : plants.cast<py::dict>()) {
            const std::string name = key.cast<std::string>();
            fields.emplace_back(PlantField(name, "plants"), arguments.Numbers(value, "plants['" + name + "']"));
          }
        std::optional<std::vector<std::uint64_t>> seed_values;
        std::optional<std::vector<std::int64_t>> delay_values;
        if (!seeds.is_none()) seed_values = arguments.Seeds(seeds);
        if (!delays.is_none()) delay_values = arguments.Delays(delays);
        const std::size_t n = arguments.length();
        auto at = [n](const auto& values, std::size_t i) { return values.size() == n ? values[i] : values[0]; };
        std::vector<Scenario> scenarios(n, base);
        for (std::size_t i = 0; i < n; ++i) {
          Scenario& s = scenarios[i];
          for (const auto& [set, values] : fields) set(s.plant, at(values, i));
          if (seed_values) s.seed = at(*seed_values, i);
          if (delay_values) s.measurement.delay = static_cast<int>(at(*delay_values, i));
          try {
            s.Validate();
          } catch (const InputError& e) {
            throw InputError("run " + std::to_string(i) + ": " + e.what());
          }
        }
        BatchOptions options;
        options.threads = threads;
        options.lanes = ParseLanes(lanes);
        const std::vector<ScenarioResult> results = RunInterruptibly([&] { return RunBatch(scenarios, options); });
        // One array per metric, named as in the JSON files; NaN where not measured, inf kept.
        py::dict out;
        for (const auto& [name, member] : kMetricFields) {
          py::array_t<double> a(static_cast<py::ssize_t>(n));
          double* d = a.mutable_data();
          for (std::size_t i = 0; i < n; ++i) d[i] = results[i].metrics.*member;
          out[name] = a;
        }
        py::array_t<bool> diverged(n);
        py::array_t<std::int64_t> samples(n);
        for (std::size_t i = 0; i < n; ++i) {
          diverged.mutable_data()[i] = results[i].diverged;
          samples.mutable_data()[i] = results[i].samples;
        }
        out["diverged"] = diverged;
        out["samples"] = samples;
        return out;
      },
      py::arg("model"), py::arg("gains"), py::arg("column") = "0", py::kw_only(), py::arg("plants") = py::none(),
      py::arg("seeds") = py::none(), py::arg("delays") = py::none(), py::arg("reference") = py::none(),
      py::arg("duration") = py::none(), py::arg("quantization") = py::none(), py::arg("noise_std") = py::none(),
      py::arg("threads") = 0, py::arg("lanes") = "auto",
      "Many closed-loop runs of one column on TBB threads and SIMD lanes, the GIL released. `plants`: a dict "
      "of parameter name -> array (or scalar) of the simulated plants; `seeds`, `delays`: per-run sensor "
      "noise seeds and measurement delays [samples]. Returns a dict of numpy arrays: every metric of "
      "simulate()'s result, plus diverged and samples. Bit-identical for any threads and lanes.");

  py::class_<Identification>(m, "Identification", "What identify() found")
      .def_readonly("model", &Identification::model)
      .def_readonly("report", &Identification::report, "the fit report `piezotune identify` prints")
      .def_readonly("usable", &Identification::written,
                    "False for an ARMAX fit without a continuous-time plant (identify writes no model)");

  m.def(
      "identify",
      [](const py::list& data, const py::list& validate, const std::string& structure, const std::string& armax,
         const py::object& initial, const std::vector<std::string>& fixed, int creep, int max_delay, int threads,
         bool resample, const py::object& intersample) {
        identification::IdentificationOptions options;
        options.structure = identification::ParseStructure(structure, "structure");
        options.armax = identification::ParseArmaxOrders(armax, "armax");
        options.fixed = fixed;
        options.num_creep = creep;
        options.max_delay = max_delay;
        options.threads = threads;
        std::vector<SourceFile> sources;
        if (!initial.is_none()) {
          const Model& start = initial.cast<const Model&>();
          options.initial = start.file.parameters;
          sources.push_back({start.name, start.sha256, {}, ""});
        }
        CsvOptions csv;
        csv.resample = resample;
        std::vector<Record> fit, held_out;
        std::vector<std::string> checksums;
        std::size_t index = 0;
        for (const auto& [items, records] : {std::pair{&data, &fit}, std::pair{&validate, &held_out}})
          for (const auto& item : *items) {
            records->push_back(ToRecord(item, index++, csv));
            checksums.push_back(RecordChecksum(item, records->back()));
          }
        std::vector<Record*> all;
        for (auto* records : {&fit, &held_out})
          for (Record& r : *records) all.push_back(&r);
        ApplyIntersample(py::isinstance<py::str>(intersample)
                             ? std::vector<std::string>{intersample.cast<std::string>()}
                             : intersample.cast<std::vector<std::string>>(),
                         all, "intersample");
        for (std::size_t i = 0; i < all.size(); ++i) {
          const Record& r = *all[i];
          sources.push_back({r.file, checksums[i], {{"time", r.time_column, r.time_unit},
                                                    {"input", r.input_column, r.input_unit},
                                                    {"output", r.output_column, r.output_unit}},
                             IntersampleName(r.intersample)});
        }
        const identification::IdentificationResult result =
            RunInterruptibly([&] { return identification::Identify(fit, held_out, options); });
        std::string description = "identified by piezotune.identify(structure=" + structure + ") from";
        for (const Record& r : fit) description += " " + r.file;
        // In memory, like a model from a dict: named, without a file's checksum.
        Identification out{{identification::ToModelFile(result, sources, description), "<identified>", ""},
                           identification::FormatFitReport(result),
                           !(options.structure == identification::Structure::kArmax && result.armax &&
                             !result.armax->continuous.valid)};
        return out;
      },
      py::arg("data"), py::arg("validate") = py::list(), py::kw_only(), py::arg("structure") = "joint",
      py::arg("armax") = "2,2,2,1", py::arg("initial") = py::none(), py::arg("fixed") = std::vector<std::string>{},
      py::arg("creep") = 0, py::arg("max_delay") = 0, py::arg("threads") = 0, py::arg("resample") = false,
      py::arg("intersample") = "zoh",
      "Fits the plant (as `piezotune identify`) to records, each a CSV path, a dict {t, u, y} or a tuple "
      "(t, u, y) of arrays in SI units (s, V, m); `validate`: held-out records. `intersample`: 'zoh' or "
      "'foh' for all records, or a list with one per record (data, then validate). Returns an "
      "Identification (model, report).");

  py::class_<TuneOutcome>(m, "TuneOutcome", "What tune() did")
      .def_property_readonly("table", [](const TuneOutcome& o) -> py::object {
        if (!o.table) return py::none();
        return py::cast(*o.table);
      }, "the gain table (None when refused, or when no column is feasible)")
      .def_readonly("refused", &TuneOutcome::refused, "plants above U and \"infeasible\": \"error\"")
      .def_readonly("feasible", &TuneOutcome::feasible)
      .def_readonly("complete", &TuneOutcome::complete, "False when stopped by the progress callback")
      .def_readonly("summary", &TuneOutcome::summary, "what `piezotune tune` prints")
      .def_readonly("infeasible", &TuneOutcome::infeasible)
      .def_readonly("evaluations", &TuneOutcome::evaluations)
      .def_readonly("wall_seconds", &TuneOutcome::wall_seconds);

  m.def(
      "tune",
      [](const Spec& spec_in, const Model& model, int threads, std::optional<std::uint64_t> seed,
         const py::object& progress) {
        TuningSpec spec = spec_in.spec;
        const std::string delay_source = ApplyModelDelay(spec, model.file, model.name);
        if (seed) spec.seed = *seed;
        Callback callback(progress);
        TuneOptions options;
        options.threads = threads;
        options.stop = callback.stop();
        options.progress = [&callback](const TuneProgress& p) {
          callback(p.work_total > 0 ? static_cast<double>(p.work_done) / static_cast<double>(p.work_total) : 0.0,
                   "evaluations " + std::to_string(p.evaluations) + ", best cost (* infeasible so far) " + p.detail);
        };
        const TuneResult result = RunInterruptibly([&] { return Tune(spec, model.file, model.name, options); },
                                                   callback.stop());
        callback.Rethrow();
        TuneOutcome out;
        out.refused = result.refused;
        out.feasible = result.feasible;
        out.complete = result.complete && !callback.stopped();
        out.evaluations = result.evaluations;
        out.wall_seconds = result.wall_seconds;
        for (const InfeasiblePlant& p : result.infeasible)
          out.infeasible.append(py::dict(py::arg("column") = p.column, py::arg("plant") = p.plant,
                                         py::arg("bound_V") = p.bound));
        std::ostringstream text;
        if (result.refused) {
          PrintInfeasiblePlants(text, spec, result);
        } else {
          PrintTuneSummary(text, spec, model.file, spec_in.name, model.name, result,
                           {!out.complete, delay_source, threads});
          const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
          bool any_feasible = false;
          for (const ColumnOutcome& c : winner.columns) any_feasible |= c.feasible;
          // As the command line: a complete run with an infeasible column writes no table; a
          // stopped one keeps its feasible columns, marked incomplete.
          if (winner.feasible || (!out.complete && any_feasible))
            out.table = Gains{MakeGainTable(spec, model.name, model.sha256, result), "<tuned>"};
        }
        out.summary = text.str();
        return out;
      },
      py::arg("spec"), py::arg("model"), py::kw_only(), py::arg("threads") = 0, py::arg("seed") = py::none(),
      py::arg("progress") = py::none(),
      "Tunes every spec reference (as `piezotune tune`). `progress(fraction, detail)` is called as the search "
      "goes (from worker threads, one call at a time); returning False stops it, and the outcome keeps the "
      "feasible columns found so far with complete = False. An exception it raises stops the run and is "
      "re-raised.");

  py::class_<VerifyOutcome>(m, "VerifyOutcome", "What verify() found")
      .def_property_readonly("passed", &VerifyOutcome::passed)
      .def_property_readonly("table", [](const VerifyOutcome& o) { return report::VerifyTable(o.result); },
                             "the table `piezotune verify` prints")
      .def("to_dict", [](const VerifyOutcome& o) { return ToPython(report::VerifyToJson(o.result)); },
           "the JSON of `piezotune verify --json`, without the file names");

  m.def(
      "verify",
      [](const Model& model, const Gains& gains, const Spec& spec_in, int threads, const py::object& progress) {
        TuningSpec spec = spec_in.spec;
        const std::string delay_source = ApplyModelDelay(spec, model.file, model.name);
        Callback callback(progress);
        report::VerifyOptions options;
        options.threads = threads;
        options.progress.mode = ProgressMode::kSilent;
        options.progress.listener = [&callback](std::int64_t done, std::int64_t total, std::string_view detail) {
          callback(total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 0.0, std::string(detail));
        };
        VerifyOutcome out;
        out.result = RunInterruptibly([&] { return report::VerifyGainTable(model.file, model.name, gains.table, spec, options); });
        callback.Rethrow();
        if (!delay_source.empty()) out.result.notes.push_back("measurement delay " + delay_source);
        if (const std::string note = OtherModelNote(gains.table, gains.name, model.name, model.sha256); !note.empty())
          out.result.notes.push_back(note);
        if (!gains.table.complete) out.result.notes.push_back(gains.name + " is marked incomplete (an interrupted tune)");
        return out;
      },
      py::arg("model"), py::arg("gains"), py::arg("spec"), py::kw_only(), py::arg("threads") = 0,
      py::arg("progress") = py::none(),
      "Checks a gain table against a spec over its robust set (as `piezotune verify`). `progress(fraction, "
      "detail)` is told after each column.");
}
