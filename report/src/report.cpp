#include "piezotune/report/report.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "piezotune/io/input_error.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/report/html.hpp"
#include "piezotune/report/plot.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::report {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMicrometre = 1e6;   // m -> µm
constexpr double kMillimetre = 1e3;   // m -> mm
constexpr double kNanometre = 1e9;    // m -> nm
constexpr double kMillisecond = 1e3;  // s -> ms
// Quasi-static loop: 1 Hz is three decades below the resonance (2.4 kHz for the paper's
// plant), so the loop shows hysteresis, not dynamics; two periods, the second drawn.
constexpr double kLoopFrequency = 1.0;     // [Hz]
constexpr double kLoopSampleTime = 1e-4;   // [s], 10^4 points per period
// Observer plots: the first part of the run, where convergence happens (the paper
// claims < 6 ms), at least this long and at least twice the convergence time.
constexpr double kObserverWindow = 0.02;  // [s]
// Step plots: long enough to show settling: at least this, at least 3x the settling time.
constexpr double kStepWindow = 0.01;      // [s]
// Voltage plots: when |u_cmd| exceeds this multiple of U, the view is clipped to it so
// the +-U lines and the applied voltage stay readable.
constexpr double kVoltageView = 1.6;
constexpr double kMinusThreeDb = -3.0103;  // 20 log10(1/sqrt(2)) [dB]
// Magnitude plots stop here: below it a closed loop has long stopped following, and a
// few near-zero gains (failing gains) would squash the readable part of the curve.
constexpr double kSweepFloor = -60.0;      // [dB]

const char* kBlue = "#1f77b4";
const char* kOrange = "#ff7f0e";
const char* kGreen = "#2ca02c";
const char* kRed = "#d62728";
const char* kPurple = "#9467bd";
const char* kGrey = "#555555";

// Time axis in ms for short runs, in s for long ones.
struct TimeAxis {
  double scale;
  std::string label;
};
TimeAxis TimeAxisFor(double span) {
  return span < 2.0 ? TimeAxis{kMillisecond, "t [ms]"} : TimeAxis{1.0, "t [s]"};
}

std::vector<double> Scaled(const std::vector<double>& v, double scale, std::size_t count = SIZE_MAX) {
  std::vector<double> out;
  const std::size_t n = std::min(count, v.size());
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(v[i] * scale);
  return out;
}

std::vector<double> Difference(const std::vector<double>& a, const std::vector<double>& b, double scale) {
  std::vector<double> out(std::min(a.size(), b.size()));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = (a[i] - b[i]) * scale;
  return out;
}

// The page under construction: HTML with plot placeholders, and the plots to render.
class Page {
 public:
  std::ostringstream html;

  // Adds a figure; its SVG replaces the placeholder after rendering.
  void Figure(Plot plot, const std::string& caption) {
    html << "<figure class=\"plot\" data-plot=\"" << plots_.size() << "\">" << Placeholder(plots_.size())
         << "<figcaption>" << caption << "</figcaption></figure>\n";
    plots_.push_back(std::move(plot));
  }
  const std::vector<Plot>& plots() const { return plots_; }
  static std::string Placeholder(std::size_t i) { return "@@PIEZOTUNE_PLOT_" + std::to_string(i) + "@@"; }

 private:
  std::vector<Plot> plots_;
};

struct ParameterInfo {
  const char* name;
  const char* unit;
  const char* meaning;
};
constexpr ParameterInfo kParameters[] = {
    {"a", "s²", "inertia coefficient"},   {"b", "s", "damping coefficient"},
    {"dp", "m/V", "piezoelectric gain"},  {"A", "m/V", "Bouc-Wen A"},
    {"B", "1/V", "Bouc-Wen B"},           {"C", "1/V", "Bouc-Wen C"},
    {"U", "V", "amplifier voltage limit"}};

double ParameterValue(const PlantParameters& p, const std::string& name) {
  if (name == "a") return p.a;
  if (name == "b") return p.b;
  if (name == "dp") return p.dp;
  if (name == "A") return p.A;
  if (name == "B") return p.B;
  if (name == "C") return p.C;
  if (name == "U") return p.U;
  return kNotMeasured;
}

// A bandwidth for people: +inf from BandwidthFromSweep means the gain stayed above
// -3 dB up to the sweep's last frequency.
std::string BandwidthText(double bandwidth, const std::vector<double>& frequencies) {
  if (std::isinf(bandwidth) && bandwidth > 0 && !frequencies.empty())
    return "&gt; " + FormatScaled(frequencies.back(), 1.0, "Hz") + " (above the sweep)";
  return FormatScaled(bandwidth, 1.0, "Hz");
}

// ---------------------------------------------------------------- model section

