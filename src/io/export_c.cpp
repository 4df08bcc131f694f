#include "piezotune/io/export_c.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "piezotune/control/bounded_backstepping.hpp"
#include "piezotune/error.hpp"
#include "piezotune/internal/io/export_c_templates.hpp"
#include "piezotune/io/export.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/model/discrete_plant.hpp"
#include "piezotune/model/portable_math.hpp"
#include "piezotune/observer/super_twisting.hpp"

namespace piezotune {

namespace {

using namespace export_c_detail;

bool IsIdentifier(const std::string& text) {
  if (text.empty() || !(std::isalpha(static_cast<unsigned char>(text[0])) || text[0] == '_'))
    return false;
  return std::all_of(text.begin(), text.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
  });
}

std::string Replace(std::string text, const std::string& key, const std::string& value) {
  for (std::size_t at = text.find(key); at != std::string::npos;
       at = text.find(key, at + value.size()))
    text.replace(at, key.size(), value);
  return text;
}

// A double as C source: the shortest text that reads back to it; infinities as INFINITY.
std::string C(double value) {
  if (std::isinf(value)) return value > 0 ? "INFINITY" : "-INFINITY";
  if (!std::isfinite(value)) throw InputError("export c: refusing to export a non-finite constant");
  std::string text = FormatNumber(value);
  if (text.find_first_of(".eE") == std::string::npos) text += ".0";
  return text;
}

std::string CStringLiteral(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') out += '\\';
    if (static_cast<unsigned char>(ch) < 0x20) continue;
    out += ch;
  }
  return out + "\"";
}

// The coefficients of piezotune/model/portable_math.hpp as C, each exactly (hexadecimal).
std::string PortableMathConstants() {
  auto hex = [](double v) {
    char text[40];
    std::snprintf(text, sizeof text, "%a", v);
    return std::string(text);
  };
  std::ostringstream out;
  out << "\n/* The coefficients of the simulator's exp, log and tanh (portable_math.hpp). */\n"
      << "static const struct {\n  double log2e, ln2_hi, ln2_lo, sqrt_half;\n"
      << "  double inverse_factorial[14], atanh[11], tanh_series[2];\n} @P@_pt = {\n  "
      << hex(math::detail::kLog2e) << ", " << hex(math::detail::kLn2Hi) << ", "
      << hex(math::detail::kLn2Lo) << ", " << hex(math::detail::kSqrtHalf) << ",\n  {";
  for (int n = 0; n < 14; ++n) out << (n ? ", " : "") << hex(math::detail::kInverseFactorial.c[n]);
  out << "},\n  {";
  for (int j = 0; j < 11; ++j) out << (j ? ", " : "") << hex(math::detail::kAtanh.c[j]);
  out << "},\n  {" << hex(math::detail::kTanhSeries.c[0]) << ", "
      << hex(math::detail::kTanhSeries.c[1]) << "}};\n";
  return out.str();
}

// One column's constants as the initializer of its <prefix>_column, as the simulator
// computes them; `history` grows to the reference history its delay compensation needs.
std::string ColumnInitializer(const GainColumn& column, const Variant& variant,
                              const PlantParameters& model, const PlantUpdate<double>& update,
                              double ts, int& history) {
  column.gains.Validate();
  variant.Validate();
  const ObserverCoefficients<double> o = MakeObserverCoefficients(
      model.a, model.b, model.dp, column.gains, variant.discretization, variant.substeps, ts);
  const ControllerCoefficients<double> k =
      MakeControllerCoefficients(model.a, model.b, model.dp, column.gains, variant, ts,
                                 PeriodFrequency(column.reference), model.U.scale());
  const bool model_based = variant.observer_model == ObserverModel::kModelBased;
  const double shift = variant.feedback_shift();
  history = std::max(history, static_cast<int>(std::ceil(shift)) + 1);
  std::ostringstream out;
  out << "  {/* " << column.name << ": " << column.reference.ToString() << " */\n"
      << "   " << CStringLiteral(column.name) << ", " << C(ts) << ", " << C(model.U.min) << ", "
      << C(model.U.max) << ",\n"
      << "   /* controller: a, b, 1/dp, lambda1, lambda2, Ts*gamma, theta_max */\n"
      << "   " << C(k.a) << ", " << C(k.b) << ", " << C(k.inv_dp) << ", " << C(k.lambda1) << ", "
      << C(k.lambda2) << ", " << C(k.gamma_ts) << ", " << C(k.theta_max) << ",\n"
      << "   /* lyapunov, nominal (0 none, 1 state, 2 reference), feedforward, d_c */\n"
      << "   " << (k.form == ControlLawForm::kLyapunov) << ", " << static_cast<int>(k.nominal)
      << ", " << k.feedforward << ", " << C(shift) << ",\n"
      << "   /* observer: 1/a, b, dp, beta, alpha, g, q, dt, substeps, implicit, model_based */\n"
      << "   " << C(o.inv_a) << ", " << C(o.b) << ", " << C(o.dp) << ", " << C(o.beta) << ", "
      << C(o.alpha) << ", " << C(o.g) << ", " << C(o.q) << ", " << C(o.dt) << ", " << o.substeps
      << ", " << o.implicit << ", " << model_based << ",\n"
      << "   /* model: tracked, Bouc-Wen A, B, C, linear states, Phi, Gamma_v, Gamma_h */\n"
      << "   " << (model_based || variant.hysteresis_feedforward) << ", " << C(model.A) << ", "
      << C(model.B) << ", " << C(model.C) << ", " << update.n << ",\n   {";
  for (int r = 0; r < kMaxLinearStates; ++r) {
    out << (r ? ",\n    {" : "{");
    for (int c = 0; c < kMaxLinearStates; ++c)
      out << (c ? ", " : "") << C(update.phi[r * kMaxLinearStates + c]);
    out << "}";
  }
  out << "},\n   {";
  for (int r = 0; r < kMaxLinearStates; ++r) out << (r ? ", " : "") << C(update.gamma_v[r]);
  out << "},\n   {";
  for (int r = 0; r < kMaxLinearStates; ++r) out << (r ? ", " : "") << C(update.gamma_h[r]);
  out << "},\n   /* the internal model of the period: harmonics, Ts*gamma_h, h_max, (cos, "
         "sin)(phi_i), "
         "(cos, sin)(i w Ts) */\n   "
      << k.harmonics << ", " << C(k.harmonic_gain_ts) << ", " << C(k.harmonic_max);
  for (const auto* row : {&k.cos_phase, &k.sin_phase, &k.cos_step, &k.sin_step}) {
    out << ",\n   {";
    for (int h = 0; h < kMaxHarmonics; ++h) out << (h ? ", " : "") << C((*row)[h]);
    out << "}";
  }
  out << "}";
  return out.str();
}

