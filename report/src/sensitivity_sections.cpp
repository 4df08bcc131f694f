// The report's Sensitivity section (docs/report.md): per gain-table column, the Bode plots of
// the loop's sensitivity S and complementary sensitivity T over the robust set (tuning/
// sensitivity.hpp, as verify computes them): the band of the plants, the worst plant, the
// nominal one, the small amplitude's worst, the peak of |S| and the spec's bound.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "piezotune/internal/report/page.hpp"

namespace piezotune::report::detail {

namespace {

std::string Amplitude(double metres) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g µm", metres * kMicrometre);
  return text;
}

// |S| or |T| in dB: the band over the plants, the worst and nominal runs at the reference's
// amplitude, and the small amplitude's worst run.
Plot MagnitudePanel(const ColumnSensitivity& s, bool complementary, const double* bound) {
  const SensitivityCurve& big = s.curves.front();
  const SensitivityCurve& small = s.curves.back();
  const std::string name = complementary ? "|T|" : "|S|";
  Plot p;
  p.title = complementary ? "complementary sensitivity T" : "sensitivity S";
  p.x_label = "f [Hz]";
  p.y_label = name + " [dB]";
  p.log_x = true;
  p.key = "bottom right font ',10'";
  std::vector<double> lo, hi;
  SensitivityBand(big, complementary, lo, hi);
  const std::vector<double>& f = big.frequency_hz;
  p.series.push_back(Curve("band of the set (lowest)", f, lo, kGrey, true, 1.0));
  p.series.push_back(Curve("band of the set (highest)", f, hi, kGrey, true, 1.0));
  p.series.push_back(Curve("nominal at " + Amplitude(big.amplitude), f,
                           MagnitudeDb(SOrT(big.s.front(), complementary)), kBlue, false));
  p.series.push_back(Curve("worst plant at " + Amplitude(big.amplitude), f,
                           MagnitudeDb(SOrT(big.s[big.worst], complementary)), kRed, false));
  p.series.push_back(Curve("worst plant at " + Amplitude(small.amplitude), f,
                           MagnitudeDb(SOrT(small.s[small.worst], complementary)), kOrange, true));
  if (!complementary) {
    char text[64];
    std::snprintf(text, sizeof text, "peak %.2f dB at %.4g Hz", s.peak_db(),
                  s.worst_curve().peak_frequency_hz);
    p.horizontal.push_back({s.peak_db(), text, kPurple, true});
    if (bound) {
      std::snprintf(text, sizeof text, "max_sensitivity_db %.4g dB", *bound);
      p.horizontal.push_back({*bound, text, kGreen, false});
    }
  }
  return p;
}

Plot PhasePanel(const ColumnSensitivity& s) {
  const SensitivityCurve& big = s.curves.front();
  Plot p;
  p.title = "phase of S and T (nominal, worst)";
  p.x_label = "f [Hz]";
  p.y_label = "phase [deg]";
  p.log_x = true;
  p.key = "bottom left font ',10'";
  const std::vector<double>& f = big.frequency_hz;
  p.series.push_back(
      Curve("S nominal", f, UnwrappedPhaseDeg(SOrT(big.s.front(), false)), kBlue, false));
  p.series.push_back(
      Curve("S worst", f, UnwrappedPhaseDeg(SOrT(big.s[big.worst], false)), kRed, false));
  p.series.push_back(
      Curve("T nominal", f, UnwrappedPhaseDeg(SOrT(big.s.front(), true)), kBlue, true));
  p.series.push_back(
      Curve("T worst", f, UnwrappedPhaseDeg(SOrT(big.s[big.worst], true)), kRed, true));
  return p;
}

void SensitivityOfColumn(Page& page, const VerifyResult& v, const ColumnSensitivity& s) {
  if (s.curves.empty() || s.curves.front().s.empty()) return;
  const double* bound = nullptr;
  for (const VerifyRow& row : v.rows)
    if (row.column == s.column && row.requirement == "max_sensitivity_db") bound = &row.required;
  Plot chart;
  chart.title = s.column + ": sensitivity and complementary sensitivity";
  chart.width = 1240;
  chart.height = 420;
  chart.panels = {MagnitudePanel(s, false, bound), MagnitudePanel(s, true, nullptr), PhasePanel(s)};
  const SensitivityCurve& worst = s.worst_curve();
  page.html << "<h3 id=\"sensitivity-" << HtmlEscape(s.column) << "\">Column "
            << HtmlEscape(s.column) << "</h3>\n<div class=\"plots wide\">\n";
  page.Figure(chart,
              "Stepped sines at the plant's output, the reference at zero: S = measured "
              "output over the disturbance, T = 1 - S. Grey: the lowest and highest over the "
              "robust set at " +
                  Amplitude(s.curves.front().amplitude) + "; blue the nominal plant, red the " +
                  "worst (highest peak |S|), orange dashed the worst at " +
                  Amplitude(s.curves.back().amplitude) + ".");
  char peak[96];
  std::snprintf(peak, sizeof peak, "%.2f dB at %.4g Hz", worst.peak_db, worst.peak_frequency_hz);
  page.html << "</div>\n<p class=\"note\">Peak |S| " << peak << " ("
            << HtmlEscape(worst.runs[worst.worst]) << ", at " << Amplitude(worst.amplitude) << "); "
            << s.runs << " closed-loop runs"
            << (worst.diverged > 0 ? ", " + std::to_string(worst.diverged) + " diverged" : "")
            << ".</p>\n";
}

}  // namespace

void SensitivitySection(Page& page, const VerifyResult& v) {
  if (v.sensitivity.empty()) return;
  page.html << "<section id=\"sensitivity\"><h2>Sensitivity</h2>\n<p class=\"note\">The "
               "loop's sensitivity S and complementary sensitivity T as describing functions, "
               "measured by stepped sines through the closed loop over the spec's robust set "
               "(docs/robust-tuning.md, \"Sensitivity\"; the same computation as "
               "<code>piezotune verify --sensitivity</code>), at the reference's amplitude "
               "and at a tenth of it. The peak of |S| is the stand-in for a disk margin: "
               "|S| &le; Ms guarantees a gain margin of Ms/(Ms-1) and a phase margin of "
               "2 asin(1/(2 Ms)).</p>\n";
  for (const ColumnSensitivity& s : v.sensitivity) SensitivityOfColumn(page, v, s);
  page.html << "</section>\n";
}

}  // namespace piezotune::report::detail