void ModelSection(Page& page, const ReportInputs& in, const ReportOptions& options) {
  const PlantParameters& p = in.model.parameters;
  const ParameterCovariance& cov = in.model.covariance;
  auto& h = page.html;
  h << "<section id=\"model\"><h2>Model</h2>\n<p class=\"source\">" << HtmlEscape(in.model_path);
  if (!in.model.description.empty()) h << " — " << HtmlEscape(in.model.description);
  h << "</p>\n";
  // What identify could not vouch for, and what does not match, before any number.
  if (!in.model.warnings.empty() || !in.notes.empty()) {
    h << "<ul class=\"warnings\">\n";
    for (const std::string& w : in.model.warnings) h << "<li>Warning: " << HtmlEscape(w) << "</li>\n";
    for (const std::string& n : in.notes) h << "<li>Note: " << HtmlEscape(n) << "</li>\n";
    h << "</ul>\n";
  }

  auto covariance_index = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < cov.names.size(); ++i)
      if (cov.names[i] == name) return static_cast<int>(i);
    return -1;
  };
  std::vector<std::vector<std::string>> rows;
  auto add_row = [&](const std::string& name, const std::string& unit, const std::string& meaning, double value) {
    const int i = covariance_index(name);
    double se = kNotMeasured;
    if (i >= 0 && static_cast<std::size_t>(i) < cov.matrix.size()) se = std::sqrt(std::max(0.0, cov.matrix[i][i]));
    const double relative = std::isfinite(se) && value != 0.0 ? 100.0 * se / std::abs(value) : kNotMeasured;
    rows.push_back({"<b>" + HtmlEscape(name) + "</b> " + HtmlEscape(meaning), FormatValue(value, 5),
                    FormatValue(se, 3), FormatValue(relative, 3), HtmlEscape(unit)});
  };
  for (const auto& info : kParameters) add_row(info.name, info.unit, info.meaning, ParameterValue(p, info.name));
  for (std::size_t i = 0; i < p.creep.size(); ++i) {
    add_row("tau" + std::to_string(i + 1), "s", "creep time constant", p.creep[i].tau);
    add_row("k" + std::to_string(i + 1), "m/V", "creep gain", p.creep[i].k);
  }
  h << "<div class=\"cols\"><div><h3>Parameters</h3>\n"
    << HtmlTable({"parameter", "value", "std. error", "rel. [%]", "unit"}, rows, "numbers")
    << "<p class=\"note\">Standard errors: square roots of the covariance diagonal in "
    << HtmlEscape(in.model_path) << (cov.empty() ? " (none given: “—”)" : "") << ".</p>\n";

  const double fn = p.natural_frequency() / (2.0 * kPi);
  h << "<h3>Derived</h3>\n"
    << HtmlTable({"quantity", "value"},
                 {{"resonance 1/(2π√a)", FormatScaled(fn, 1.0, "Hz")},
                  {"damping ratio b/(2√a)", FormatValue(p.damping_ratio(), 3)},
                  {"hysteresis saturation A/(B+C)", FormatScaled(p.hysteresis_saturation(), kMicrometre, "µm")},
                  {"static range dp·U", FormatScaled(p.dp * p.U, kMicrometre, "µm")},
                  {"Bouc-Wen bounded (B &gt; |C|)", p.B > std::abs(p.C) ? "yes" : "<b>no</b>"}},
                 "numbers")
    << "</div>\n";

  h << "<div><h3>Correlation matrix</h3>\n";
  if (cov.empty()) {
    h << "<p class=\"note\">The model file carries no covariance (not identified here, or given by "
         "hand).</p>\n";
  } else {
    std::vector<std::string> header = {""};
    for (const auto& n : cov.names) header.push_back(HtmlEscape(n));
    std::vector<std::vector<std::string>> corr;
    for (std::size_t i = 0; i < cov.names.size(); ++i) {
      std::vector<std::string> row = {"<b>" + HtmlEscape(cov.names[i]) + "</b>"};
      for (std::size_t j = 0; j < cov.names.size(); ++j) {
        const double d = std::sqrt(cov.matrix[i][i] * cov.matrix[j][j]);
        const double r = d > 0.0 ? cov.matrix[i][j] / d : kNotMeasured;
        // Cell shade by |r|: red positive, blue negative; |r| > 0.9 in bold.
        const double strength = std::isfinite(r) ? std::min(1.0, std::abs(r)) : 0.0;
        const int fade = static_cast<int>(std::lround(255.0 - 150.0 * strength));
        char style[96];
        std::snprintf(style, sizeof style, "background:rgb(%d,%d,%d)", r >= 0 ? 255 : fade, fade,
                      r >= 0 ? fade : 255);
        std::string text = FormatValue(r, 2);
        if (i != j && std::abs(r) > 0.9) text = "<b>" + text + "</b>";
        row.push_back("<span class=\"corr\" style=\"" + std::string(style) + "\">" + text + "</span>");
      }
      corr.push_back(row);
    }
    h << HtmlTable(header, corr, "numbers corr")
      << "<p class=\"note\">r = cov(i,j)/(σ<sub>i</sub>σ<sub>j</sub>); |r| &gt; 0.9 in bold: those "
         "parameters are hard to tell apart from these data.</p>\n";
  }
  if (!in.model.fit_report.is_null())
    h << "<details><summary>Fit report from " << HtmlEscape(in.model_path) << "</summary><pre>"
      << HtmlEscape(in.model.fit_report.dump(2)) << "</pre></details>\n";
  h << "</div></div>\n";

  // The model's quasi-static loop, and the measured ones.
  const Scenario loop = OpenLoopScenario(
      p, ParseSignal("sine:amplitude=" + FormatNumber(p.U) + ",frequency=" + FormatNumber(kLoopFrequency), "loop input"),
      kLoopSampleTime, 2.0 / kLoopFrequency);
  Trace trace;
  SimulateScenario(loop, &trace);
  const std::size_t half = trace.t.size() / 2;
  const std::vector<double> u(trace.u_applied.begin() + static_cast<long>(half), trace.u_applied.end());
  const std::vector<double> x(trace.x.begin() + static_cast<long>(half), trace.x.end());
  Plot plot;
  plot.title = "Hysteresis loop: deflection against voltage";
  plot.x_label = "u [V]";
  plot.y_label = "y [µm]";
  plot.key = "top left";
  plot.series.push_back(MakeSeries("model, ±U sine at 1 Hz", u, Scaled(x, kMicrometre), options.max_points, kGrey));
  h << "<div class=\"plots\">\n";
  page.Figure(plot, "The model's loop under a quasi-static sine of amplitude U (second period); "
                    "each record's measured loop is under Records.");
  h << "</div></section>\n";
}

