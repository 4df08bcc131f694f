#include "piezotune/report/report.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include "piezotune/error.hpp"
#include "piezotune/internal/report/page.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/report/html.hpp"
#include "piezotune/report/plot.hpp"
#include "piezotune/sim/batch.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::report {

namespace {

using namespace detail;

// ---------------------------------------------------------------- model section

// The model's source, and what identify could not vouch for, before any number.
void ModelHeading(std::ostringstream& h, const ReportInputs& in) {
  h << "<section id=\"model\"><h2>Model</h2>\n<p class=\"source\">" << HtmlEscape(in.model_path);
  if (!in.model.description.empty()) h << " — " << HtmlEscape(in.model.description);
  h << "</p>\n";
  if (!in.model.warnings.empty() || !in.notes.empty()) {
    h << "<ul class=\"warnings\">\n";
    for (const std::string& w : in.model.warnings)
      h << "<li>Warning: " << HtmlEscape(w) << "</li>\n";
    for (const std::string& n : in.notes) h << "<li>Note: " << HtmlEscape(n) << "</li>\n";
    h << "</ul>\n";
  }
}

// One parameter's row: value, standard error from the covariance diagonal, relative error.
std::vector<std::string> ParameterRow(const ParameterCovariance& cov, const std::string& name,
                                      const std::string& unit, const std::string& meaning,
                                      double value) {
  int i = -1;
  for (std::size_t j = 0; j < cov.names.size() && i < 0; ++j)
    if (cov.names[j] == name) i = static_cast<int>(j);
  double se = kNotMeasured;
  if (i >= 0 && static_cast<std::size_t>(i) < cov.matrix.size())
    se = std::sqrt(std::max(0.0, cov.matrix[i][i]));
  const double relative =
      std::isfinite(se) && value != 0.0 ? 100.0 * se / std::abs(value) : kNotMeasured;
  return {"<b>" + HtmlEscape(name) + "</b> " + HtmlEscape(meaning), FormatValue(value, 5),
          FormatValue(se, 3), FormatValue(relative, 3), HtmlEscape(unit)};
}

// The parameters with their standard errors, and the quantities derived from them.
void ParameterTables(std::ostringstream& h, const ReportInputs& in) {
  const PlantParameters& p = in.model.parameters;
  const ParameterCovariance& cov = in.model.covariance;
  std::vector<std::vector<std::string>> rows;
  for (const auto& info : kParameters)
    rows.push_back(
        ParameterRow(cov, info.name, info.unit, info.meaning, ParameterValue(p, info.name)));
  rows.push_back({"<b>U</b> amplifier range", HtmlEscape(p.U.text()), FormatValue(kNotMeasured, 3),
                  FormatValue(kNotMeasured, 3), "V"});
  for (std::size_t i = 0; i < p.creep.size(); ++i) {
    rows.push_back(ParameterRow(cov, "tau" + std::to_string(i + 1), "s", "creep time constant",
                                p.creep[i].tau));
    rows.push_back(
        ParameterRow(cov, "k" + std::to_string(i + 1), "m/V", "creep gain", p.creep[i].k));
  }
  h << "<div class=\"cols\"><div><h3>Parameters</h3>\n"
    << HtmlTable({"parameter", "value", "std. error", "rel. [%]", "unit"}, rows, "numbers")
    << "<p class=\"note\">Standard errors: square roots of the covariance diagonal in "
    << HtmlEscape(in.model_path) << (cov.empty() ? " (none given: “—”)" : "") << ".</p>\n";

  const double fn = p.natural_frequency() / (2.0 * kPi);
  h << "<h3>Derived</h3>\n"
    << HtmlTable(
           {"quantity", "value"},
           {{"resonance 1/(2π√a)", FormatScaled(fn, 1.0, "Hz")},
            {"damping ratio b/(2√a)", FormatValue(p.damping_ratio(), 3)},
            {"hysteresis saturation A/(B+C)",
             FormatScaled(p.hysteresis_saturation(), kMicrometre, "µm")},
            p.U.symmetric()
                ? std::vector<std::string>{"static range dp·U",
                                           FormatScaled(p.dp * p.U.max, kMicrometre, "µm")}
                : std::vector<std::string>{"static span dp·(U<sub>max</sub> − U<sub>min</sub>)",
                                           FormatScaled(p.dp * (p.U.max - p.U.min), kMicrometre,
                                                        "µm")},
            {"Bouc-Wen bounded (B &gt; |C|)", p.B > std::abs(p.C) ? "yes" : "<b>no</b>"}},
           "numbers")
    << "</div>\n";
}

// One cell of the correlation matrix, shaded by |r|: red positive, blue negative;
// |r| > 0.9 in bold off the diagonal.
std::string CorrelationCell(double r, bool diagonal) {
  const double strength = std::isfinite(r) ? std::min(1.0, std::abs(r)) : 0.0;
  const int fade = static_cast<int>(std::lround(255.0 - 150.0 * strength));
  char style[96];
  std::snprintf(style, sizeof style, "background:rgb(%d,%d,%d)", r >= 0 ? 255 : fade, fade,
                r >= 0 ? fade : 255);
  std::string text = FormatValue(r, 2);
  if (!diagonal && std::abs(r) > 0.9) text = "<b>" + text + "</b>";
  return "<span class=\"corr\" style=\"" + std::string(style) + "\">" + text + "</span>";
}

// The correlation matrix of the covariance, and identify's fit report.
void CorrelationColumn(std::ostringstream& h, const ReportInputs& in) {
  const ParameterCovariance& cov = in.model.covariance;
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
        row.push_back(CorrelationCell(d > 0.0 ? cov.matrix[i][j] / d : kNotMeasured, i == j));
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
}

// The model's quasi-static loop (the measured ones are under Records).
void ModelLoopFigure(Page& page, const PlantParameters& p, const ReportOptions& options) {
  const Scenario loop = OpenLoopScenario(
      p,
      ParseSignal("sine:amplitude=" + FormatNumber(0.5 * (p.U.max - p.U.min)) +
                      ",frequency=" + FormatNumber(kLoopFrequency) +
                      (p.U.symmetric() ? "" : ",offset=" + FormatNumber(0.5 * (p.U.max + p.U.min))),
                  "loop input"),
      kLoopSampleTime, 2.0 / kLoopFrequency);
  Trace trace;
  SimulateScenario(loop, &trace);
  const std::size_t half = trace.t.size() / 2;
  const std::vector<double> u(trace.u_applied.begin() + static_cast<long>(half),
                              trace.u_applied.end());
  const std::vector<double> x(trace.x.begin() + static_cast<long>(half), trace.x.end());
  Plot plot;
  plot.title = "Hysteresis loop: deflection against voltage";
  plot.x_label = "u [V]";
  plot.y_label = "y [µm]";
  plot.key = "top left";
  plot.series.push_back(
      MakeSeries(p.U.symmetric() ? "model, ±U sine at 1 Hz" : "model, full-range sine at 1 Hz", u,
                 Scaled(x, kMicrometre), options.max_points, kGrey));
  page.html << "<div class=\"plots\">\n";
  page.Figure(plot,
              "The model's loop under a quasi-static sine of amplitude U (second period); "
              "each record's measured loop is under Records.");
  page.html << "</div></section>\n";
}

void ModelSection(Page& page, const ReportInputs& in, const ReportOptions& options) {
  ModelHeading(page.html, in);
  ParameterTables(page.html, in);
  CorrelationColumn(page.html, in);
  ModelLoopFigure(page, in.model.parameters, options);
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
  const Scenario s =
      OpenLoopScenario(p, input, record.sample_time, static_cast<double>(n) * record.sample_time);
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

// One record's figures: output measured and simulated, the residual, and the loop.
void RecordFigures(Page& page, const Record& rec, const RecordComparison& c,
                   const ReportOptions& options) {
  const std::string name = std::filesystem::path(rec.file).filename().string();
  const TimeAxis axis = TimeAxisFor(rec.t.back() - rec.t.front());
  const std::vector<double> t = Scaled(rec.t, axis.scale);
  Plot out;
  out.title = name + ": output, measured and simulated";
  out.x_label = axis.label;
  out.y_label = "y [µm]";
  out.series.push_back(
      MakeSeries("measured y", t, Scaled(rec.y, kMicrometre), options.max_points, kBlue));
  out.series.push_back(
      MakeSeries("simulated ŷ", t, Scaled(c.y_hat, kMicrometre), options.max_points, kOrange));
  out.series.back().dashed = true;
  page.Figure(out, HtmlEscape(name) + ": fit " + FormatValue(c.fit_percent, 4) + " %, offset " +
                       FormatScaled(c.offset, kNanometre, "nm") + ".");
  Plot residual;
  residual.title = name + ": residual y − ŷ";
  residual.x_label = axis.label;
  residual.y_label = "y − ŷ [µm]";
  residual.series.push_back(
      MakeSeries("residual", t, Difference(rec.y, c.y_hat, kMicrometre), options.max_points, kRed));
  residual.horizontal.push_back({0.0, "zero", kGrey, false});
  page.Figure(residual, HtmlEscape(name) + ": RMSE " + FormatScaled(c.rmse, kNanometre, "nm") +
                            ", max " + FormatScaled(c.max_error, kNanometre, "nm") + ".");
  Plot loop;
  loop.title = name + ": loop y against u";
  loop.x_label = "u [V]";
  loop.y_label = "y [µm]";
  loop.key = "top left";
  Series measured =
      MakeSeries("measured", rec.u, Scaled(rec.y, kMicrometre), options.max_points, kBlue);
  measured.points = true;
  measured.line_width = 0.6;  // marker size 0.3
  loop.series.push_back(std::move(measured));
  // A line through the model's points reads well while every sample is drawn; once a
  // long record is downsampled, lines would join distant samples, so points again.
  Series modelled =
      MakeSeries("modelled", rec.u, Scaled(c.y_hat, kMicrometre), options.max_points, kOrange);
  if (rec.size() > options.max_points) {
    modelled.points = true;
    modelled.line_width = 0.4;  // marker size 0.2, on top of the measured points
  }
  loop.series.push_back(std::move(modelled));
  page.Figure(loop,
              HtmlEscape(name) + ": measured points and the model's output for the same input.");
}

void RecordsSection(Page& page, const std::vector<Record>& records,
                    const std::vector<RecordComparison>& comparisons,
                    const ReportOptions& options) {
  if (records.empty()) return;
  auto& h = page.html;
  h << "<section id=\"records\"><h2>Records: measured against simulated</h2>\n"
    << "<p class=\"note\">Simulated: the model's free run on the record's input from rest, plus "
       "the "
       "constant output offset that fits the record best (stated per record). Fit % = "
       "100·(1 − ‖y − ŷ‖/‖y − mean y‖).</p>\n";
  std::vector<std::vector<std::string>> rows;
  for (std::size_t r = 0; r < records.size(); ++r) {
    const Record& rec = records[r];
    const RecordComparison& c = comparisons[r];
    rows.push_back({HtmlEscape(rec.file), std::to_string(rec.size()),
                    FormatScaled(rec.sample_time, kMillisecond, "ms"),
                    c.diverged ? "<b>diverged</b>" : FormatValue(c.fit_percent, 4),
                    FormatScaled(c.rmse, kNanometre, "nm"),
                    FormatScaled(c.max_error, kNanometre, "nm"),
                    FormatScaled(c.offset, kNanometre, "nm")});
  }
  h << HtmlTable({"record", "samples", "Ts", "fit [%]", "RMSE", "max |error|", "offset"}, rows,
                 "numbers");
  h << "<div class=\"plots\">\n";
  for (std::size_t r = 0; r < records.size(); ++r)
    RecordFigures(page, records[r], comparisons[r], options);
  h << "</div></section>\n";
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
.plots.wide{grid-template-columns:1fr}
figure.plot{margin:0;background:#fff;border:1px solid #ddd;padding:6px}
figure.plot svg{width:100%;height:auto;display:block}
figcaption{font-size:.85em;color:#444;margin-top:4px}
.cols{display:flex;flex-wrap:wrap;gap:24px}.note{font-size:.85em;color:#555}.source{color:#555;font-family:monospace}
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}
ul.warnings{background:#fff4e5;border:1px solid #f0b429;padding:6px 6px 6px 28px}
pre{font-size:.8em;background:#fff;border:1px solid #ddd;padding:8px;overflow:auto;max-height:400px}
nav a{margin-right:12px}
)";

// The nominal run and the step run of every column, and the sweep's scenarios (each
// column's frequencies in `runs`, the scenarios in column order).
std::vector<Scenario> SimulateColumns(const ReportInputs& in, const ReportOptions& options,
                                      Progress& progress, std::vector<ColumnRuns>& runs) {
  const Signal step = ParseSignal(options.step, "report step");
  const Signal sweep = ParseSignal(options.sweep, "report sweep");
  if (step.kind != SignalKind::kStep)
    throw InputError("report step '" + options.step + "': expected a step");
  if (sweep.kind != SignalKind::kSweep)
    throw InputError("report sweep '" + options.sweep + "': expected a sweep");
  std::vector<Scenario> sweep_runs;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const GainColumn& column = in.gains->columns[i];
    ColumnRuns& r = runs[i];
    r.nominal = ScenarioForColumn(in.model.parameters, *in.gains, column);
    r.nominal.measurement = in.measurement;
    if (column.reference.kind == SignalKind::kCsv || column.reference.kind == SignalKind::kSweep)
      throw InputError(in.gains_path + ": column '" + column.name +
                       "': the report draws sine, step, "
                       "multisine and chirp references, not " +
                       column.reference.ToString());
    r.result = SimulateScenario(r.nominal, &r.trace);
    progress.Increment("column " + column.name);
    // A step column's step is its own reference (as tune and verify measure it).
    r.step = r.nominal;
    r.step.reference = column.reference.kind == SignalKind::kStep ? column.reference : step;
    r.step.duration = DefaultDuration(r.step.reference);
    r.step_result = SimulateScenario(r.step, &r.step_trace);
    progress.Increment("column " + column.name + " step");
    for (const Signal& sine : ExpandSweep(sweep)) {
      Scenario s = r.nominal;
      s.reference = sine;
      s.duration = DefaultDuration(sine);
      sweep_runs.push_back(s);
      r.frequencies.push_back(sine.frequency);
    }
  }
  return sweep_runs;
}

// The sweeps in one batch: each column's gains and bandwidth.
void RunSweeps(const std::vector<Scenario>& sweep_runs, const ReportOptions& options,
               Progress& progress, std::vector<ColumnRuns>& runs) {
  const std::vector<ScenarioResult> results = RunBatch(sweep_runs, {options.threads});
  std::size_t k = 0;
  for (ColumnRuns& r : runs) {
    for (std::size_t j = 0; j < r.frequencies.size(); ++j, ++k) {
      r.sweep_diverged += results[k].diverged ? 1 : 0;
      r.gains.push_back(results[k].diverged ? kNotMeasured : results[k].metrics.fundamental_gain);
    }
    r.bandwidth = BandwidthFromSweep(r.frequencies, r.gains);
    progress.Increment("sweeps");
  }
}

// The page's body with each plot's placeholder replaced by its SVG.
std::string WithPlots(std::string body, const std::vector<std::string>& svgs) {
  for (std::size_t i = 0; i < svgs.size(); ++i) {
    const std::string marker = Page::Placeholder(i);
    const std::size_t at = body.find(marker);
    if (at != std::string::npos) body.replace(at, marker.size(), svgs[i]);
  }
  return body;
}

// The whole document: head, the line naming the inputs, navigation, then `body`.
std::string Document(const ReportInputs& in, std::size_t num_plots, const std::string& body) {
  std::ostringstream out;
  out << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
      << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      << "<title>piezotune report — "
      << HtmlEscape(std::filesystem::path(in.model_path).filename().string())
      << (in.gains ? " + " + HtmlEscape(std::filesystem::path(in.gains_path).filename().string())
                   : "")
      << "</title>\n<style>" << kStyle << "</style></head>\n"
      << "<body data-plots=\"" << num_plots << "\">\n"
      << "<h1>piezotune report</h1>\n<p class=\"note\">piezotune " << ToolkitVersion()
      << ". Model <code>" << HtmlEscape(in.model_path) << "</code>";
  if (in.gains) out << ", gain table <code>" << HtmlEscape(in.gains_path) << "</code>";
  if (!in.spec_path.empty()) out << ", spec <code>" << HtmlEscape(in.spec_path) << "</code>";
  if (!in.records.empty())
    out << ", " << in.records.size() << " record" << (in.records.size() == 1 ? "" : "s");
  out << ". SI units inside; plots in µm, V, ms or s as labelled. Plots drawn by gnuplot (SVG); "
         "this file needs no network.</p>\n<nav><a href=\"#model\">Model</a>";
  if (!in.records.empty()) out << "<a href=\"#records\">Records</a>";
  if (body.find("<section id=\"frf\">") != std::string::npos)
    out << "<a href=\"#frf\">Frequency response</a>";
  if (in.gains) {
    out << "<a href=\"#gains\">Gain table</a>";
    if (in.verification) out << "<a href=\"#verify\">Verification</a>";
    if (in.verification && !in.verification->margins.empty())
      out << "<a href=\"#margins\">Margins</a>";
    if (in.verification && !in.verification->sensitivity.empty())
      out << "<a href=\"#sensitivity\">Sensitivity</a>";
    for (const auto& c : in.gains->columns)
      out << "<a href=\"#column-" << HtmlEscape(c.name) << "\">" << HtmlEscape(c.name) << "</a>";
  }
  out << "</nav>\n" << body << "</body></html>\n";
  return out.str();
}

}  // namespace

std::string BuildReport(const ReportInputs& in, const ReportOptions& options) {
  const std::size_t columns = in.gains ? in.gains->columns.size() : 0;
  // Work items for the progress display: records, then per column trace + step + sweep,
  // then the drawing.
  Progress progress("report", static_cast<std::int64_t>(in.records.size() + 3 * columns + 1),
                    options.progress);
  std::vector<RecordComparison> comparisons;
  for (const Record& record : in.records) {
    comparisons.push_back(CompareRecord(in.model.parameters, record));
    progress.Increment("record " + std::filesystem::path(record.file).filename().string());
  }
  std::vector<ColumnRuns> runs(columns);
  if (in.gains) RunSweeps(SimulateColumns(in, options, progress, runs), options, progress, runs);

  Page page;
  ModelSection(page, in, options);
  RecordsSection(page, in.records, comparisons, options);
  FrfSection(page, in);
  if (in.gains) {
    GainTableSection(page, *in.gains, in.gains_path, runs);
    if (in.verification) {
      VerifySection(page, in.spec_path, *in.verification);
      MarginsSection(page, *in.verification);
      SensitivitySection(page, *in.verification);
    }
    for (std::size_t i = 0; i < columns; ++i)
      ColumnSection(page, in.gains->columns[i], runs[i], *in.gains, options);
  }
  const std::vector<std::string> svgs = RenderSvg(page.plots());
  progress.Increment("plots drawn");
  progress.Finish();
  return Document(in, svgs.size(), WithPlots(page.html.str(), svgs));
}

}  // namespace piezotune::report