// The <prefix>_column struct of the source file.
std::string ColumnStruct(const std::string& prefix) {
  std::ostringstream out;
  out << "/* One column's constants, as the simulator computes them (src/io/export_c.cpp). */\n"
      << "typedef struct " << prefix << "_column {\n"
      << "  const char *name;\n  double ts, u_min, u_max;\n"
      << "  double ctl_a, ctl_b, inv_dp, lambda1, lambda2, gamma_ts, theta_max;\n"
      << "  int lyapunov, nominal, feedforward;\n  double shift;\n"
      << "  double inv_a, obs_b, obs_dp, beta, alpha, g, q, dt;\n  int substeps, implicit, "
         "model_based;\n"
      << "  int track_model;\n  double bw_A, bw_B, bw_C;\n  int n;\n"
      << "  double phi[" << kMaxLinearStates << "][" << kMaxLinearStates << "], gamma_v["
      << kMaxLinearStates << "], gamma_h[" << kMaxLinearStates << "];\n"
      << "  int harmonics;\n  double harmonic_gain_ts, harmonic_max;\n"
      << "  double cos_phase[" << kMaxHarmonics << "], sin_phase[" << kMaxHarmonics
      << "], cos_step[" << kMaxHarmonics << "], sin_step[" << kMaxHarmonics << "];\n"
      << "} " << prefix << "_column;\n\n";
  return out.str();
}

// The comment that opens both files: what made them, from what.
std::string ProvenanceComment(const std::string& prefix, const std::string& source,
                              const std::string& model_source) {
  std::ostringstream provenance;
  provenance << "/* Generated by piezotune " << ToolkitVersion()
             << " `export --format c` from the gain table " << source << " and the model "
             << model_source
             << ".\n * Edit those and export again instead of this file. SI units: m, s, V.\n"
             << " * The controller of docs/target.md: one call of " << prefix
             << "_step is one sample of the simulator's loop. */\n";
  return provenance.str();
}

// The placeholders of the templates (kHeader) and their values.
struct Placeholders {
  std::string prefix, guard;
  std::size_t columns = 0;
  int history = 1;

  std::string Fill(std::string text) const {
    text = Replace(std::move(text), "@P@", prefix);
    text = Replace(std::move(text), "@G@", guard);
    text = Replace(std::move(text), "@N@", std::to_string(columns));
    text = Replace(std::move(text), "@L@", std::to_string(kMaxLinearStates));
    text = Replace(std::move(text), "@K@", std::to_string(kMaxHarmonics));
    return Replace(std::move(text), "@H@", std::to_string(history));
  }
};

}  // namespace

ControllerCode ExportController(const GainTable& table, const PlantParameters& model_in,
                                const std::string& prefix, const std::string& header_name,
                                const std::string& source, const std::string& model_source) {
  if (!IsIdentifier(prefix))
    throw InputError("--prefix: '" + prefix + "' is not a C identifier ([A-Za-z_][A-Za-z0-9_]*)");
  if (table.columns.empty()) throw InputError(source + ": no columns to export");
  PlantParameters model = model_in;
  model.U = table.saturation;  // as ScenarioForColumn: the table's range
  model.Validate();
  const double ts = table.sample_time;
  Placeholders placeholders{prefix, prefix, table.columns.size()};
  for (char& ch : placeholders.guard)
    ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));

  // The model's exact discretisation, as ScenarioLoop computes the controller's model.
  const PlantUpdate<double> update =
      DiscretePlant<double>(PlantCoefficients<double>::FromParameters(model), ts).update();
  std::ostringstream columns;
  columns << "static const " << prefix << "_column " << prefix << "_columns[" << placeholders.guard
          << "_NUM_COLUMNS] = {\n";
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& column = table.columns[i];
    columns << ColumnInitializer(column, table.variant_of(column), model, update, ts,
                                 placeholders.history)
            << (i + 1 < table.columns.size() ? "," : "") << "\n";
  }
  columns << "};\n";

  const std::string provenance = ProvenanceComment(prefix, source, model_source);
  ControllerCode code;
  code.header = provenance + placeholders.Fill(kHeader);
  code.source = provenance + "#include \"" + header_name +
                "\"\n\n#include <math.h>\n#include <stdint.h>\n#include <string.h>\n\n" +
                ColumnStruct(prefix) + placeholders.Fill(columns.str()) +
                placeholders.Fill(PortableMathConstants()) + placeholders.Fill(kSourceCode);
  return code;
}

}  // namespace piezotune