// ---------------------------------------------------------------- records section

}  // namespace

RecordComparison CompareRecord(const PlantParameters& p, const Record& record) {
  const std::size_t n = record.size();
  std::vector<double> t(n);
  for (std::size_t k = 0; k < n; ++k) t[k] = record.t[k] - record.t.front();
  Signal input;
  input.kind = SignalKind::kCsv;
  input.csv_path = record.file;
  input.samples = std::make_shared<CubicSpline>(t, record.u);
  const Scenario s = OpenLoopScenario(p, input, record.sample_time, static_cast<double>(n) * record.sample_time);
  Trace trace;
  RecordComparison c;
  c.diverged = SimulateScenario(s, &trace).diverged;
  std::vector<double> x = trace.x;
  x.resize(n, kNotMeasured);
  double sum = 0.0, mean_y = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    sum += record.y[k] - x[k];
    mean_y += record.y[k];
  }
  c.offset = c.diverged ? 0.0 : sum / static_cast<double>(n);
  mean_y /= static_cast<double>(n);
  double ss_res = 0.0, ss_tot = 0.0, max_error = 0.0;
  c.y_hat.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    c.y_hat[k] = x[k] + c.offset;
    const double e = record.y[k] - c.y_hat[k];
    ss_res += e * e;
    ss_tot += (record.y[k] - mean_y) * (record.y[k] - mean_y);
    max_error = std::max(max_error, std::abs(e));
  }
  if (!c.diverged) {
    c.rmse = std::sqrt(ss_res / static_cast<double>(n));
    c.max_error = max_error;
    if (ss_tot > 0.0) c.fit_percent = 100.0 * (1.0 - std::sqrt(ss_res / ss_tot));
  }
  return c;
}

