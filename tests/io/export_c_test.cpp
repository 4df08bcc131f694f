// The exported C controller (export --format c) against the simulator. The C code is
// generated at build time by the piezotune binary from tests/io/data/controller_variants.json
// (one column per variant the spec can pick) and compiled as C99 with -Wall -Wextra -Werror
// -pedantic (tests/CMakeLists.txt). Here it drives the project's own plant in closed loop,
// through the project's sensor, and its commands are compared sample by sample with
// SimulateScenario's over 10^5 samples.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/sim/simulator.hpp"
#include "second.h"
#include "variants.h"

namespace piezotune {
namespace {

const std::string kData = std::string(PIEZOTUNE_SOURCE_DIR) + "/tests/io/data/";
constexpr double kDuration = 20.0;  // 10^5 samples at Ts = 0.2 ms

// The closed loop of one column with the plant off the controller's model, a sensor with
// quantisation, noise and one sample of delay: the conditions of a bench.
Scenario BenchScenario(const ModelFile& model, const GainTable& table, const GainColumn& column) {
  Scenario s = ScenarioForColumn(model.parameters, table, column);
  s.plant.dp *= 1.04;
  s.plant.A *= 0.95;
  s.plant.a *= 1.03;
  s.measurement = {5e-8, 2e-8, 1, false};
  s.duration = kDuration;
  s.seed = 7;
  return s;
}

struct Comparison {
  std::int64_t samples = 0;
  double max_relative_u_cmd = 0.0;  // max |u_C - u_sim| / max(|u_sim|, 1 V)
  double max_abs_u_applied = 0.0;   // max |v_C - v_sim| [V]
};

// Runs the C controller in the loop: step_at with the reference at t_k - d_c Ts for the
// first `given` samples, then step (which takes it from the earlier samples' references).
Comparison RunC(const Scenario& s, int column, const Trace& simulated, std::int64_t given) {
  const DiscretePlant<double> plant(PlantCoefficients<double>::FromParameters(s.plant),
                                    s.sample_time);
  PlantState<double> x;
  Sensor sensor(s.measurement, s.seed);
  variants_state c;
  variants_init(&c, column);
  const double shift = s.variant.feedback_shift() * s.sample_time;
  Comparison out;
  for (std::int64_t k = 0; k < s.num_samples() && k < static_cast<std::int64_t>(simulated.size());
       ++k) {
    const double t = static_cast<double>(k) * s.sample_time;
    const SignalSample r = s.reference.Evaluate(t);
    const SignalSample fb = shift > 0.0 ? s.reference.Evaluate(t - shift) : r;
    const double y = sensor.Measure(x.q[0]);
    const double v =
        k < given ? variants_step_at(&c, y, r.value, r.rate, r.acceleration, fb.value, fb.rate)
                  : variants_step(&c, y, r.value, r.rate, r.acceleration);
    const auto index = static_cast<std::size_t>(k);
    out.max_relative_u_cmd =
        std::max(out.max_relative_u_cmd, std::abs(c.u_cmd - simulated.u_cmd[index]) /
                                             std::max(std::abs(simulated.u_cmd[index]), 1.0));
    out.max_abs_u_applied =
        std::max(out.max_abs_u_applied, std::abs(v - simulated.u_applied[index]));
    plant.Step(x, v);
    ++out.samples;
  }
  return out;
}

class ExportCTest : public ::testing::Test {
 protected:
  ModelFile model = ReadModelFile(kData + "controller_model.json");
  GainTable table = ReadGainTable(kData + "controller_variants.json");
};

TEST_F(ExportCTest, EveryVariantCommandsWhatTheSimulatorCommands) {
  ASSERT_EQ(VARIANTS_NUM_COLUMNS, static_cast<int>(table.columns.size()));
  ASSERT_GE(table.columns.size(), 7u);
  // The table's amplifier range is [-4, 10] V: asymmetric, and the 50 um sines need about
  // -8.9 V at their troughs, so the low end clamps.
  ASSERT_FALSE(table.saturation.symmetric());
  int clamped_low = 0;
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& column = table.columns[i];
    SCOPED_TRACE(column.name);
    ASSERT_EQ(variants_column_index(column.name.c_str()), static_cast<int>(i));
    const Scenario s = BenchScenario(model, table, column);
    Trace trace;
    const ScenarioResult result = SimulateScenario(s, &trace);
    ASSERT_FALSE(result.diverged);
    ASSERT_EQ(result.samples, 100000);
    const Comparison c = RunC(s, static_cast<int>(i), trace, /*given=*/s.num_samples());
    EXPECT_EQ(c.samples, 100000);
    EXPECT_LE(c.max_relative_u_cmd, 1e-12);
    EXPECT_LE(c.max_abs_u_applied, 1e-12 * s.plant.U.scale());
    clamped_low += result.metrics.min_u_cmd < table.saturation.min;
  }
  EXPECT_GE(clamped_low, 3) << "the range's low end should be reached";
}

// step() takes the feedback reference xd(t_k - d_c Ts) from the references of earlier
// calls, so it needs ceil(d_c) of them (before that, the caller gives it: step_at). Then it
// is exact without compensation and for a step reference (equal samples). For an integer
// d_c it takes the sample itself: the reference at (k - d_c) Ts, where the simulator
// evaluates it at k Ts - d_c Ts, a time that can differ in its last bit (measured: 2.6e-12
// of the command). For a fractional d_c on a sine it interpolates (cubic Hermite), with an
// error in xd of (2 pi f Ts)^4/384 of the amplitude, 6.5e-11 at 10 Hz and Ts = 0.2 ms, and
// more in its rate, which the controller passes on through lambda1, lambda2 and a/dp
// (measured: 2.2e-8 V at d_c = 0.5, 6.9e-10 V at 1.5).
TEST_F(ExportCTest, StepTakesTheFeedbackReferenceFromEarlierSamples) {
  int interpolated = 0;
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& column = table.columns[i];
    SCOPED_TRACE(column.name);
    const Scenario s = BenchScenario(model, table, column);
    Trace trace;
    SimulateScenario(s, &trace);
    const double d = s.variant.feedback_shift();
    const Comparison c =
        RunC(s, static_cast<int>(i), trace, static_cast<std::int64_t>(std::ceil(d)));
    std::printf("%-46s d_c %-4g max |du_cmd|/max(|u|,1 V) %.3g, max |dv| %.3g V\n",
                column.name.c_str(), d, c.max_relative_u_cmd, c.max_abs_u_applied);
    if (d == 0.0 || s.reference.kind == SignalKind::kStep) {
      EXPECT_LE(c.max_relative_u_cmd, 1e-12) << "d_c = " << d;
    } else if (d == std::floor(d)) {
      EXPECT_LE(c.max_relative_u_cmd, 1e-10) << "d_c = " << d;
    } else {
      ++interpolated;
      EXPECT_LE(c.max_abs_u_applied, 1e-6) << "d_c = " << d;  // [V], 45x the 0.5 case
      EXPECT_GT(c.max_abs_u_applied, 0.0) << "d_c = " << d << ": an interpolation is not exact";
    }
  }
  EXPECT_EQ(interpolated, 2);  // d_c = 0.5 and 1.5 on the 10 Hz sine
}

