// The report's frequency-response section (docs/report.md): for each broadband record
// given with --data, the measured FRF (Welch H1, identification/frf.hpp) with its 95 %
// band beside the model's linear part and the model simulated on the record's input and
// estimated the same way, in magnitude and phase, the coherence, and the fit line.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <type_traits>

#include "piezotune/identification/fit_report.hpp"
#include "piezotune/identification/frf.hpp"
#include "piezotune/internal/report/page.hpp"

namespace piezotune::report::detail {

namespace {

namespace id = piezotune::identification;

// The estimate and the model's responses from the first to the last point compared: the
// band the record excites (a chirp's 10 Hz - 1 kHz), not the noise above it.
id::FrfReport ExcitedPart(const id::FrfReport& r) {
  const std::vector<bool> compared = id::ComparedPoints(r.measured);
  const auto first = std::find(compared.begin(), compared.end(), true) - compared.begin();
  const auto last = compared.rend() - std::find(compared.rbegin(), compared.rend(), true);
  auto part = [&](const auto& v) {
    return std::remove_cvref_t<decltype(v)>(v.begin() + first, v.begin() + last);
  };
  id::FrfReport p = r;
  p.measured.frequency = part(r.measured.frequency);
  p.measured.response = part(r.measured.response);
  p.measured.coherence = part(r.measured.coherence);
  p.measured.input_power = part(r.measured.input_power);
  p.model->linear = part(r.model->linear);
  p.model->simulated = part(r.model->simulated);
  return p;
}

// 20 log10 |H| re 1 µm/V: the response in m/V, drawn in µm/V.
std::vector<double> MicrometrePerVoltDb(std::vector<double> db_re_metre) {
  for (double& v : db_re_metre) v += 20.0 * std::log10(kMicrometre);
  return db_re_metre;
}

Plot Panel(std::string title, std::string y_label) {
  Plot p;
  p.title = std::move(title);
  p.x_label = "f [Hz]";
  p.y_label = std::move(y_label);
  p.log_x = true;
  p.key = "below";
  return p;
}

// Magnitude and phase side by side over the excited part (ExcitedPart): measured with its
// band, linear part, simulated model.
Plot BodePlot(const std::string& name, const id::FrfReport& r) {
  const id::FrfBode b = id::BodeOf(r.measured);
  const std::vector<double>& f = r.measured.frequency;
  Plot magnitude = Panel("magnitude", "|H| [dB re 1 µm/V]");
  Plot phase = Panel("phase", "arg H [deg]");
  auto db = [](const std::vector<double>& v) { return MicrometrePerVoltDb(v); };
  magnitude.series = {Curve("measured H1", f, db(b.magnitude_db), kBlue, false, 3.0),
                      Curve("95 % band", f, db(b.magnitude_low_db), kGrey, true, 0.8),
                      Curve("", f, db(b.magnitude_high_db), kGrey, true, 0.8),
                      Curve("linear part", f, db(MagnitudeDb(r.model->linear)), kGreen, true),
                      Curve("simulated model", f, db(MagnitudeDb(r.model->simulated)), kOrange)};
  phase.series = {Curve("measured H1", f, b.phase_deg, kBlue, false, 3.0),
                  Curve("95 % band", f, b.phase_low_deg, kGrey, true, 0.8),
                  Curve("", f, b.phase_high_deg, kGrey, true, 0.8),
                  Curve("linear part", f, UnwrappedPhaseDeg(r.model->linear), kGreen, true),
                  Curve("simulated model", f, UnwrappedPhaseDeg(r.model->simulated), kOrange)};
  Plot bode;
  bode.title = name + ": frequency response, measured and modelled";
  bode.width = 1240;
  bode.panels = {magnitude, phase};
  return bode;
}

Plot CoherencePlot(const std::string& name, const id::FrfReport& r) {
  Plot p = Panel(name + ": coherence", "γ² [-]");
  p.series = {Curve("coherence", r.measured.frequency, r.measured.coherence, kPurple)};
  p.horizontal.push_back({id::kCoherentThreshold,
                          FormatValue(id::kCoherentThreshold) + ": compared above", kRed, true});
  p.y_range = std::pair{0.0, 1.05};
  return p;
}

std::string Caption(const id::FrfReport& r) {
  std::string text = HtmlEscape(id::FormatFrfReport(r));
  for (std::size_t at = text.find('\n'); at != std::string::npos; at = text.find('\n', at))
    text.replace(at, 1, at + 1 == text.size() ? "" : "<br>");
  if (r.model->misfit) text += "<br><b>" + HtmlEscape(r.model->warning) + "</b>";
  return text;
}

}  // namespace

void FrfSection(Page& page, const ReportInputs& in) {
  std::vector<std::pair<std::string, id::FrfReport>> shown;
  const int delay = id::ModelInputDelay(in.model, in.model_path);
  for (const Record& record : in.records)
    if (std::optional<id::FrfReport> r = id::BroadbandFrf(record, in.model.parameters, delay))
      shown.emplace_back(std::filesystem::path(record.file).filename().string(), std::move(*r));
  if (shown.empty()) return;
  auto& h = page.html;
  h << "<section id=\"frf\"><h2>Frequency response: measured against the model</h2>\n"
    << "<p class=\"note\">Measured: Welch-averaged H1 (Hann, 50 % overlap) of y over u with its "
       "95 % band (Bendat &amp; Piersol's random error of H1). Linear part: the model's exact "
       "sampled response with h = 0. Simulated model: the model run on the record's input and "
       "estimated the same way (its describing function at the record's amplitude). Compared "
       "at the frequencies of "
    << HtmlEscape(id::ComparedPointsRule()) << ".</p>\n";
  for (const auto& [name, r] : shown) {
    h << "<h3>" << HtmlEscape(name) << "</h3>\n<div class=\"plots wide\">\n";
    page.Figure(BodePlot(name, ExcitedPart(r)), Caption(r));
    h << "</div>\n<div class=\"plots\">\n";
    page.Figure(CoherencePlot(name, r), HtmlEscape(name) + ": coherence; compared at " +
                                            HtmlEscape(id::ComparedPointsRule()) + ".");
    h << "</div>\n";
  }
  h << "</section>\n";
}

}  // namespace piezotune::report::detail
