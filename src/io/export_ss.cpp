#include "piezotune/io/export_ss.hpp"

#include <cmath>
#include <sstream>

#include "piezotune/error.hpp"
#include "piezotune/io/export.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/model/name_table.hpp"

namespace piezotune {

namespace {

constexpr std::pair<const char*, StateSpaceFormat> kStateSpaceFormats[] = {
    {"ss-matlab", StateSpaceFormat::kMatlab}, {"ss-python", StateSpaceFormat::kPython}};

// A number as MATLAB and Python read it back: the shortest text of the exact double.
std::string Number(double value, const std::string& what) {
  return ExportNumber(value, "export " + what);
}

// A named constant of the export: one number, or an array (the creep elements').
struct Constant {
  std::string name;
  std::vector<double> values;
  bool array = false;
  std::string comment;  // what it is, with its unit
};

// A named matrix of the export, row-major.
struct Matrix {
  std::string name;
  int rows = 0, columns = 0;
  std::vector<double> values;
};

// Everything both formats write, computed once.
struct Export {
  std::vector<std::string> header;  // comment lines
  std::vector<Constant> constants;
  std::vector<Matrix> matrices;
  std::vector<std::string> state_names, state_units;
  int input_delay_samples = 0;
  double input_delay_seconds = 0.0;
};

std::vector<Matrix> Matrices(const StateSpace& continuous, const StateSpace& discrete) {
  const int n = continuous.n;
  return {{"A", n, n, continuous.a},   {"B", n, 1, continuous.b}, {"C", 1, n, continuous.c},
          {"D", 1, 1, {continuous.d}}, {"Ad", n, n, discrete.a},  {"Bd", n, 1, discrete.b},
          {"Cd", 1, n, discrete.c},    {"Dd", 1, 1, {discrete.d}}};
}

std::vector<Constant> Constants(const PlantParameters& p, const GainTable& table, const Export& e) {
  std::vector<double> tau, k;
  for (const CreepElement& c : p.creep) {
    tau.push_back(c.tau);
    k.push_back(c.k);
  }
  return {
      {"a", {p.a}, false, "inertia coefficient [s^2]"},
      {"b", {p.b}, false, "damping coefficient [s]"},
      {"dp", {p.dp}, false, "piezoelectric gain [m/V]"},
      {"bw_A", {p.A}, false, "Bouc-Wen A [m/V]"},
      {"bw_B", {p.B}, false, "Bouc-Wen B [1/V]"},
      {"bw_C", {p.C}, false, "Bouc-Wen C [1/V]"},
      {"U_min", {table.saturation.min}, false, "amplifier range, lower end [V] (the gain table's)"},
      {"U_max", {table.saturation.max}, false, "amplifier range, upper end [V]"},
      {"creep_tau", tau, true, "creep time constants tau_i [s]"},
      {"creep_k", k, true, "creep gains k_i [m/V]"},
      {"Ts",
       {table.sample_time},
       false,
       "sample time of the discrete model [s] (the gain table's)"},
      {"input_delay_s",
       {e.input_delay_seconds},
       false,
       "identified input delay [s] (0: none identified)"},
      {"input_delay_samples",
       {static_cast<double>(e.input_delay_samples)},
       false,
       "the same in samples of Ts, rounded as tune takes it"},
  };
}

std::vector<std::string> Header(const Export& e, const GainTable& table,
                                const StateSpaceSources& sources, StateSpaceFormat format) {
  const std::string name = detail::NameOf(format, kStateSpaceFormats);
  std::string states;
  for (std::size_t i = 0; i < e.state_names.size(); ++i)
    states += (i ? ", " : "") + e.state_names[i] + " [" + e.state_units[i] + "]";
  return {
      "The identified linear part of " + CommentText(sources.model_file) +
          " as state-space models, continuous and discrete.",
      "Exported by piezotune " + ToolkitVersion() + " (`export --format " + name +
          "`); edit the model and export again instead of this file.",
      "model: " + CommentText(sources.model_file) + " (sha256 " + sources.model_sha256 + ")",
      "gain table: " + CommentText(sources.gains_file) + ", whose sample time Ts = " +
          Number(table.sample_time, "/sample_time") + " s the discrete model uses",
      "Input v [V]: the applied voltage (after the amplifier's limit). Output x [m]: the tip "
      "deflection.",
      "States: " + states + (e.state_names.size() > 2 ? " (c_i: creep)." : "."),
      "Linear part of a*x'' + b*x' + x = dp*v - h + sum c_i, tau_i*c_i' + c_i = k_i*v with the",
      "Bouc-Wen state h at 0 (docs/design.md, \"Plant\"); h enters as -h/a in x''.",
      "The discrete model is the simulator's exact zero-order hold at Ts (Ad = Phi, Bd = Gamma_v).",
  };
}

Export Collect(const ModelFile& model, const GainTable& table, const StateSpaceSources& sources,
               StateSpaceFormat format) {
  const PlantParameters& p = model.parameters;
  Export e;
  e.state_names = {"x", "x_dot"};
  e.state_units = {"m", "m/s"};
  for (int i = 1; i <= p.num_creep(); ++i) {
    e.state_names.push_back("c_" + std::to_string(i));
    e.state_units.push_back("m");
  }
  e.header = Header(e, table, sources, format);
  if (model.input_delay) {
    e.input_delay_seconds = model.input_delay->seconds();
    e.input_delay_samples = static_cast<int>(model.input_delay->samples_at(table.sample_time));
  }
  e.constants = Constants(p, table, e);
  e.matrices = Matrices(ContinuousStateSpace(p), DiscreteStateSpace(p, table.sample_time));
  return e;
}

// {'x', 'x_dot'} (MATLAB) or ["x", "x_dot"] (Python).
std::string Names(const std::vector<std::string>& names, char open, char close, char quote) {
  std::string out(1, open);
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i ? ", " : "") + std::string(1, quote) + names[i] + quote;
  return out + close;
}

// The rows of `m`, one a line, its numbers separated by ", ".
std::string Row(const Matrix& m, int r) {
  std::string out;
  for (int c = 0; c < m.columns; ++c)
    out += (c ? ", " : "") + Number(m.values[r * m.columns + c], m.name);
  return out;
}

std::string ConstantText(const Constant& c, char open, char close) {
  if (!c.array) return Number(c.values.front(), c.name);
  std::string out(1, open);
  for (std::size_t i = 0; i < c.values.size(); ++i)
    out += (i ? ", " : "") + Number(c.values[i], c.name);
  return out + close;
}

std::string Matlab(const Export& e) {
  std::ostringstream out;
  for (const std::string& line : e.header) out << "% " << line << "\n";
  out << "\n";
  for (const Constant& c : e.constants)
    out << c.name << " = " << ConstantText(c, '[', ']') << ";  % " << c.comment << "\n";
  for (const Matrix& m : e.matrices) {
    out << "\n" << m.name << " = [\n";
    for (int r = 0; r < m.rows; ++r) out << "  " << Row(m, r) << "\n";
    out << "];\n";
  }
  const std::string names = "'StateName', state_names, 'InputName', {'v'}, 'OutputName', {'x'}";
  out << "\nstate_names = " << Names(e.state_names, '{', '}', '\'') << ";\n"
      << "state_units = " << Names(e.state_units, '{', '}', '\'') << ";\n"
      << "sys_c = ss(A, B, C, D, " << names << ");\n"
      << "sys_d = ss(Ad, Bd, Cd, Dd, Ts, " << names << ");\n"
      << "% The units and the input delay are MATLAB's properties; Octave's control package has\n"
      << "% neither, so there the delay is only input_delay_s and input_delay_samples.\n"
      << "if exist('OCTAVE_VERSION', 'builtin') == 0\n";
  for (const char* sys : {"sys_c", "sys_d"})
    out << "  " << sys << ".StateUnit = state_units;\n  " << sys << ".InputUnit = {'V'};\n  " << sys
        << ".OutputUnit = {'m'};\n";
  out << "  sys_c.InputDelay = input_delay_s;\n"
      << "  sys_d.InputDelay = input_delay_samples;\n"
      << "end\n";
  return out.str();
}

std::string Python(const Export& e) {
  std::ostringstream out;
  out << "\"\"\"The identified linear part of a piezotune model as state-space models.\n\n"
      << "Numpy arrays A, B, C, D (continuous) and Ad, Bd, Cd, Dd (discrete, Ts) and the named\n"
      << "constants need numpy only; sys_c and sys_d are python-control ss objects when\n"
      << "python-control is importable, else None. python-control has no time delay: the\n"
      << "identified input delay is input_delay_s (input_delay_samples), not in sys_c or sys_d.\n"
      << "\"\"\"\n";
  for (const std::string& line : e.header) out << "# " << line << "\n";
  out << "\nimport numpy as np\n\n";
  for (const Constant& c : e.constants) {
    const std::string value = ConstantText(c, '[', ']');
    out << c.name << " = " << (c.array ? "np.array(" + value + ", dtype=float)" : value) << "  # "
        << c.comment << "\n";
  }
  for (const Matrix& m : e.matrices) {
    out << "\n" << m.name << " = np.array([\n";
    for (int r = 0; r < m.rows; ++r) out << "    [" << Row(m, r) << "],\n";
    out << "], dtype=float)\n";
  }
  const std::string names = "inputs=[\"v\"], outputs=[\"x\"], states=state_names";
  out << "\nstate_names = " << Names(e.state_names, '[', ']', '"') << "\n"
      << "state_units = " << Names(e.state_units, '[', ']', '"') << "\n\n"
      << "try:\n    import control\nexcept ImportError:  # numpy alone: the arrays above\n"
      << "    control = None\n"
      << "sys_c = None if control is None else control.ss(A, B, C, D, " << names << ")\n"
      << "sys_d = None if control is None else control.ss(Ad, Bd, Cd, Dd, Ts, " << names << ")\n";
  return out.str();
}

}  // namespace