namespace {

void RecordsSection(Page& page, const std::vector<Record>& records,
                    const std::vector<RecordComparison>& comparisons, const ReportOptions& options) {
  if (records.empty()) return;
  auto& h = page.html;
  h << "<section id=\"records\"><h2>Records: measured against simulated</h2>\n"
    << "<p class=\"note\">Simulated: the model's free run on the record's input from rest, plus the "
       "constant output offset that fits the record best (stated per record). Fit % = "
       "100·(1 − ‖y − ŷ‖/‖y − mean y‖).</p>\n";
  std::vector<std::vector<std::string>> rows;
  for (std::size_t r = 0; r < records.size(); ++r) {
    const Record& rec = records[r];
    const RecordComparison& c = comparisons[r];
    rows.push_back({HtmlEscape(rec.file), std::to_string(rec.size()), FormatScaled(rec.sample_time, kMillisecond, "ms"),
                    c.diverged ? "<b>diverged</b>" : FormatValue(c.fit_percent, 4),
                    FormatScaled(c.rmse, kNanometre, "nm"), FormatScaled(c.max_error, kNanometre, "nm"),
                    FormatScaled(c.offset, kNanometre, "nm")});
  }
  h << HtmlTable({"record", "samples", "Ts", "fit [%]", "RMSE", "max |error|", "offset"}, rows, "numbers");
  h << "<div class=\"plots\">\n";
  for (std::size_t r = 0; r < records.size(); ++r) {
    const Record& rec = records[r];
    const RecordComparison& c = comparisons[r];
    const std::string name = std::filesystem::path(rec.file).filename().string();
    const TimeAxis axis = TimeAxisFor(rec.t.back() - rec.t.front());
    const std::vector<double> t = Scaled(rec.t, axis.scale);
    Plot out;
    out.title = name + ": output, measured and simulated";
    out.x_label = axis.label;
    out.y_label = "y [µm]";
    out.series.push_back(MakeSeries("measured y", t, Scaled(rec.y, kMicrometre), options.max_points, kBlue));
    out.series.push_back(MakeSeries("simulated ŷ", t, Scaled(c.y_hat, kMicrometre), options.max_points, kOrange));
    out.series.back().dashed = true;
    page.Figure(out, HtmlEscape(name) + ": fit " + FormatValue(c.fit_percent, 4) + " %, offset " +
                         FormatScaled(c.offset, kNanometre, "nm") + ".");
    Plot residual;
    residual.title = name + ": residual y − ŷ";
    residual.x_label = axis.label;
    residual.y_label = "y − ŷ [µm]";
    residual.series.push_back(MakeSeries("residual", t, Difference(rec.y, c.y_hat, kMicrometre), options.max_points, kRed));
    residual.horizontal.push_back({0.0, "zero", kGrey, false});
    page.Figure(residual, HtmlEscape(name) + ": RMSE " + FormatScaled(c.rmse, kNanometre, "nm") +
                              ", max " + FormatScaled(c.max_error, kNanometre, "nm") + ".");
    Plot loop;
    loop.title = name + ": loop y against u";
    loop.x_label = "u [V]";
    loop.y_label = "y [µm]";
    loop.key = "top left";
    Series measured = MakeSeries("measured", rec.u, Scaled(rec.y, kMicrometre), options.max_points, kBlue);
    measured.points = true;
    measured.line_width = 0.6;  // marker size 0.3
    loop.series.push_back(std::move(measured));
    // A line through the model's points reads well while every sample is drawn; once a
    // long record is downsampled, lines would join distant samples, so points again.
    Series modelled = MakeSeries("modelled", rec.u, Scaled(c.y_hat, kMicrometre), options.max_points, kOrange);
    if (rec.size() > options.max_points) {
      modelled.points = true;
      modelled.line_width = 0.4;  // marker size 0.2, on top of the measured points
    }
    loop.series.push_back(std::move(modelled));
    page.Figure(loop, HtmlEscape(name) + ": measured points and the model's output for the same input.");
  }
  h << "</div></section>\n";
}

// ---------------------------------------------------------------- gain-table sections

struct ColumnRuns {
  Scenario nominal;
  Trace trace;
  ScenarioResult result;
  Scenario step;
  Trace step_trace;
  ScenarioResult step_result;
  std::vector<double> frequencies, gains;  // sweep: fundamental gain x/xd [-]
  double bandwidth = kNotMeasured;          // [Hz]
  int sweep_diverged = 0;
};

void GainTableSection(Page& page, const GainTable& table, const std::string& path,
                      const std::vector<ColumnRuns>& runs) {
  auto& h = page.html;
  const Variant& v = table.variant;
  h << "<section id=\"gains\"><h2>Gain table</h2>\n<p class=\"source\">" << HtmlEscape(path)
    << (table.complete ? "" : " — <b>incomplete (interrupted tune)</b>") << "</p>\n"
    << "<p>Ts = " << FormatScaled(table.sample_time, kMillisecond, "ms") << ", U = "
    << FormatScaled(table.saturation, 1.0, "V") << "; control law <b>" << ToString(v.control_law)
    << "</b>, nominal term <b>" << ToString(v.nominal_term) << "</b>, hysteresis feed-forward <b>"
    << (v.hysteresis_feedforward ? "on" : "off") << "</b>, observer <b>" << ToString(v.observer_model)
    << "</b>, " << ToString(v.discretization) << " with " << v.substeps << " sub-step"
    << (v.substeps == 1 ? "" : "s") << " per Ts; delay compensation <b>" << ToString(v.delay_compensation)
    << "</b>" << (v.delay_compensation == DelayCompensation::kAligned ? " (d<sub>c</sub> = " + FormatValue(v.compensated_delay) + " samples)" : "")
    << ".</p>\n";
  for (const GainColumn& c : table.columns) {
    if (!c.variant) continue;
    const Variant& own = *c.variant;
    h << "<p>Column <b>" << HtmlEscape(c.name) << "</b> runs its own variant: control law " << ToString(own.control_law)
      << ", nominal term " << ToString(own.nominal_term) << ", hysteresis feed-forward "
      << (own.hysteresis_feedforward ? "on" : "off") << ", observer " << ToString(own.observer_model) << ", "
      << ToString(own.discretization) << " with " << own.substeps << " sub-step" << (own.substeps == 1 ? "" : "s")
      << ", delay compensation " << ToString(own.delay_compensation) << " (d<sub>c</sub> = "
      << FormatValue(own.compensated_delay) << ").</p>\n";
  }
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& c = table.columns[i];
    const ScenarioMetrics& m = runs[i].result.metrics;
    rows.push_back({"<b>" + HtmlEscape(c.name) + "</b>", HtmlEscape(c.reference.ToString()),
                    FormatValue(c.gains.beta), FormatValue(c.gains.alpha), FormatValue(c.gains.lambda1),
                    FormatValue(c.gains.lambda2), FormatValue(c.gains.gamma),
                    std::isfinite(c.gains.theta_max) ? FormatScaled(c.gains.theta_max, kMicrometre, "µm") : "none",
                    runs[i].result.diverged ? "<b>diverged</b>" : FormatValue(m.max_error_percent, 3),
                    FormatValue(m.max_abs_u_cmd, 3), FormatValue(m.observer_convergence_time * kMillisecond, 3),
                    FormatValue(runs[i].step_result.metrics.settling_time * kMillisecond, 3),
                    std::isinf(runs[i].bandwidth) && runs[i].bandwidth > 0 && !runs[i].frequencies.empty()
                        ? "&gt; " + FormatValue(runs[i].frequencies.back(), 4)
                        : FormatValue(runs[i].bandwidth, 3)});
  }
  h << HtmlTable({"column", "reference", "β [m<sup>½</sup>/s]", "α [m/s²]", "λ<sub>1</sub> [1/s]",
                  "λ<sub>2</sub> [1/s]", "γ [1/s]", "θ<sub>max</sub>", "max error [%]", "max |u<sub>cmd</sub>| [V]",
                  "observer conv. [ms]", "step settling [ms]", "bandwidth [Hz]"},
                 rows, "numbers left2")
    << "<p class=\"note\">Right of the gains: what this report's nominal simulation of each column "
       "achieves on the model (steady-state max |x − xd| in % of the amplitude, the 2% settling "
       "time of the step response, the −3 dB bandwidth of the harmonic sweep).</p>\n</section>\n";
}

