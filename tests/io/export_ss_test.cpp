// The model's linear part as state space (export --format ss-matlab | ss-python): the
// matrices against the plant equations and against DiscretePlant, and every number of the
// MATLAB and Python texts read back to the identical double.
#include "piezotune/io/export_ss.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <complex>
#include <map>
#include <regex>
#include <sstream>

#include "piezotune/model/discrete_plant.hpp"

namespace piezotune {
namespace {

using ::testing::HasSubstr;
using Complex = std::complex<double>;

// The paper's plant with two creep elements and awkward decimal numbers, and an input
// delay of 4 record samples at 10 kHz (2 controller samples at Ts = 2e-4 s).
ModelFile CreepModel() {
  ModelFile m;
  m.parameters.a = 4.4209e-9;
  m.parameters.b = 3.7378e-6 + 1e-22;
  m.parameters.dp = 6.8e-6 / 3.0;
  m.parameters.A = 3.08e-6;
  m.parameters.B = 0.1 + 0.2;
  m.parameters.C = 0.0411;
  m.parameters.creep = {{0.5, 3e-7}, {0.05 / 3.0, 1e-7}};
  m.input_delay = InputDelay{4, 1e-4};
  return m;
}

GainTable Table() {
  GainTable t;
  t.sample_time = 2e-4;
  t.saturation = VoltageRange(0.1 + 0.2, 150.0 / 7.0);
  return t;
}

// C (sI - A)^-1 B + D.
Complex Response(const StateSpace& m, Complex s) {
  Eigen::MatrixXcd a(m.n, m.n);
  Eigen::VectorXcd b(m.n), c(m.n);
  for (int i = 0; i < m.n; ++i) {
    for (int j = 0; j < m.n; ++j) a(i, j) = (i == j ? s : 0.0) - m.a[i * m.n + j];
    b(i) = m.b[i];
    c(i) = m.c[i];
  }
  return c.dot(a.partialPivLu().solve(b)) + m.d;  // dot conjugates c, which is real
}

TEST(StateSpaceExportTest, TheContinuousModelIsThePlantsLinearPart) {
  const PlantParameters p = CreepModel().parameters;
  const StateSpace m = ContinuousStateSpace(p);
  ASSERT_EQ(m.n, 4);
  // x' = x_dot; a*x'' = -x - b*x' + dp*v + c_1 + c_2; tau_i*c_i' = -c_i + k_i*v.
  const double x = -1 / p.a, x_dot = -p.b / p.a, creep = 1 / p.a;
  const double c1 = -1 / p.creep[0].tau, c2 = -1 / p.creep[1].tau;
  const std::vector<double> a = {0, 1,     0,     0,      // x
                                 x, x_dot, creep, creep,  // x_dot
                                 0, 0,     c1,    0,      // c_1
                                 0, 0,     0,     c2};    // c_2
  EXPECT_EQ(m.a, a);
  EXPECT_EQ(m.b, (std::vector<double>{0.0, p.dp / p.a, p.creep[0].k / p.creep[0].tau,
                                      p.creep[1].k / p.creep[1].tau}));
  EXPECT_EQ(m.c, (std::vector<double>{1.0, 0.0, 0.0, 0.0}));
  EXPECT_EQ(m.d, 0.0);
  // Its transfer function: (dp + sum k_i/(tau_i s + 1)) / (a s^2 + b s + 1).
  constexpr double kRelative = 1e-12;  // a 4x4 solve, well conditioned below the resonance
  for (const double hz : {0.0, 1.0, 30.0, 500.0, 2000.0}) {
    const Complex s(0.0, 2.0 * M_PI * hz);
    Complex force = p.dp;
    for (const CreepElement& c : p.creep) force += c.k / (c.tau * s + 1.0);
    const Complex expected = force / (p.a * s * s + p.b * s + 1.0);
    EXPECT_LT(std::abs(Response(m, s) - expected), kRelative * std::abs(expected)) << hz << " Hz";
  }
}

TEST(StateSpaceExportTest, TheDiscreteModelIsTheSimulatorsBitForBit) {
  const PlantParameters p = CreepModel().parameters;
  constexpr double kTs = 2e-4;
  const StateSpace m = DiscreteStateSpace(p, kTs);
  const PlantUpdate<double> update =
      DiscretePlant<double>(PlantCoefficients<double>::FromParameters(p), kTs).update();
  ASSERT_EQ(m.n, update.n);
  for (int i = 0; i < m.n; ++i) {
    for (int j = 0; j < m.n; ++j)
      EXPECT_EQ(m.a[i * m.n + j], update.phi[i * kMaxLinearStates + j]) << i << "," << j;
    EXPECT_EQ(m.b[i], update.gamma_v[i]) << i;
    EXPECT_EQ(m.c[i], i == 0 ? 1.0 : 0.0);
  }
  EXPECT_EQ(m.d, 0.0);
  // And so its step, from rest with h = 0 held (a constant v: no Bouc-Wen jump after the
  // first), is the plant's: x_k+1 = Cd (Ad x_k + Bd v).
  PlantState<double> state;
  std::vector<double> q(m.n, 0.0);
  const PlantParameters no_hysteresis = [&] {
    PlantParameters copy = p;
    copy.A = 0.0;  // h stays 0: the linear part alone
    return copy;
  }();
  const DiscretePlant<double> linear(PlantCoefficients<double>::FromParameters(no_hysteresis), kTs);
  for (int k = 0; k < 50; ++k) {
    std::vector<double> next(m.n, 0.0);
    for (int i = 0; i < m.n; ++i) {
      next[i] = m.b[i] * 4.0;
      for (int j = 0; j < m.n; ++j) next[i] += m.a[i * m.n + j] * q[j];
    }
    q = next;
    linear.Step(state, 4.0);
    EXPECT_NEAR(q[0], state.q[0], 1e-15 * std::abs(state.q[0])) << k;
  }
}

// name -> the numbers after "name = " on one line (MATLAB `x = 1;`, Python `x = 1`, arrays in
// [ ]) or in the rows of a matrix literal that follows it.
std::map<std::string, std::vector<double>> ReadNumbers(const std::string& text) {
  std::map<std::string, std::vector<double>> out;
  std::istringstream in(text);
  const std::regex assignment(R"(^(\w+) = (np\.array\()?\[?([-+0-9.e, ]*)\]?)");
  const std::regex matrix_start(R"(^(\w+) = (np\.array\()?\[$)");
  std::string current;
  for (std::string line; std::getline(in, line);) {
    std::smatch match;
    auto numbers = [](std::string list) {
      std::vector<double> values;
      for (char& ch : list)
        if (ch == ',' || ch == '[' || ch == ']') ch = ' ';
      std::istringstream items(list);
      for (std::string item; items >> item;) values.push_back(std::strtod(item.c_str(), nullptr));
      return values;
    };
    if (std::regex_search(line, match, matrix_start)) {
      current = match[1];
      out[current];
    } else if (!current.empty() && line.rfind("]", 0) == 0) {
      current.clear();
    } else if (!current.empty()) {
      for (const double v : numbers(line)) out[current].push_back(v);
    } else if (std::regex_search(line, match, assignment)) {
      out[match[1]] = numbers(match[3]);
    }
  }
  return out;
}

TEST(StateSpaceExportTest, EveryNumberReadsBackExactlyInBothFormats) {
  const ModelFile model = CreepModel();
  const GainTable table = Table();
  const PlantParameters& p = model.parameters;
  const StateSpace c = ContinuousStateSpace(p), d = DiscreteStateSpace(p, table.sample_time);
  const std::map<std::string, std::vector<double>> expected = {
      {"a", {p.a}},
      {"b", {p.b}},
      {"dp", {p.dp}},
      {"bw_A", {p.A}},
      {"bw_B", {p.B}},
      {"bw_C", {p.C}},
      {"U_min", {table.saturation.min}},
      {"U_max", {table.saturation.max}},
      {"creep_tau", {p.creep[0].tau, p.creep[1].tau}},
      {"creep_k", {p.creep[0].k, p.creep[1].k}},
      {"Ts", {table.sample_time}},
      {"input_delay_s", {4 * 1e-4}},
      {"input_delay_samples", {2.0}},
      {"A", c.a},
      {"B", c.b},
      {"C", c.c},
      {"D", {0.0}},
      {"Ad", d.a},
      {"Bd", d.b},
      {"Cd", d.c},
      {"Dd", {0.0}}};
  const StateSpaceSources sources{"dir/m.json", "feed", "g\n.json"};
  for (const StateSpaceFormat format : {StateSpaceFormat::kMatlab, StateSpaceFormat::kPython}) {
    const std::string text = ExportStateSpace(model, table, format, sources);
    SCOPED_TRACE(text);
    const auto numbers = ReadNumbers(text);
    for (const auto& [name, values] : expected) {
      ASSERT_TRUE(numbers.count(name)) << name;
      EXPECT_EQ(numbers.at(name), values) << name;
    }
    EXPECT_THAT(text, HasSubstr("model: dir/m.json (sha256 feed)"));
    EXPECT_THAT(text, HasSubstr("gain table: g .json, whose sample time Ts = 2e-04 s"));
    EXPECT_THAT(text, HasSubstr("States: x [m], x_dot [m/s], c_1 [m], c_2 [m] (c_i: creep)."));
  }
  const std::string matlab = ExportStateSpace(model, table, StateSpaceFormat::kMatlab, sources);
  EXPECT_THAT(matlab, HasSubstr("state_names = {'x', 'x_dot', 'c_1', 'c_2'};"));
  EXPECT_THAT(matlab, HasSubstr("sys_d = ss(Ad, Bd, Cd, Dd, Ts, 'StateName', state_names, "
                                "'InputName', {'v'}, 'OutputName', {'x'});"));
  EXPECT_THAT(matlab, HasSubstr("  sys_d.InputDelay = input_delay_samples;\n"));
  const std::string python = ExportStateSpace(model, table, StateSpaceFormat::kPython, sources);
  EXPECT_THAT(python, HasSubstr("state_names = [\"x\", \"x_dot\", \"c_1\", \"c_2\"]"));
  EXPECT_THAT(python, HasSubstr("control.ss(Ad, Bd, Cd, Dd, Ts, inputs=[\"v\"], outputs=[\"x\"], "
                                "states=state_names)"));
}

TEST(StateSpaceExportTest, WithoutCreepOrDelayTheModelHasTwoStatesAndNoDelay) {
  ModelFile model;
  const std::string text = ExportStateSpace(model, Table(), StateSpaceFormat::kPython, {});
  const auto numbers = ReadNumbers(text);
  EXPECT_EQ(numbers.at("A").size(), 4u);
  EXPECT_EQ(numbers.at("creep_tau"), std::vector<double>{});
  EXPECT_EQ(numbers.at("input_delay_s"), std::vector<double>{0.0});
  EXPECT_THAT(text, HasSubstr("creep_tau = np.array([], dtype=float)"));
  EXPECT_THAT(text, HasSubstr("# States: x [m], x_dot [m/s].\n"));
}

TEST(StateSpaceExportTest, NamesItsFormats) {
  EXPECT_EQ(FindStateSpaceFormat("ss-matlab"), StateSpaceFormat::kMatlab);
  EXPECT_EQ(FindStateSpaceFormat("ss-python"), StateSpaceFormat::kPython);
  EXPECT_EQ(FindStateSpaceFormat("matlab"), std::nullopt);
}

}  // namespace
}  // namespace piezotune
