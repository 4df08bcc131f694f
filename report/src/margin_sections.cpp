// The report's Margins section (docs/report.md): per gain-table column, a chart with one
// panel per margin (tuning/margins.hpp, as verify computes them) and the requirement's
// line, and a table of what limits each margin and where the loop turns unstable.
#include <algorithm>
#include <cmath>

#include "piezotune/internal/report/page.hpp"

namespace piezotune::report::detail {

namespace {

// How the report draws one kind of margin: its panel's title and axis, the spec's margin
// requirement that sets its line, and the value of the spec's own setting.
struct MarginDrawing {
  std::string title, axis;
  double scale;  // margin unit -> drawn unit
  std::string unit;
  std::string requirement;  // the verify row of the spec's min_* requirement
  double sign;              // of the requirement's line (gain_low: below 0 dB)
};

MarginDrawing DrawingOf(MarginKind kind) {
  switch (kind) {
    case MarginKind::kDelay:
      return {"delay", "extra delay [samples]", 1.0, "samples", "min_delay_margin_samples", 1.0};
    case MarginKind::kGainLow:
      return {"gain low", "actuator gain [dB]", 1.0, "dB", "min_gain_margin_db", -1.0};
    case MarginKind::kGainHigh:
      return {"gain high", "actuator gain [dB]", 1.0, "dB", "min_gain_margin_db", 1.0};
    case MarginKind::kUncertainty:
      return {"uncertainty", "scale of the uncertainty [-]", 1.0, "", "min_uncertainty_scale", 1.0};
    case MarginKind::kNoise:
      break;
  }
  return {"noise", "sensor noise std [nm]", kNanometre, "nm", "min_noise_std", 1.0};
}

// The requirement's line: the spec's min_* value when it requires the margin (a verify
// row of the column), else the spec's own setting.
struct RequirementLine {
  double value = 0.0;  // in the margin's unit
  bool required = false;
};

RequirementLine LineOf(const VerifyResult& v, const ColumnMargins& m, MarginKind kind) {
  const MarginDrawing d = DrawingOf(kind);
  for (const VerifyRow& row : v.rows)
    if (row.column == m.column && row.requirement == d.requirement)
      return {d.sign * row.required, true};
  if (kind == MarginKind::kUncertainty) return {1.0, false};
  if (kind == MarginKind::kNoise) return {m.noise_std, false};
  return {0.0, false};
}

// "required ≥ +1 sample", "spec's setting x1.00"
std::string LineText(MarginKind kind, const RequirementLine& line) {
  if (!line.required) return "spec's setting " + MarginValueText(kind, line.value);
  return (kind == MarginKind::kGainLow ? "required ≤ " : "required ≥ ") +
         MarginValueText(kind, line.value);
}

// The margin for people: its value, "none" or "beyond the grid".
std::string MarginText(const Margin& m) {
  if (!m.applies) return "does not apply (a nominal robust set)";
  if (std::isnan(m.margin)) return "none: fails at the spec's own setting";
  return (m.beyond_grid ? "≥ " : "") + MarginValueText(m.kind, m.margin) +
         (m.beyond_grid ? " (beyond the grid: every point passes)" : "");
}

// One margin's panel: the bar, the requirement's line, the first failure and instability.
Plot MarginPanel(const Margin& m, const RequirementLine& line) {
  const MarginDrawing d = DrawingOf(m.kind);
  Plot panel;
  // The value in the title: below the panel is the key.
  panel.title =
      d.title + ": " +
      (std::isnan(m.margin) ? (m.applies ? "none" : "does not apply")
                            : (m.beyond_grid ? "≥ " : "") + MarginValueText(m.kind, m.margin));
  panel.y_label = d.axis;
  panel.x_tics = false;
  panel.key = "below font ',11'";
  panel.x_range = std::pair(-1.0, 1.0);
  const bool meets = m.kind == MarginKind::kGainLow ? m.margin <= line.value
                                                    : m.margin >= line.value;  // NaN: false
  std::vector<double> shown = {0.0, line.value * d.scale};
  if (!std::isnan(m.margin)) {
    Series bar;
    bar.title = m.beyond_grid ? "margin (grid's end)" : "margin";
    bar.x = {0.0};
    bar.y = {m.margin * d.scale};
    bar.bars = true;
    bar.color = meets ? kGreen : kRed;
    panel.series.push_back(bar);
    shown.push_back(bar.y.front());
  }
  panel.horizontal.push_back({line.value * d.scale, LineText(m.kind, line), kBlue, true});
  if (!std::isnan(m.failure)) {
    panel.horizontal.push_back(
        {m.failure * d.scale, "fails at " + MarginValueText(m.kind, m.failure), kOrange, true});
    shown.push_back(m.failure * d.scale);
  }
  if (!std::isnan(m.unstable)) {
    panel.horizontal.push_back(
        {m.unstable * d.scale, "unstable at " + MarginValueText(m.kind, m.unstable), kRed, false});
    shown.push_back(m.unstable * d.scale);
  }
  const auto [lo, hi] = std::minmax_element(shown.begin(), shown.end());
  const double pad = std::max(0.15 * (*hi - *lo), 1e-3 * std::max(1.0, std::abs(*hi)));
  panel.y_range = std::pair(*lo - pad, *hi + pad);
  return panel;
}

// A row of the column's table: the margin, the line, and what fails one point beyond.
std::vector<std::string> MarginRow(const Margin& m, const RequirementLine& line) {
  const MarginDrawing d = DrawingOf(m.kind);
  std::string fails = "—", unstable = m.stability_searched ? "stable over the grid" : "—";
  if (!std::isnan(m.failure))
    fails = HtmlEscape(MarginValueText(m.kind, m.failure) + ": " + MarginCauseText(m.limit));
  if (!std::isnan(m.unstable))
    unstable =
        HtmlEscape(MarginValueText(m.kind, m.unstable) + ": " + MarginCauseText(m.unstable_cause));
  const std::string margin = HtmlEscape(MarginText(m));
  return {HtmlEscape(d.title),
          std::isnan(m.margin) && m.applies ? "<span class=\"fail\">" + margin + "</span>" : margin,
          HtmlEscape(LineText(m.kind, line)), fails, unstable};
}

void MarginsOfColumn(Page& page, const VerifyResult& v, const ColumnMargins& margins) {
  Plot chart;
  chart.title = margins.column + ": margins";
  chart.width = 1240;
  chart.height = 420;
  std::vector<std::vector<std::string>> rows;
  std::string lines;
  for (const Margin& m : margins.margins) {
    const RequirementLine line = LineOf(v, margins, m.kind);
    chart.panels.push_back(MarginPanel(m, line));
    rows.push_back(MarginRow(m, line));
    lines += (lines.empty() ? "" : ", ") + DrawingOf(m.kind).title +
             (line.required ? ": the spec's " + DrawingOf(m.kind).requirement
                            : ": the spec's own setting");
  }
  page.html << "<h3 id=\"margins-" << HtmlEscape(margins.column) << "\">Column "
            << HtmlEscape(margins.column) << "</h3>\n<div class=\"plots wide\">\n";
  page.Figure(chart,
              "One bar per margin: the last grid point at which the column still meets every "
              "requirement of its row (green: at or beyond the line, red: short of it or none). "
              "The blue line is " +
                  HtmlEscape(lines) +
                  "; orange, the first failing grid point; red, the first unstable one.");
  page.html << "</div>\n"
            << HtmlTable({"margin", "value", "line", "first failure: what fails, at which plant",
                          "unstable at"},
                         rows, "left2")
            << "<p class=\"note\">" << margins.runs << " closed-loop runs.</p>\n";
}

}  // namespace

void MarginsSection(Page& page, const VerifyResult& v) {
  if (v.margins.empty()) return;
  page.html << "<section id=\"margins\"><h2>Margins</h2>\n<p class=\"note\">How far the spec's "
               "setting can move, one perturbation at a time, before a column fails a "
               "requirement of its row, measured by simulation over the spec's robust set "
               "(docs/robust-tuning.md, \"Margins\"; the same computation as <code>piezotune "
               "verify --margins</code>): extra measurement delay in samples, the actuator gain "
               "below and above the spec's in dB, the scale of the uncertainty set, the sensor "
               "noise std. \"none\": the column fails at the spec's own setting; \"beyond the "
               "grid\": every grid point passes.</p>\n";
  for (const ColumnMargins& m : v.margins) MarginsOfColumn(page, v, m);
  page.html << "</section>\n";
}

}  // namespace piezotune::report::detail