void ColumnSection(Page& page, const GainColumn& column, const ColumnRuns& runs, const GainTable& table,
                   const ReportOptions& options) {
  auto& h = page.html;
  const ScenarioMetrics& m = runs.result.metrics;
  const Trace& tr = runs.trace;
  const double u_limit = table.saturation;
  h << "<section class=\"column\" id=\"column-" << HtmlEscape(column.name) << "\"><h2>Column "
    << HtmlEscape(column.name) << " — " << HtmlEscape(column.reference.ToString()) << "</h2>\n";
  if (runs.result.diverged)
    h << "<p class=\"fail\">The closed loop diverged after " << runs.result.samples << " samples.</p>\n";
  h << HtmlTable({"max error", "RMS error", "max |u<sub>cmd</sub>|", "saturated", "observer conv.",
                  "step rise 10–90%", "step settling 2%", "overshoot", "bandwidth −3 dB"},
                 {{FormatScaled(m.max_error, kMicrometre, "µm") + " (" + FormatValue(m.max_error_percent, 3) + " %)",
                   FormatScaled(m.rms_error, kMicrometre, "µm"), FormatScaled(m.max_abs_u_cmd, 1.0, "V"),
                   FormatValue(100.0 * m.saturated_fraction, 3) + " %",
                   FormatScaled(m.observer_convergence_time, kMillisecond, "ms"),
                   FormatScaled(runs.step_result.metrics.rise_time, kMillisecond, "ms"),
                   FormatScaled(runs.step_result.metrics.settling_time, kMillisecond, "ms"),
                   FormatValue(runs.step_result.metrics.overshoot_percent, 3) + " %",
                   BandwidthText(runs.bandwidth, runs.frequencies)}},
                 "numbers");
  h << "<div class=\"plots\">\n";
  if (tr.t.empty()) {
    h << "</div></section>\n";
    return;
  }
  const TimeAxis axis = TimeAxisFor(tr.t.back());
  const std::vector<double> t = Scaled(tr.t, axis.scale);
  const std::size_t n = options.max_points;
  const std::string name = column.name;

  Plot tracking;
  tracking.title = name + ": tracking";
  tracking.x_label = axis.label;
  tracking.y_label = "deflection [µm]";
  tracking.series.push_back(MakeSeries("reference xd", t, Scaled(tr.xd, kMicrometre), n, kGrey));
  tracking.series.back().dashed = true;
  tracking.series.push_back(MakeSeries("deflection x", t, Scaled(tr.x, kMicrometre), n, kBlue));
  page.Figure(tracking, "Reference and true deflection over the whole run.");

  Plot error;
  error.title = name + ": tracking error x − xd";
  error.x_label = axis.label;
  error.y_label = "x − xd [µm]";
  error.series.push_back(MakeSeries("error", t, Difference(tr.x, tr.xd, kMicrometre), n, kRed));
  if (column.reference.periodic()) {
    const double start = std::max(0.0, tr.t.back() + runs.nominal.sample_time - 2.0 * column.reference.period());
    error.vertical.push_back({start * axis.scale, "steady-state window", kGrey, true});
  }
  if (std::isfinite(m.max_error)) {
    error.horizontal.push_back({m.max_error * kMicrometre, "±max steady-state error", kPurple, true});
    error.horizontal.push_back({-m.max_error * kMicrometre, "", kPurple, true});
  }
  page.Figure(error, "Steady-state max |x − xd| = " + FormatScaled(m.max_error, kMicrometre, "µm") + " (" +
                         FormatValue(m.max_error_percent, 3) + " % of the " +
                         (column.reference.periodic() ? "amplitude), over the last two periods."
                                                      : "reference scale), over the last 20% of the run."));

  Plot voltage;
  voltage.title = name + ": control voltage";
  voltage.x_label = axis.label;
  voltage.y_label = "u [V]";
  voltage.series.push_back(MakeSeries("commanded u_cmd", t, tr.u_cmd, n, kOrange));
  voltage.series.push_back(MakeSeries("applied sat(u)", t, tr.u_applied, n, kBlue));
  voltage.horizontal.push_back({u_limit, "+U", kRed, true});
  voltage.horizontal.push_back({-u_limit, "−U", kRed, true});
  std::string clipped;
  if (m.max_abs_u_cmd > kVoltageView * u_limit) {
    voltage.y_range = std::pair(-kVoltageView * u_limit, kVoltageView * u_limit);
    clipped = " The view is clipped to ±" + FormatValue(kVoltageView * u_limit, 3) + " V; max |u_cmd| = " +
              FormatScaled(m.max_abs_u_cmd, 1.0, "V") + ".";
  }
  page.Figure(voltage, "Commanded and applied voltage with the amplifier limits ±U; saturated " +
                           FormatValue(100.0 * m.saturated_fraction, 3) + " % of the samples." + clipped);

  // Observer: the first part of the run.
  double window = kObserverWindow;
  if (std::isfinite(m.observer_convergence_time)) window = std::max(window, 2.0 * m.observer_convergence_time);
  window = std::min(window, tr.t.back());
  const std::size_t count = static_cast<std::size_t>(
      std::upper_bound(tr.t.begin(), tr.t.end(), window) - tr.t.begin());
  const TimeAxis obs_axis = TimeAxisFor(window);
  const std::vector<double> t_obs = Scaled(tr.t, obs_axis.scale, count);
  Plot position;
  position.title = name + ": observer position estimate";
  position.x_label = obs_axis.label;
  position.y_label = "deflection [µm]";
  position.series.push_back(MakeSeries("true x", t_obs, Scaled(tr.x, kMicrometre, count), n, kBlue));
  position.series.push_back(MakeSeries("estimate x̂₁", t_obs, Scaled(tr.x1_hat, kMicrometre, count), n, kOrange));
  position.series.back().dashed = true;
  position.series.push_back(MakeSeries("measured y", t_obs, Scaled(tr.y, kMicrometre, count), n, kGrey));
  position.series.back().line_width = 0.8;
  Plot velocity;
  velocity.title = name + ": observer velocity estimate";
  velocity.x_label = obs_axis.label;
  velocity.y_label = "velocity [mm/s]";
  velocity.series.push_back(MakeSeries("sampled x'(t_k)", t_obs, Scaled(tr.x_dot, kMillimetre, count), n, kGrey));
  velocity.series.back().line_width = 0.8;
  velocity.series.push_back(MakeSeries("mean velocity (x_{k+1} − x_k)/Ts", t_obs, Scaled(tr.x_dot_mean, kMillimetre, count), n, kBlue));
  velocity.series.push_back(MakeSeries("estimate x̂₂", t_obs, Scaled(tr.x2_hat, kMillimetre, count), n, kOrange));
  velocity.series.back().dashed = true;
  if (std::isfinite(m.observer_convergence_time) && m.observer_convergence_time <= window) {
    position.vertical.push_back({m.observer_convergence_time * obs_axis.scale, "converged", kGreen, true});
    velocity.vertical.push_back({m.observer_convergence_time * obs_axis.scale, "converged", kGreen, true});
  }
  const std::string convergence = "Observer convergence (|x̂₁ − x| ≤ 1% of the amplitude and |x̂₂ − x̄'| ≤ 2% "
                                  "of the peak rate for the rest of the run, x̄' the mean velocity over the sample): " +
                                  FormatScaled(m.observer_convergence_time, kMillisecond, "ms") + ". Steady-state RMS of x̂₁ − x: " +
                                  FormatValue(m.observer_position_rms_percent, 3) + " % of the amplitude; of x̂₂ − x̄': " +
                                  FormatValue(m.observer_velocity_rms_percent, 3) + " % of the peak rate.";
  page.Figure(position, "The first " + FormatScaled(window, kMillisecond, "ms") + ". " + convergence);
  page.Figure(velocity, "The first " + FormatScaled(window, kMillisecond, "ms") +
                            ". x̂₂ is compared with the mean velocity over each sample: the plant rings at its resonance "
                            "(near the Nyquist rate) on every zero-order-hold step, which the sampled x'(t_k) shows and no "
                            "observer at this sample time can follow. The sensor's quantisation q also puts a grain of "
                            "q/Ts on any velocity estimate (" +
                            FormatValue(runs.nominal.measurement.quantization / runs.nominal.sample_time * kMillimetre, 3) +
                            " mm/s here).");

  // Step response.
  const ScenarioMetrics& sm = runs.step_result.metrics;
  const Trace& st = runs.step_trace;
  if (!st.t.empty()) {
    const double height = runs.step.reference.height;
    const double t0 = runs.step.reference.step_time;
    double step_window = kStepWindow;
    if (std::isfinite(sm.settling_time)) step_window = std::max(step_window, t0 + 3.0 * sm.settling_time);
    step_window = std::min(step_window, st.t.back());
    const std::size_t step_count = static_cast<std::size_t>(
        std::upper_bound(st.t.begin(), st.t.end(), step_window) - st.t.begin());
    const TimeAxis step_axis = TimeAxisFor(step_window);
    const std::vector<double> ts = Scaled(st.t, step_axis.scale, step_count);
    Plot step;
    step.title = name + ": step response, " + FormatScaled(height, kMicrometre, "µm");
    step.x_label = step_axis.label;
    step.y_label = "deflection [µm]";
    step.key = "bottom right";
    step.x_range = std::pair(0.0, step_window * step_axis.scale);
    step.series.push_back(MakeSeries("reference xd", ts, Scaled(st.xd, kMicrometre, step_count), n, kGrey));
    step.series.back().dashed = true;
    step.series.push_back(MakeSeries("deflection x", ts, Scaled(st.x, kMicrometre, step_count), n, kBlue));
    step.horizontal.push_back({0.1 * height * kMicrometre, "10% / 90%", kGreen, true});
    step.horizontal.push_back({0.9 * height * kMicrometre, "", kGreen, true});
    step.horizontal.push_back({1.02 * height * kMicrometre, "±2% band", kPurple, true});
    step.horizontal.push_back({0.98 * height * kMicrometre, "", kPurple, true});
    if (std::isfinite(sm.settling_time) && t0 + sm.settling_time <= step_window)
      step.vertical.push_back({(t0 + sm.settling_time) * step_axis.scale,
                               "settled: " + FormatScaled(sm.settling_time, kMillisecond, "ms"), kRed, true});
    page.Figure(step, "Rise 10–90% " + FormatScaled(sm.rise_time, kMillisecond, "ms") + ", settling (2%) " +
                          FormatScaled(sm.settling_time, kMillisecond, "ms") + ", overshoot " +
                          FormatValue(sm.overshoot_percent, 3) + " %" +
                          (runs.step_result.diverged ? " — <b>diverged</b>" : "") + ".");
  }

  // Harmonic sweep.
  if (!runs.frequencies.empty()) {
    std::vector<double> db;
    for (const double g : runs.gains) db.push_back(g > 0.0 && std::isfinite(g) ? 20.0 * std::log10(g) : kNotMeasured);
    Plot sweep;
    sweep.title = name + ": closed-loop magnitude x/xd";
    sweep.x_label = "f [Hz]";
    sweep.y_label = "|X/Xd| [dB]";
    sweep.log_x = true;
    sweep.key = "bottom left";
    Series s = MakeSeries("harmonic sweep", runs.frequencies, db, runs.frequencies.size(), kBlue);
    sweep.series.push_back(s);
    s.points = true;
    s.title = "sweep points";
    sweep.series.push_back(s);
    sweep.horizontal.push_back({kMinusThreeDb, "−3 dB", kRed, true});
    double lowest = 0.0, highest = 0.0;
    for (const double d : db) {
      if (!std::isfinite(d)) continue;
      lowest = std::min(lowest, d);
      highest = std::max(highest, d);
    }
    std::string floor_note;
    if (lowest < kSweepFloor) {
      sweep.y_range = std::pair(kSweepFloor, std::max(highest, 0.0) + 3.0);
      floor_note = " The view stops at " + FormatValue(kSweepFloor, 3) + " dB; the lowest gain is " +
                   FormatValue(lowest, 4) + " dB.";
    }
    if (std::isfinite(runs.bandwidth))
      sweep.vertical.push_back({runs.bandwidth, "bandwidth " + FormatScaled(runs.bandwidth, 1.0, "Hz"), kGreen, true});
    page.Figure(sweep, "Gain of the fundamental of x over xd, least squares over whole periods, one closed-loop "
                       "run per frequency. Bandwidth (first crossing of −3 dB): " +
                           BandwidthText(runs.bandwidth, runs.frequencies) +
                           (runs.sweep_diverged ? "; " + std::to_string(runs.sweep_diverged) + " runs diverged" : "") +
                           "." + floor_note);
  }
  h << "</div></section>\n";
}

