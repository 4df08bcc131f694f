// The Welch H1 estimate of a record's frequency response and the model's exact sampled
// response at the same bins (frf.hpp).
#include "piezotune/identification/frf.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <unsupported/Eigen/FFT>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/model/discrete_plant.hpp"

namespace piezotune::identification {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Segments of length L with hop floor(L / 2) that fit in `samples`.
int SegmentsOf(std::size_t samples, std::size_t length) {
  const std::size_t hop = std::max<std::size_t>(1, length / 2);
  if (length > samples) return 0;
  return static_cast<int>((samples - length) / hop + 1);
}

// The longest segment that still gives kMinFrfAverages segments.
std::size_t LongestSegment(std::size_t samples) {
  std::size_t length = std::max<std::size_t>(2, 2 * samples / (kMinFrfAverages + 1));
  while (length > 2 && SegmentsOf(samples, length) < kMinFrfAverages) --length;
  return length;
}

void CheckRecord(const Record& r) {
  const std::size_t n = r.size();
  if (n < 2 || r.u.size() != n || r.y.size() != n)
    throw InputError(r.file, "", std::to_string(n) + " samples: the FRF needs at least 2");
  const double ts = (r.t.back() - r.t.front()) / static_cast<double>(n - 1);
  const double tolerance = CsvOptions{}.jitter_tolerance;
  for (std::size_t k = 1; k < n; ++k) {
    const double dt = r.t[k] - r.t[k - 1];
    if (!(dt > 0.0))
      throw InputError(r.file, "", "t[" + std::to_string(k) + "]: time not strictly increasing");
    if (std::abs(dt - ts) > tolerance * ts)
      throw InputError(r.file, "",
                       "t[" + std::to_string(k) + "]: sampling not uniform (interval " +
                           FormatNumber(dt) + " s, mean " + FormatNumber(ts) +
                           " s): the FRF needs a uniform grid (resample the record)");
  }
  const auto [lo, hi] = std::minmax_element(r.u.begin(), r.u.end());
  if (*lo == *hi)
    throw InputError(r.file, "",
                     "the input" + (r.input_column.empty() ? "" : " '" + r.input_column + "'") +
                         " is constant: the FRF needs an input that varies");
}

// A frequency or a time in a message: 6 significant digits (25000, not 24999.999999999996).
std::string Short(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

std::string RecordText(const Record& r, double duration) {
  return r.file + " (" + Short(duration) + " s)";
}

// The segment length for the options: the asked resolution, else half the band's lower
// edge, never finer than the record allows (then the band's lower edge must be resolved),
// else the record's finest up to kMaxDefaultSegment.
std::size_t SegmentLength(const Record& r, const FrfOptions& o, double ts) {
  const std::size_t longest = LongestSegment(r.size());
  const double finest = 1.0 / (static_cast<double>(longest) * ts);
  const double duration = static_cast<double>(r.size()) * ts;
  if (o.resolution > 0.0) {
    const auto length = static_cast<std::size_t>(std::ceil(1.0 / (o.resolution * ts) - 1e-9));
    if (SegmentsOf(r.size(), length) < kMinFrfAverages)
      throw InputError::Field("FrfOptions::resolution", FormatNumber(o.resolution),
                              "resolution >= " + Short(finest) + " Hz for at least " +
                                  std::to_string(kMinFrfAverages) +
                                  " averages of 50 % overlapping segments in " +
                                  RecordText(r, duration) + ": the record is too short");
    return std::max<std::size_t>(2, length);
  }
  if (o.from > 0.0 && finest > o.from)
    throw InputError::Field("FrfOptions::from", FormatNumber(o.from),
                            "from >= " + Short(finest) + " Hz, the finest resolution of " +
                                RecordText(r, duration) + " with at least " +
                                std::to_string(kMinFrfAverages) +
                                " averages: the record is too short for the band");
  if (o.from > 0.0)
    return std::min(longest, static_cast<std::size_t>(std::ceil(2.0 / (o.from * ts) - 1e-9)));
  return std::min(longest, kMaxDefaultSegment);
}

std::vector<double> HannWindow(std::size_t length) {
  std::vector<double> w(length);
  for (std::size_t n = 0; n < length; ++n)
    w[n] = 0.5 - 0.5 * std::cos(kTwoPi * static_cast<double>(n) / static_cast<double>(length));
  return w;
}

// One segment, mean removed and windowed.
std::vector<double> Segment(std::span<const double> x, std::size_t start,
                            const std::vector<double>& window) {
  std::vector<double> s(x.begin() + static_cast<std::ptrdiff_t>(start),
                        x.begin() + static_cast<std::ptrdiff_t>(start + window.size()));
  double mean = 0.0;
  for (double v : s) mean += v;
  mean /= static_cast<double>(s.size());
  for (std::size_t n = 0; n < s.size(); ++n) s[n] = (s[n] - mean) * window[n];
  return s;
}

}  // namespace

void FrfOptions::Validate() const {
  detail::RequireAtLeast(from, 0.0, "FrfOptions::from", "[Hz]");
  detail::RequireAtLeast(to, 0.0, "FrfOptions::to", "[Hz]");
  detail::RequireAtLeast(resolution, 0.0, "FrfOptions::resolution", "[Hz]");
  detail::Require(to > from || (from == 0.0 && to == 0.0), "FrfOptions::to", to,
                  "to > from (or a band of 0, 0: the default)");
}

FrfPlan PlanFrf(const Record& record, const FrfOptions& options) {
  options.Validate();
  CheckRecord(record);
  FrfPlan p;
  p.sample_time = (record.t.back() - record.t.front()) / static_cast<double>(record.size() - 1);
  const double nyquist = 0.5 / p.sample_time;
  if (options.to >= nyquist)
    throw InputError::Field("FrfOptions::to", FormatNumber(options.to),
                            "to < " + Short(nyquist) + " Hz, the Nyquist frequency of " +
                                record.file + " (Ts = " + Short(p.sample_time) +
                                " s): the record is too slow for the band");
  p.segment_length = SegmentLength(record, options, p.sample_time);
  p.hop = std::max<std::size_t>(1, p.segment_length / 2);
  p.averages = SegmentsOf(record.size(), p.segment_length);
  p.resolution = 1.0 / (static_cast<double>(p.segment_length) * p.sample_time);
  const bool default_band = options.to == 0.0;
  p.from = default_band ? p.resolution : options.from;
  p.to = default_band ? nyquist * (1.0 - 1e-12) : options.to;
  p.first_bin =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(p.from / p.resolution - 1e-9)));
  p.last_bin = static_cast<std::size_t>(std::floor(p.to / p.resolution + 1e-9));
  p.last_bin = std::min(p.last_bin, (p.segment_length - 1) / 2);
  if (p.last_bin < p.first_bin)
    throw InputError::Field("FrfOptions::resolution", FormatNumber(p.resolution),
                            "a resolution that puts a frequency in the band " + Short(p.from) +
                                " .. " + Short(p.to) + " Hz");
  if (default_band) p.to = static_cast<double>(p.last_bin) * p.resolution;
  return p;
}

