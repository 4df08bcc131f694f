// The gain-table sections of the report: the table, the verification against a spec and
// one section per column (closed-loop run, observer, voltage, step, sweep).
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "piezotune/error.hpp"
#include "piezotune/internal/report/page.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/tuning/tune_summary.hpp"

namespace piezotune::report::detail {

// ---------------------------------------------------------------- gain-table sections

void GainTableSection(Page& page, const GainTable& table, const std::string& path,
                      const std::vector<ColumnRuns>& runs) {
  auto& h = page.html;
  const Variant& v = table.variant;
  h << "<section id=\"gains\"><h2>Gain table</h2>\n<p class=\"source\">" << HtmlEscape(path)
    << (table.complete ? "" : " — <b>incomplete (interrupted tune)</b>") << "</p>\n"
    << "<p>Ts = " << FormatScaled(table.sample_time, kMillisecond, "ms") << ", U = "
    << (table.saturation.symmetric() ? FormatScaled(table.saturation.max, 1.0, "V")
                                     : "[" + FormatValue(table.saturation.min, 4) + ", " +
                                           FormatValue(table.saturation.max, 4) + "] V")
    << "; control law <b>" << ToString(v.control_law) << "</b>, nominal term <b>"
    << ToString(v.nominal_term) << "</b>, hysteresis feed-forward <b>"
    << (v.hysteresis_feedforward ? "on" : "off") << "</b>, observer <b>"
    << ToString(v.observer_model) << "</b>, " << ToString(v.discretization) << " with "
    << v.substeps << " sub-step" << (v.substeps == 1 ? "" : "s")
    << " per Ts; delay compensation <b>" << ToString(v.delay_compensation) << "</b>"
    << (v.delay_compensation == DelayCompensation::kAligned
            ? " (d<sub>c</sub> = " + FormatValue(v.compensated_delay) + " samples)"
            : "")
    << ".</p>\n";
  for (const GainColumn& c : table.columns) {
    if (!c.variant) continue;
    const Variant& own = *c.variant;
    h << "<p>Column <b>" << HtmlEscape(c.name) << "</b> runs its own variant: control law "
      << ToString(own.control_law) << ", nominal term " << ToString(own.nominal_term)
      << ", hysteresis feed-forward " << (own.hysteresis_feedforward ? "on" : "off")
      << ", observer " << ToString(own.observer_model) << ", " << ToString(own.discretization)
      << " with " << own.substeps << " sub-step" << (own.substeps == 1 ? "" : "s")
      << ", delay compensation " << ToString(own.delay_compensation)
      << " (d<sub>c</sub> = " << FormatValue(own.compensated_delay) << ").</p>\n";
  }
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& c = table.columns[i];
    const ScenarioMetrics& m = runs[i].result.metrics;
    rows.push_back(
        {"<b>" + HtmlEscape(c.name) + "</b>", HtmlEscape(c.reference.ToString()),
         FormatValue(c.gains.beta), FormatValue(c.gains.alpha), FormatValue(c.gains.lambda1),
         FormatValue(c.gains.lambda2), FormatValue(c.gains.gamma),
         std::isfinite(c.gains.theta_max) ? FormatScaled(c.gains.theta_max, kMicrometre, "µm")
                                          : "none",
         runs[i].result.diverged ? "<b>diverged</b>" : FormatValue(m.max_error_percent, 3),
         FormatValue(m.max_abs_u_cmd, 3),
         FormatValue(m.observer_convergence_time * kMillisecond, 3),
         FormatValue(runs[i].step_result.metrics.settling_time * kMillisecond, 3),
         std::isinf(runs[i].bandwidth) && runs[i].bandwidth > 0 && !runs[i].frequencies.empty()
             ? "&gt; " + FormatValue(runs[i].frequencies.back(), 4)
             : FormatValue(runs[i].bandwidth, 3)});
  }
  h << HtmlTable({"column", "reference", "β [m<sup>½</sup>/s]", "α [m/s²]", "λ<sub>1</sub> [1/s]",
                  "λ<sub>2</sub> [1/s]", "γ [1/s]", "θ<sub>max</sub>", "max error [%]",
                  "max |u<sub>cmd</sub>| [V]", "observer conv. [ms]", "step settling [ms]",
                  "bandwidth [Hz]"},
                 rows, "numbers left2")
    << "<p class=\"note\">Right of the gains: what this report's nominal simulation of each column "
       "achieves on the model (steady-state max |x − xd| in % of the amplitude, the 2% settling "
       "time of the step response, the −3 dB bandwidth of the harmonic sweep).</p>\n</section>\n";
}