void VerifySection(Page& page, const std::string& spec_path, const VerifyResult& v) {
  auto& h = page.html;
  h << "<section id=\"verify\"><h2>Verification against " << HtmlEscape(spec_path) << ": "
    << (v.all_pass ? "<span class=\"pass\">all requirements met</span>" : "<span class=\"fail\">FAILED</span>")
    << "</h2>\n";
  std::vector<std::vector<std::string>> rows;
  for (const VerifyRow& r : v.rows) {
    // Times in ms, as everywhere else on the page.
    const bool seconds = r.unit == "s";
    const double scale = seconds ? kMillisecond : 1.0;
    const std::string unit = seconds ? "ms" : r.unit;
    rows.push_back({HtmlEscape(r.column), HtmlEscape(r.requirement),
                    HtmlEscape(r.comparison) + " " + FormatScaled(r.required, scale, unit),
                    r.requirement == "min_bandwidth" && std::isinf(r.achieved) && r.achieved > 0
                        ? "above the sweep"
                        : FormatScaled(r.achieved, scale, unit),
                    FormatScaled(r.margin, scale, unit),
                    r.pass ? "<span class=\"pass\">pass</span>" : "<span class=\"fail\">FAIL</span>"});
  }
  h << HtmlTable({"column", "requirement", "required", "achieved (worst case)", "margin", ""}, rows,
                 "numbers left2")
    << "<p class=\"note\">Worst case over the spec's robust set: " << v.plants << " plant"
    << (v.plants == 1 ? "" : "s") << " × " << v.noise_seeds << " noise seed" << (v.noise_seeds == 1 ? "" : "s")
    << ", " << v.scenarios << " closed-loop runs (the same assessment as <code>piezotune verify</code>).";
  for (const std::string& note : v.notes) h << " Note: " << HtmlEscape(note) << ".";
  h << "</p>\n";
  // Where the worst case is, and what no controller can do (the feasibility bound).
  std::vector<std::vector<std::string>> robustness;
  for (const auto& c : v.robustness) {
    const nlohmann::json& f = c.feasibility;
    std::string infeasible;
    for (const auto& p : f.at("infeasible_plants"))
      infeasible += (infeasible.empty() ? "" : "<br>") + HtmlEscape(p.at("plant").get<std::string>()) + ": " +
                    FormatValue(p.at("bound_V").get<double>(), 4) + " V";
    if (!infeasible.empty())
      infeasible = (f.value("policy", "") == "exclude" ? "excluded from the runs:<br>" : "<b>not excluded</b>:<br>") + infeasible;
    robustness.push_back({HtmlEscape(c.column), HtmlEscape(c.worst_plant),
                          f.at("nominal_bound_V").is_number() ? FormatValue(f.at("nominal_bound_V").get<double>(), 4) : "",
                          FormatValue(f.value("worst_bound_V", 0.0), 4) + " (" + HtmlEscape(f.value("worst_bound_plant", "")) + ")",
                          infeasible.empty() ? "none" : infeasible});
  }
  if (!robustness.empty())
    h << HtmlTable({"column", "worst error at", "bound nominal [V]", "bound worst [V]", "plants above U"}, robustness,
                   "left2")
      << "<p class=\"note\">The feasibility bound is the peak voltage the exact inverse of the plant needs to "
         "track the column's reference from rest, hysteresis included: no controller tracks it with less. "
         "A plant whose bound exceeds U cannot be tracked by any controller under the amplifier's limit.</p>\n";
  h << "</section>\n";
}