FrfEstimate EstimateFrf(std::span<const double> u, std::span<const double> y, const FrfPlan& plan) {
  if (u.size() != y.size())
    throw InputError("EstimateFrf: u and y differ in length (" + std::to_string(u.size()) +
                     " and " + std::to_string(y.size()) + ")");
  const std::size_t bins = plan.last_bin - plan.first_bin + 1;
  std::vector<double> suu(bins, 0.0), syy(bins, 0.0);
  std::vector<std::complex<double>> suy(bins, 0.0);
  const std::vector<double> window = HannWindow(plan.segment_length);
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> uf, yf;
  for (int i = 0; i < plan.averages; ++i) {
    const std::size_t start = static_cast<std::size_t>(i) * plan.hop;
    fft.fwd(uf, Segment(u, start, window));
    fft.fwd(yf, Segment(y, start, window));
    for (std::size_t b = 0; b < bins; ++b) {
      const std::size_t k = plan.first_bin + b;
      suu[b] += std::norm(uf[k]);
      syy[b] += std::norm(yf[k]);
      suy[b] += std::conj(uf[k]) * yf[k];
    }
  }
  FrfEstimate e;
  e.averages = plan.averages;
  for (std::size_t b = 0; b < bins; ++b) {
    e.frequency.push_back(static_cast<double>(plan.first_bin + b) * plan.resolution);
    e.response.push_back(suu[b] > 0.0 ? suy[b] / suu[b] : std::complex<double>(0.0));
    e.coherence.push_back(suu[b] > 0.0 && syy[b] > 0.0 ? std::norm(suy[b]) / (suu[b] * syy[b])
                                                       : 0.0);
    e.input_power.push_back(suu[b]);
  }
  return e;
}

FrfBode BodeOf(const FrfEstimate& e) {
  FrfBode b;
  b.magnitude_db = MagnitudeDb(e.response);
  b.phase_deg = UnwrappedPhaseDeg(e.response);
  const double n_d = static_cast<double>(e.averages);
  for (std::size_t k = 0; k < e.response.size(); ++k) {
    const double coherence = std::clamp(e.coherence[k], 0.0, 1.0);
    const double eps = std::sqrt(1.0 - coherence) / (std::sqrt(coherence) * std::sqrt(2.0 * n_d));
    const double spread = kConfidenceQuantile * eps;
    const double low = 1.0 - spread;
    b.magnitude_low_db.push_back(low > 0.0 ? b.magnitude_db[k] + 20.0 * std::log10(low)
                                           : -std::numeric_limits<double>::infinity());
    b.magnitude_high_db.push_back(b.magnitude_db[k] + 20.0 * std::log10(1.0 + spread));
    b.phase_low_deg.push_back(b.phase_deg[k] - spread * 180.0 / std::numbers::pi);
    b.phase_high_deg.push_back(b.phase_deg[k] + spread * 180.0 / std::numbers::pi);
  }
  return b;
}

std::vector<std::complex<double>> LinearResponse(const PlantParameters& parameters,
                                                 double sample_time, Intersample intersample,
                                                 int delay, std::span<const double> frequency) {
  const DiscretePlant<double> plant(PlantCoefficients<double>::FromParameters(parameters),
                                    sample_time, intersample);
  const PlantUpdate<double>& u = plant.update();
  const int n = u.n;
  Eigen::MatrixXcd phi(n, n);
  Eigen::VectorXcd gamma(n), ramp(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) phi(i, j) = u.phi[i * kMaxLinearStates + j];
    gamma(i) = u.gamma_v[i];
    ramp(i) = intersample == Intersample::kFoh ? plant.ramp_v()[i] : 0.0;
  }
  std::vector<std::complex<double>> h;
  for (double f : frequency) {
    const std::complex<double> z = std::polar(1.0, kTwoPi * f * sample_time);
    const Eigen::MatrixXcd resolvent = z * Eigen::MatrixXcd::Identity(n, n) - phi;
    const Eigen::VectorXcd q = resolvent.partialPivLu().solve(gamma + (z - 1.0) * ramp);
    h.push_back(q(0) * std::pow(z, -delay));
  }
  return h;
}

}  // namespace piezotune::identification
