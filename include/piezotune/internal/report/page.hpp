#pragma once
// Internal to the report (report.cpp, gain_sections.cpp): the page under construction,
// units and colours of the plots, the runs behind a column's sections, and the sections.
// Not installed.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/report/html.hpp"
#include "piezotune/report/plot.hpp"
#include "piezotune/report/report.hpp"
#include "piezotune/sim/simulator.hpp"

namespace piezotune::report::detail {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kMicrometre = 1e6;   // m -> µm
inline constexpr double kMillimetre = 1e3;   // m -> mm
inline constexpr double kNanometre = 1e9;    // m -> nm
inline constexpr double kMillisecond = 1e3;  // s -> ms
// Quasi-static loop: 1 Hz is three decades below the resonance (2.4 kHz for the paper's
// plant), so the loop shows hysteresis, not dynamics; two periods, the second drawn.
inline constexpr double kLoopFrequency = 1.0;    // [Hz]
inline constexpr double kLoopSampleTime = 1e-4;  // [s], 10^4 points per period
// Observer plots: the first part of the run, where convergence happens (the paper
// claims < 6 ms), at least this long and at least twice the convergence time.
inline constexpr double kObserverWindow = 0.02;  // [s]
// Step plots: long enough to show settling: at least this, at least 3x the settling time.
inline constexpr double kStepWindow = 0.01;  // [s]
// Voltage plots: when |u_cmd| exceeds this multiple of U, the view is clipped to it so
// the +-U lines and the applied voltage stay readable.
inline constexpr double kVoltageView = 1.6;
inline constexpr double kMinusThreeDb = -3.0103;  // 20 log10(1/sqrt(2)) [dB]
// Magnitude plots stop here: below it a closed loop has long stopped following, and a
// few near-zero gains (failing gains) would squash the readable part of the curve.
inline constexpr double kSweepFloor = -60.0;  // [dB]

inline constexpr const char* kBlue = "#1f77b4";
inline constexpr const char* kOrange = "#ff7f0e";
inline constexpr const char* kGreen = "#2ca02c";
inline constexpr const char* kRed = "#d62728";
inline constexpr const char* kPurple = "#9467bd";
inline constexpr const char* kGrey = "#555555";

// Time axis in ms for short runs, in s for long ones.
struct TimeAxis {
  double scale;
  std::string label;
};
inline TimeAxis TimeAxisFor(double span) {
  return span < 2.0 ? TimeAxis{kMillisecond, "t [ms]"} : TimeAxis{1.0, "t [s]"};
}

inline std::vector<double> Scaled(const std::vector<double>& v, double scale,
                                  std::size_t count = SIZE_MAX) {
  std::vector<double> out;
  const std::size_t n = std::min(count, v.size());
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(v[i] * scale);
  return out;
}

// A line of a plot: (x, y) with its legend, colour, dash and width, all points drawn.
inline Series Curve(std::string title, const std::vector<double>& x, std::vector<double> y,
                    const char* color, bool dashed = false, double width = 1.5) {
  Series s;
  s.title = std::move(title);
  s.x = x;
  s.y = std::move(y);
  s.color = color;
  s.dashed = dashed;
  s.line_width = width;
  return s;
}

inline std::vector<double> Difference(const std::vector<double>& a, const std::vector<double>& b,
                                      double scale) {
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
    html << "<figure class=\"plot\" data-plot=\"" << plots_.size() << "\">"
         << Placeholder(plots_.size()) << "<figcaption>" << caption << "</figcaption></figure>\n";
    plots_.push_back(std::move(plot));
  }
  const std::vector<Plot>& plots() const { return plots_; }
  static std::string Placeholder(std::size_t i) {
    return "@@PIEZOTUNE_PLOT_" + std::to_string(i) + "@@";
  }

 private:
  std::vector<Plot> plots_;
};

struct ParameterInfo {
  const char* name;
  const char* unit;
  const char* meaning;
};
inline constexpr ParameterInfo kParameters[] = {
    {"a", "s²", "inertia coefficient"},  {"b", "s", "damping coefficient"},
    {"dp", "m/V", "piezoelectric gain"}, {"A", "m/V", "Bouc-Wen A"},
    {"B", "1/V", "Bouc-Wen B"},          {"C", "1/V", "Bouc-Wen C"}};

inline double ParameterValue(const PlantParameters& p, const std::string& name) {
  if (name == "a") return p.a;
  if (name == "b") return p.b;
  if (name == "dp") return p.dp;
  if (name == "A") return p.A;
  if (name == "B") return p.B;
  if (name == "C") return p.C;
  return kNotMeasured;
}

// A bandwidth for people: +inf from BandwidthFromSweep means the gain stayed above
// -3 dB up to the sweep's last frequency.
inline std::string BandwidthText(double bandwidth, const std::vector<double>& frequencies) {
  if (std::isinf(bandwidth) && bandwidth > 0 && !frequencies.empty())
    return "&gt; " + FormatScaled(frequencies.back(), 1.0, "Hz") + " (above the sweep)";
  return FormatScaled(bandwidth, 1.0, "Hz");
}

// The nominal run, step run and sweep of one gain-table column.
struct ColumnRuns {
  Scenario nominal;
  Trace trace;
  ScenarioResult result;
  Scenario step;
  Trace step_trace;
  ScenarioResult step_result;
  std::vector<double> frequencies, gains;  // sweep: fundamental gain x/xd [-]
  double bandwidth = kNotMeasured;         // [Hz]
  int sweep_diverged = 0;
};

// The sections of the page, in page order (report.cpp: model and records;
// gain_sections.cpp: the gain table, verification and one section per column;
// margin_sections.cpp: the margins verify computed, none without them; frf_section.cpp:
// the frequency response of each broadband record).
void FrfSection(Page& page, const ReportInputs& in);
void GainTableSection(Page& page, const GainTable& table, const std::string& path,
                      const std::vector<ColumnRuns>& runs);
void VerifySection(Page& page, const std::string& spec_path, const VerifyResult& v);
void MarginsSection(Page& page, const VerifyResult& v);
// sensitivity_sections.cpp: S and T verify computed, none without them.
void SensitivitySection(Page& page, const VerifyResult& v);
void ColumnSection(Page& page, const GainColumn& column, const ColumnRuns& runs,
                   const GainTable& table, const ReportOptions& options);

}  // namespace piezotune::report::detail