namespace {

// What the figures of one column's section draw from.
struct ColumnFigures {
  Page& page;
  const GainColumn& column;
  const ColumnRuns& runs;
  std::size_t max_points;
};

// The heading and the one-row table of the column's metrics.
void ColumnSummary(std::ostringstream& h, const GainColumn& column, const ColumnRuns& runs) {
  const ScenarioMetrics& m = runs.result.metrics;
  h << "<section class=\"column\" id=\"column-" << HtmlEscape(column.name) << "\"><h2>Column "
    << HtmlEscape(column.name) << " — " << HtmlEscape(column.reference.ToString()) << "</h2>\n";
  if (runs.result.diverged)
    h << "<p class=\"fail\">The closed loop diverged after " << runs.result.samples
      << " samples.</p>\n";
  h << HtmlTable(
      {"max error", "RMS error", "max |u<sub>cmd</sub>|", "saturated", "observer conv.",
       "step rise 10–90%", "step settling 2%", "overshoot", "bandwidth −3 dB"},
      {{FormatScaled(m.max_error, kMicrometre, "µm") + " (" + FormatValue(m.max_error_percent, 3) +
            " %)",
        FormatScaled(m.rms_error, kMicrometre, "µm"), FormatScaled(m.max_abs_u_cmd, 1.0, "V"),
        FormatValue(100.0 * m.saturated_fraction, 3) + " %",
        FormatScaled(m.observer_convergence_time, kMillisecond, "ms"),
        FormatScaled(runs.step_result.metrics.rise_time, kMillisecond, "ms"),
        FormatScaled(runs.step_result.metrics.settling_time, kMillisecond, "ms"),
        FormatValue(runs.step_result.metrics.overshoot_percent, 3) + " %",
        BandwidthText(runs.bandwidth, runs.frequencies)}},
      "numbers");
}

// Reference and deflection, and the tracking error, over the whole run.
void TrackingFigures(const ColumnFigures& f, const TimeAxis& axis, const std::vector<double>& t) {
  const ScenarioMetrics& m = f.runs.result.metrics;
  const Trace& tr = f.runs.trace;
  const std::size_t n = f.max_points;
  const std::string& name = f.column.name;
  Plot tracking;
  tracking.title = name + ": tracking";
  tracking.x_label = axis.label;
  tracking.y_label = "deflection [µm]";
  tracking.series.push_back(MakeSeries("reference xd", t, Scaled(tr.xd, kMicrometre), n, kGrey));
  tracking.series.back().dashed = true;
  tracking.series.push_back(MakeSeries("deflection x", t, Scaled(tr.x, kMicrometre), n, kBlue));
  f.page.Figure(tracking, "Reference and true deflection over the whole run.");

  Plot error;
  error.title = name + ": tracking error x − xd";
  error.x_label = axis.label;
  error.y_label = "x − xd [µm]";
  error.series.push_back(MakeSeries("error", t, Difference(tr.x, tr.xd, kMicrometre), n, kRed));
  if (f.column.reference.periodic()) {
    const double start =
        std::max(0.0, tr.t.back() + f.runs.nominal.sample_time - 2.0 * f.column.reference.period());
    error.vertical.push_back({start * axis.scale, "steady-state window", kGrey, true});
  }
  if (std::isfinite(m.max_error)) {
    error.horizontal.push_back(
        {m.max_error * kMicrometre, "±max steady-state error", kPurple, true});
    error.horizontal.push_back({-m.max_error * kMicrometre, "", kPurple, true});
  }
  f.page.Figure(
      error,
      "Steady-state max |x − xd| = " + FormatScaled(m.max_error, kMicrometre, "µm") + " (" +
          FormatValue(m.max_error_percent, 3) + " % of the " +
          (f.column.reference.periodic() ? "amplitude), over the last two periods."
                                         : "reference scale), over the last 20% of the run."));
}

// Commanded and applied voltage against the amplifier's range.
void VoltageFigure(const ColumnFigures& f, const TimeAxis& axis, const std::vector<double>& t,
                   const VoltageRange& u_limit) {
  const ScenarioMetrics& m = f.runs.result.metrics;
  const Trace& tr = f.runs.trace;
  Plot voltage;
  voltage.title = f.column.name + ": control voltage";
  voltage.x_label = axis.label;
  voltage.y_label = "u [V]";
  voltage.series.push_back(MakeSeries("commanded u_cmd", t, tr.u_cmd, f.max_points, kOrange));
  voltage.series.push_back(MakeSeries("applied sat(u)", t, tr.u_applied, f.max_points, kBlue));
  const bool symmetric = u_limit.symmetric();
  voltage.horizontal.push_back({u_limit.max, symmetric ? "+U" : "U max", kRed, true});
  voltage.horizontal.push_back({u_limit.min, symmetric ? "−U" : "U min", kRed, true});
  std::string clipped;
  // The view: the range widened by kVoltageView about its middle (+-kVoltageView*U when symmetric).
  const double middle = 0.5 * (u_limit.max + u_limit.min), half = 0.5 * (u_limit.max - u_limit.min);
  const double view_lo = middle - kVoltageView * half, view_hi = middle + kVoltageView * half;
  if (m.max_u_cmd > view_hi || m.min_u_cmd < view_lo) {
    voltage.y_range = std::pair(view_lo, view_hi);
    clipped = " The view is clipped to [" + FormatValue(view_lo, 3) + ", " +
              FormatValue(view_hi, 3) + "] V; u_cmd spans [" + FormatValue(m.min_u_cmd, 3) + ", " +
              FormatValue(m.max_u_cmd, 3) + "] V.";
  }
  f.page.Figure(voltage, std::string("Commanded and applied voltage with the amplifier limits ") +
                             (symmetric ? "±U" : u_limit.text() + " V") + "; saturated " +
                             FormatValue(100.0 * m.saturated_fraction, 3) + " % of the samples." +
                             clipped);
}

// The internal model of the period: its first harmonic's coefficients converging.
void HarmonicFigure(const ColumnFigures& f, const TimeAxis& axis, const std::vector<double>& t) {
  const Trace& tr = f.runs.trace;
  const std::size_t n = f.max_points;
  Plot harmonic;
  harmonic.title = f.column.name + ": internal model of the period, first harmonic";
  harmonic.x_label = axis.label;
  harmonic.y_label = "coefficient [nm]";
  std::vector<double> amplitude(tr.harmonic_p.size());
  for (std::size_t k = 0; k < amplitude.size(); ++k)
    amplitude[k] = std::hypot(tr.harmonic_p[k], tr.harmonic_q[k]);
  harmonic.series.push_back(MakeSeries("p₁ (cos)", t, Scaled(tr.harmonic_p, kNanometre), n, kBlue));
  harmonic.series.push_back(
      MakeSeries("q₁ (sin)", t, Scaled(tr.harmonic_q, kNanometre), n, kOrange));
  harmonic.series.push_back(MakeSeries("amplitude", t, Scaled(amplitude, kNanometre), n, kGrey));
  harmonic.series.back().dashed = true;
  f.page.Figure(
      harmonic,
      "The coefficients of the adaptive harmonic term at the reference's frequency "
      "(docs/design.md section 5b; harmonics " +
          std::to_string(f.runs.nominal.variant.harmonics) + ", gain " +
          FormatValue(f.column.gains.harmonic_gain, 3) +
          " 1/s): what the feed-forward "
          "gets wrong at that frequency, learnt from z. Adapted, they hold a level with a ripple "
          "within each period: the gain also lets them follow the error inside the period.");
}

// The observer's position and velocity estimates over the first part of the run.
void ObserverFigures(const ColumnFigures& f) {
  const ScenarioMetrics& m = f.runs.result.metrics;
  const Trace& tr = f.runs.trace;
  const std::size_t n = f.max_points;
  const std::string& name = f.column.name;
  double window = kObserverWindow;
  if (std::isfinite(m.observer_convergence_time))
    window = std::max(window, 2.0 * m.observer_convergence_time);
  window = std::min(window, tr.t.back());
  const std::size_t count =
      static_cast<std::size_t>(std::upper_bound(tr.t.begin(), tr.t.end(), window) - tr.t.begin());
  const TimeAxis obs_axis = TimeAxisFor(window);
  const std::vector<double> t_obs = Scaled(tr.t, obs_axis.scale, count);
  Plot position;
  position.title = name + ": observer position estimate";
  position.x_label = obs_axis.label;
  position.y_label = "deflection [µm]";
  position.series.push_back(
      MakeSeries("true x", t_obs, Scaled(tr.x, kMicrometre, count), n, kBlue));
  position.series.push_back(
      MakeSeries("estimate x̂₁", t_obs, Scaled(tr.x1_hat, kMicrometre, count), n, kOrange));
  position.series.back().dashed = true;
  position.series.push_back(
      MakeSeries("measured y", t_obs, Scaled(tr.y, kMicrometre, count), n, kGrey));
  position.series.back().line_width = 0.8;
  Plot velocity;
  velocity.title = name + ": observer velocity estimate";
  velocity.x_label = obs_axis.label;
  velocity.y_label = "velocity [mm/s]";
  velocity.series.push_back(
      MakeSeries("sampled x'(t_k)", t_obs, Scaled(tr.x_dot, kMillimetre, count), n, kGrey));
  velocity.series.back().line_width = 0.8;
  velocity.series.push_back(MakeSeries("mean velocity (x_{k+1} − x_k)/Ts", t_obs,
                                       Scaled(tr.x_dot_mean, kMillimetre, count), n, kBlue));
  velocity.series.push_back(
      MakeSeries("estimate x̂₂", t_obs, Scaled(tr.x2_hat, kMillimetre, count), n, kOrange));
  velocity.series.back().dashed = true;
  if (std::isfinite(m.observer_convergence_time) && m.observer_convergence_time <= window) {
    position.vertical.push_back(
        {m.observer_convergence_time * obs_axis.scale, "converged", kGreen, true});
    velocity.vertical.push_back(
        {m.observer_convergence_time * obs_axis.scale, "converged", kGreen, true});
  }
  const std::string convergence =
      "Observer convergence (|x̂₁ − x| ≤ 1% of the amplitude and |x̂₂ − x̄'| ≤ 2% "
      "of the peak rate for the rest of the run, x̄' the mean velocity over the sample): " +
      FormatScaled(m.observer_convergence_time, kMillisecond, "ms") +
      ". Steady-state RMS of x̂₁ − x: " + FormatValue(m.observer_position_rms_percent, 3) +
      " % of the amplitude; of x̂₂ − x̄': " + FormatValue(m.observer_velocity_rms_percent, 3) +
      " % of the peak rate.";
  f.page.Figure(position,
                "The first " + FormatScaled(window, kMillisecond, "ms") + ". " + convergence);
  f.page.Figure(velocity, "The first " + FormatScaled(window, kMillisecond, "ms") +
                              ". x̂₂ is compared with the mean velocity over each sample: the plant "
                              "rings at its resonance "
                              "(near the Nyquist rate) on every zero-order-hold step, which the "
                              "sampled x'(t_k) shows and no "
                              "observer at this sample time can follow. The sensor's quantisation "
                              "q also puts a grain of "
                              "q/Ts on any velocity estimate (" +
                              FormatValue(f.runs.nominal.measurement.quantization /
                                              f.runs.nominal.sample_time * kMillimetre,
                                          3) +
                              " mm/s here).");
}

// The step response with its 10/90% and 2% marks; none without a step run.
void StepFigure(const ColumnFigures& f) {
  const ScenarioMetrics& sm = f.runs.step_result.metrics;
  const Trace& st = f.runs.step_trace;
  if (st.t.empty()) return;
  const std::size_t n = f.max_points;
  const double height = f.runs.step.reference.height;
  const double t0 = f.runs.step.reference.step_time;
  double step_window = kStepWindow;
  if (std::isfinite(sm.settling_time))
    step_window = std::max(step_window, t0 + 3.0 * sm.settling_time);
  step_window = std::min(step_window, st.t.back());
  const std::size_t step_count = static_cast<std::size_t>(
      std::upper_bound(st.t.begin(), st.t.end(), step_window) - st.t.begin());
  const TimeAxis step_axis = TimeAxisFor(step_window);
  const std::vector<double> ts = Scaled(st.t, step_axis.scale, step_count);
  Plot step;
  step.title = f.column.name + ": step response, " + FormatScaled(height, kMicrometre, "µm");
  step.x_label = step_axis.label;
  step.y_label = "deflection [µm]";
  step.key = "bottom right";
  step.x_range = std::pair(0.0, step_window * step_axis.scale);
  step.series.push_back(
      MakeSeries("reference xd", ts, Scaled(st.xd, kMicrometre, step_count), n, kGrey));
  step.series.back().dashed = true;
  step.series.push_back(
      MakeSeries("deflection x", ts, Scaled(st.x, kMicrometre, step_count), n, kBlue));
  step.horizontal.push_back({0.1 * height * kMicrometre, "10% / 90%", kGreen, true});
  step.horizontal.push_back({0.9 * height * kMicrometre, "", kGreen, true});
  step.horizontal.push_back({1.02 * height * kMicrometre, "±2% band", kPurple, true});
  step.horizontal.push_back({0.98 * height * kMicrometre, "", kPurple, true});
  if (std::isfinite(sm.settling_time) && t0 + sm.settling_time <= step_window)
    step.vertical.push_back({(t0 + sm.settling_time) * step_axis.scale,
                             "settled: " + FormatScaled(sm.settling_time, kMillisecond, "ms"), kRed,
                             true});
  f.page.Figure(step, "Rise 10–90% " + FormatScaled(sm.rise_time, kMillisecond, "ms") +
                          ", settling (2%) " + FormatScaled(sm.settling_time, kMillisecond, "ms") +
                          ", overshoot " + FormatValue(sm.overshoot_percent, 3) + " %" +
                          (f.runs.step_result.diverged ? " — <b>diverged</b>" : "") + ".");
}

// The harmonic sweep's closed-loop magnitude; none without a sweep.
void SweepFigure(const ColumnFigures& f) {
  const ColumnRuns& runs = f.runs;
  if (runs.frequencies.empty()) return;
  std::vector<double> db;
  for (const double g : runs.gains)
    db.push_back(g > 0.0 && std::isfinite(g) ? 20.0 * std::log10(g) : kNotMeasured);
  Plot sweep;
  sweep.title = f.column.name + ": closed-loop magnitude x/xd";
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
    sweep.vertical.push_back(
        {runs.bandwidth, "bandwidth " + FormatScaled(runs.bandwidth, 1.0, "Hz"), kGreen, true});
  f.page.Figure(
      sweep,
      "Gain of the fundamental of x over xd, least squares over whole periods, one closed-loop "
      "run per frequency. Bandwidth (first crossing of −3 dB): " +
          BandwidthText(runs.bandwidth, runs.frequencies) +
          (runs.sweep_diverged ? "; " + std::to_string(runs.sweep_diverged) + " runs diverged"
                               : "") +
          "." + floor_note);
}

}  // namespace