StateSpace ContinuousStateSpace(const PlantParameters& p) {
  StateSpace s;
  s.n = 2 + p.num_creep();
  s.a.assign(s.n * s.n, 0.0);
  s.b.assign(s.n, 0.0);
  s.c.assign(s.n, 0.0);
  s.a[1] = 1.0;           // x' = x_dot
  s.a[s.n] = -1.0 / p.a;  // a*x'' = -x - b*x' + dp*v + sum c_i
  s.a[s.n + 1] = -p.b / p.a;
  s.b[1] = p.dp / p.a;
  for (int i = 0; i < p.num_creep(); ++i) {
    const int row = 2 + i;
    s.a[s.n + row] = 1.0 / p.a;
    s.a[row * s.n + row] = -1.0 / p.creep[i].tau;  // tau_i*c_i' = -c_i + k_i*v
    s.b[row] = p.creep[i].k / p.creep[i].tau;
  }
  s.c[0] = 1.0;
  return s;
}

StateSpace DiscreteStateSpace(const PlantParameters& p, double sample_time) {
  const PlantUpdate<double> update =
      DiscretePlant<double>(PlantCoefficients<double>::FromParameters(p), sample_time).update();
  StateSpace s;
  s.n = update.n;
  for (int i = 0; i < s.n; ++i) {
    for (int j = 0; j < s.n; ++j) s.a.push_back(update.phi[i * kMaxLinearStates + j]);
    s.b.push_back(update.gamma_v[i]);
    s.c.push_back(i == 0 ? 1.0 : 0.0);
  }
  return s;
}

std::optional<StateSpaceFormat> FindStateSpaceFormat(const std::string& name) {
  return detail::FindByName(name, kStateSpaceFormats);
}

std::string ExportStateSpace(const ModelFile& model, const GainTable& table,
                             StateSpaceFormat format, const StateSpaceSources& sources) {
  model.parameters.Validate();
  const Export e = Collect(model, table, sources, format);
  return format == StateSpaceFormat::kMatlab ? Matlab(e) : Python(e);
}

}  // namespace piezotune