const char* kStyle = R"(
body{font-family:"DejaVu Sans",Helvetica,Arial,sans-serif;margin:0 auto;max-width:1340px;padding:16px 24px;color:#222;background:#fafafa}
h1{font-size:1.6em;margin:.2em 0}h2{font-size:1.25em;border-bottom:2px solid #1f77b4;padding-bottom:4px;margin-top:1.6em}
h3{font-size:1.05em;margin:.8em 0 .3em}
table{border-collapse:collapse;margin:.4em 0;background:#fff;font-size:.9em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}th{background:#eef3f8}
table.numbers td{text-align:right;font-variant-numeric:tabular-nums}table.numbers td:first-child{text-align:left}
table.left2 td:nth-child(2){text-align:left}
span.corr{display:block;padding:1px 4px}
.plots{display:grid;grid-template-columns:repeat(auto-fill,minmax(600px,1fr));gap:14px;margin-top:10px}
figure.plot{margin:0;background:#fff;border:1px solid #ddd;padding:6px}
figure.plot svg{width:100%;height:auto;display:block}
figcaption{font-size:.85em;color:#444;margin-top:4px}
.cols{display:flex;flex-wrap:wrap;gap:24px}.note{font-size:.85em;color:#555}.source{color:#555;font-family:monospace}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}
ul.warnings{background:#fff4e5;border:1px solid #f0b429;padding:6px 6px 6px 28px}
pre{font-size:.8em;background:#fff;border:1px solid #ddd;padding:8px;overflow:auto;max-height:400px}
nav a{margin-right:12px}
)";

}  // namespace

std::string BuildReport(const ReportInputs& in, const ReportOptions& options) {
  const PlantParameters& p = in.model.parameters;
  const std::size_t columns = in.gains ? in.gains->columns.size() : 0;
  // Work items for the progress display: records, then per column trace + step + sweep,
  // then the drawing.
  Progress progress("report", static_cast<std::int64_t>(in.records.size() + 3 * columns + 1), options.progress);
  std::int64_t done = 0;

  std::vector<RecordComparison> comparisons;
  for (const Record& record : in.records) {
    comparisons.push_back(CompareRecord(p, record));
    progress.Update(++done, "record " + std::filesystem::path(record.file).filename().string());
  }

  std::vector<ColumnRuns> runs(columns);
  if (in.gains) {
    const Signal step = ParseSignal(options.step, "report step");
    const Signal sweep = ParseSignal(options.sweep, "report sweep");
    if (step.kind != SignalKind::kStep) throw InputError("report step '" + options.step + "': expected a step");
    if (sweep.kind != SignalKind::kSweep) throw InputError("report sweep '" + options.sweep + "': expected a sweep");
    std::vector<Scenario> sweep_runs;
    for (std::size_t i = 0; i < columns; ++i) {
      const GainColumn& column = in.gains->columns[i];
      ColumnRuns& r = runs[i];
      r.nominal = ScenarioForColumn(p, *in.gains, column);
      r.nominal.measurement = in.measurement;
      if (column.reference.kind == SignalKind::kCsv || column.reference.kind == SignalKind::kSweep)
        throw InputError(in.gains_path + ": column '" + column.name + "': the report draws sine, step, "
                         "multisine and chirp references, not " + column.reference.ToString());
      r.result = SimulateScenario(r.nominal, &r.trace);
      progress.Update(++done, "column " + column.name);
      r.step = r.nominal;
      r.step.reference = step;
      r.step.duration = DefaultDuration(step);
      r.step_result = SimulateScenario(r.step, &r.step_trace);
      progress.Update(++done, "column " + column.name + " step");
      for (const Signal& sine : ExpandSweep(sweep)) {
        Scenario s = r.nominal;
        s.reference = sine;
        s.duration = DefaultDuration(sine);
        sweep_runs.push_back(s);
        r.frequencies.push_back(sine.frequency);
      }
    }
    const std::vector<ScenarioResult> results = RunBatch(sweep_runs, {options.threads});
    std::size_t k = 0;
    for (ColumnRuns& r : runs) {
      for (std::size_t j = 0; j < r.frequencies.size(); ++j, ++k) {
        r.sweep_diverged += results[k].diverged ? 1 : 0;
        r.gains.push_back(results[k].diverged ? kNotMeasured : results[k].metrics.fundamental_gain);
      }
      r.bandwidth = BandwidthFromSweep(r.frequencies, r.gains);
      progress.Update(++done, "sweeps");
    }
  }

  Page page;
  auto& h = page.html;
  ModelSection(page, in, options);
  RecordsSection(page, in.records, comparisons, options);
  if (in.gains) {
    GainTableSection(page, *in.gains, in.gains_path, runs);
    if (in.verification) VerifySection(page, in.spec_path, *in.verification);
    for (std::size_t i = 0; i < columns; ++i) ColumnSection(page, in.gains->columns[i], runs[i], *in.gains, options);
  }

  const std::vector<std::string> svgs = RenderSvg(page.plots());
  progress.Update(++done, "plots drawn");
  progress.Finish();

  std::string body = h.str();
  for (std::size_t i = 0; i < svgs.size(); ++i) {
    const std::string marker = Page::Placeholder(i);
    const std::size_t at = body.find(marker);
    if (at != std::string::npos) body.replace(at, marker.size(), svgs[i]);
  }

  std::ostringstream out;
  out << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
      << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      << "<title>piezotune report — " << HtmlEscape(std::filesystem::path(in.model_path).filename().string())
      << (in.gains ? " + " + HtmlEscape(std::filesystem::path(in.gains_path).filename().string()) : "")
      << "</title>\n<style>" << kStyle << "</style></head>\n"
      << "<body data-plots=\"" << svgs.size() << "\">\n"
      << "<h1>piezotune report</h1>\n<p class=\"note\">piezotune " << ToolkitVersion()
      << ". Model <code>" << HtmlEscape(in.model_path) << "</code>";
  if (in.gains) out << ", gain table <code>" << HtmlEscape(in.gains_path) << "</code>";
  if (!in.spec_path.empty()) out << ", spec <code>" << HtmlEscape(in.spec_path) << "</code>";
  if (!in.records.empty()) out << ", " << in.records.size() << " record" << (in.records.size() == 1 ? "" : "s");
  out << ". SI units inside; plots in µm, V, ms or s as labelled. Plots drawn by gnuplot (SVG); "
         "this file needs no network.</p>\n<nav><a href=\"#model\">Model</a>";
  if (!in.records.empty()) out << "<a href=\"#records\">Records</a>";
  if (in.gains) {
    out << "<a href=\"#gains\">Gain table</a>";
    if (in.verification) out << "<a href=\"#verify\">Verification</a>";
    for (const auto& c : in.gains->columns)
      out << "<a href=\"#column-" << HtmlEscape(c.name) << "\">" << HtmlEscape(c.name) << "</a>";
  }
  out << "</nav>\n" << body << "</body></html>\n";
  return out.str();
}

}  // namespace piezotune::report