void ColumnSection(Page& page, const GainColumn& column, const ColumnRuns& runs,
                   const GainTable& table, const ReportOptions& options) {
  auto& h = page.html;
  ColumnSummary(h, column, runs);
  h << "<div class=\"plots\">\n";
  const Trace& tr = runs.trace;
  if (tr.t.empty()) {
    h << "</div></section>\n";
    return;
  }
  const ColumnFigures figures{page, column, runs, options.max_points};
  const TimeAxis axis = TimeAxisFor(tr.t.back());
  const std::vector<double> t = Scaled(tr.t, axis.scale);
  TrackingFigures(figures, axis, t);
  VoltageFigure(figures, axis, t, table.saturation);
  if (runs.nominal.variant.harmonics > 0 && column.reference.periodic())
    HarmonicFigure(figures, axis, t);
  ObserverFigures(figures);
  StepFigure(figures);
  SweepFigure(figures);
  h << "</div></section>\n";
}

namespace {

// One row per requirement and column: required, achieved in the worst case, margin.
std::string RequirementTable(const VerifyResult& v) {
  std::vector<std::vector<std::string>> rows;
  for (const VerifyRow& r : v.rows) {
    // Times in ms, as everywhere else on the page.
    const bool seconds = r.unit == "s";
    const double scale = seconds ? kMillisecond : 1.0;
    const std::string unit = seconds ? "ms" : r.unit;
    rows.push_back(
        {HtmlEscape(r.column), HtmlEscape(r.requirement),
         HtmlEscape(r.comparison) + " " + FormatScaled(r.required, scale, unit, kRequirementDigits),
         r.requirement == "min_bandwidth" && std::isinf(r.achieved) && r.achieved > 0
             ? "above the sweep"
             : FormatScaled(r.achieved, scale, unit),
         FormatScaled(r.margin, scale, unit),
         r.pass ? "<span class=\"pass\">pass</span>" : "<span class=\"fail\">FAIL</span>"});
  }
  return HtmlTable({"column", "requirement", "required", "achieved (worst case)", "margin", ""},
                   rows, "numbers left2");
}

// How far the search's independent starts agree (a column with too few is flagged), and
// the worst error against what limits it, and how soon it is reached.
void SearchAndTrackingNotes(std::ostringstream& h, const VerifyResult& v) {
  if (!v.searches.empty()) {
    h << "<p class=\"note\">Search (independent starts reaching the best cost within "
      << FormatValue(100.0 * kAgreementTolerance, 2) << " %):";
    for (const VerifyResult::ColumnSearch& c : v.searches)
      h << "<br>" << HtmlEscape(c.column) << ": "
        << (c.agreement.warn()
                ? "<span class=\"fail\">" + HtmlEscape(AgreementText(c.agreement)) + "</span>"
                : HtmlEscape(AgreementText(c.agreement)));
    h << "</p>\n";
  }
  std::string tracking;
  for (const auto& c : v.robustness) {
    const std::string t = TrackingText(c.worst_error_percent, c.misalignment_floor_percent,
                                       c.error_convergence_s, c.required_error_percent);
    if (!t.empty()) tracking += "<br>" + HtmlEscape(c.column) + ": " + HtmlEscape(t);
  }
  if (!tracking.empty()) h << "<p class=\"note\">Tracking:" << tracking << "</p>\n";
}

// Where the worst case is, and what no controller can do (the feasibility bound).
void RobustnessTable(std::ostringstream& h, const VerifyResult& v) {
  std::vector<std::vector<std::string>> robustness;
  for (const auto& c : v.robustness) {
    const nlohmann::json& f = c.feasibility;
    std::string infeasible;
    for (const auto& p : f.at("infeasible_plants"))
      infeasible += (infeasible.empty() ? "" : "<br>") +
                    HtmlEscape(p.at("plant").get<std::string>()) + ": " +
                    FormatValue(p.at("bound_V").get<double>(), 4) + " V";
    if (!infeasible.empty())
      infeasible = (f.value("policy", "") == "exclude" ? "excluded from the runs:<br>"
                                                       : "<b>not excluded</b>:<br>") +
                   infeasible;
    robustness.push_back({HtmlEscape(c.column), HtmlEscape(c.worst_plant),
                          f.at("nominal_bound_V").is_number()
                              ? FormatValue(f.at("nominal_bound_V").get<double>(), 4)
                              : "",
                          FormatValue(f.value("worst_bound_V", 0.0), 4) + " (" +
                              HtmlEscape(f.value("worst_bound_plant", "")) + ")",
                          infeasible.empty() ? "none" : infeasible});
  }
  if (!robustness.empty())
    h << HtmlTable(
             {"column", "worst error at", "bound nominal [V]", "bound worst [V]", "plants above U"},
             robustness, "left2")
      << "<p class=\"note\">The feasibility bound is the peak voltage the exact inverse of the "
         "plant needs to "
         "track the column's reference from rest, hysteresis included: no controller tracks it "
         "with less. "
         "A plant whose bound exceeds U cannot be tracked by any controller under the amplifier's "
         "limit.</p>\n";
}

}  // namespace

void VerifySection(Page& page, const std::string& spec_path, const VerifyResult& v) {
  auto& h = page.html;
  h << "<section id=\"verify\"><h2>Verification against " << HtmlEscape(spec_path) << ": "
    << (v.all_pass ? "<span class=\"pass\">all requirements met</span>"
                   : "<span class=\"fail\">FAILED</span>")
    << "</h2>\n";
  h << RequirementTable(v)
    << "<p class=\"note\">Worst case over the spec's robust set: " << v.plants << " plant"
    << (v.plants == 1 ? "" : "s") << " × " << v.noise_seeds << " noise seed"
    << (v.noise_seeds == 1 ? "" : "s") << ", " << v.scenarios
    << " closed-loop runs (the same assessment as <code>piezotune verify</code>).";
  for (const std::string& note : v.notes) h << " Note: " << HtmlEscape(note) << ".";
  h << "</p>\n";
  SearchAndTrackingNotes(h, v);
  RobustnessTable(h, v);
  h << "</section>\n";
}

}  // namespace piezotune::report::detail