TEST_F(ExportCTest, TheApiNamesColumnsAndLimits) {
  EXPECT_EQ(variants_column_index("no such column"), -1);
  EXPECT_STREQ(variants_column_name(0), table.columns[0].name.c_str());
  EXPECT_EQ(variants_column_name(VARIANTS_NUM_COLUMNS), nullptr);
  EXPECT_EQ(variants_sample_time(0), table.sample_time);
  EXPECT_EQ(variants_u_min(0), table.saturation.min);
  EXPECT_EQ(variants_u_max(0), table.saturation.max);
  EXPECT_EQ(variants_compensated_delay(2), 0.5);
  // A command that is not finite applies 0 V and is flagged.
  variants_state s;
  variants_init(&s, 0);
  EXPECT_EQ(variants_step(&s, std::nan(""), 0.0, 0.0, 0.0), 0.0);
  EXPECT_EQ(s.fault, 1);
}

// Two exports with different prefixes in one program: the paper's Table 2 (second_*) beside
// the variants, each with its own constants.
TEST(ExportCTwoPrefixesTest, TwoExportsLinkIntoOneProgram) {
  const GainTable paper =
      ReadGainTable(std::string(PIEZOTUNE_SOURCE_DIR) + "/data/paper_table2.json");
  ASSERT_EQ(SECOND_NUM_COLUMNS, static_cast<int>(paper.columns.size()));
  EXPECT_EQ(second_column_index("10Hz"), 1);
  second_state a;
  variants_state b;
  second_init(&a, second_column_index("10Hz"));
  variants_init(&b, 0);
  const double va = second_step(&a, 1e-6, 0.0, 0.0, 0.0);
  const double vb = variants_step(&b, 1e-6, 0.0, 0.0, 0.0);
  EXPECT_TRUE(std::isfinite(va) && std::isfinite(vb));
  EXPECT_NE(a.x1_hat, 0.0);
}

}  // namespace
}  // namespace piezotune
