#include "piezotune/sim/signal.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Out of line: GCC 12 inlines the throw into the constructor and then warns, wrongly,
// that the vectors' deallocation frees a non-heap pointer (-Wfree-nonheap-object).
[[noreturn]] __attribute__((noinline)) void RefuseKnots(const char* what) {
  throw InputError(std::string("CubicSpline: ") + what);
}
}  // namespace

CubicSpline::CubicSpline(std::vector<double> t, std::vector<double> s)
    : t_(std::move(t)), s_(std::move(s)) {
  const std::size_t n = t_.size();
  if (n < 2 || s_.size() != n) RefuseKnots("need >= 2 matching knots");
  for (std::size_t i = 1; i < n; ++i)
    if (!(t_[i] > t_[i - 1])) RefuseKnots("t must increase strictly");
  // Natural spline: tridiagonal system for the knot second derivatives (Thomas algorithm).
  second_.assign(n, 0.0);
  std::vector<double> c(n, 0.0), d(n, 0.0);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = t_[i] - t_[i - 1], h1 = t_[i + 1] - t_[i];
    const double diag = 2.0 * (h0 + h1);
    const double rhs = 6.0 * ((s_[i + 1] - s_[i]) / h1 - (s_[i] - s_[i - 1]) / h0);
    const double denom = diag - h0 * c[i - 1];
    c[i] = h1 / denom;
    d[i] = (rhs - h0 * d[i - 1]) / denom;
  }
  for (std::size_t i = n - 1; i-- > 1;) second_[i] = d[i] - c[i] * second_[i + 1];
}

SignalSample CubicSpline::Evaluate(double t) const {
  if (t <= t_.front()) return {s_.front(), 0.0, 0.0};
  if (t >= t_.back()) return {s_.back(), 0.0, 0.0};
  const auto it = std::upper_bound(t_.begin(), t_.end(), t);
  const std::size_t i = static_cast<std::size_t>(it - t_.begin()) - 1;
  const double h = t_[i + 1] - t_[i];
  const double A = (t_[i + 1] - t) / h, B = (t - t_[i]) / h;
  const double m0 = second_[i], m1 = second_[i + 1];
  SignalSample r;
  r.value = A * s_[i] + B * s_[i + 1] + ((A * A * A - A) * m0 + (B * B * B - B) * m1) * h * h / 6.0;
  r.rate = (s_[i + 1] - s_[i]) / h - (3.0 * A * A - 1.0) / 6.0 * h * m0 +
           (3.0 * B * B - 1.0) / 6.0 * h * m1;
  r.acceleration = A * m0 + B * m1;
  return r;
}

double CubicSpline::max_abs() const {
  double m = 0.0;
  for (double v : s_) m = std::max(m, std::abs(v));
  return m;
}

std::vector<double> Signal::frequencies() const {
  std::vector<double> f(points);
  for (int i = 0; i < points; ++i) {
    const double u = points == 1 ? 0.0 : static_cast<double>(i) / (points - 1);
    f[i] = from * std::pow(to / from, u);
  }
  return f;
}

SignalSample Signal::Evaluate(double t) const {
  switch (kind) {
    case SignalKind::kSine: {
      const double w = kTwoPi * frequency;
      const double s = std::sin(w * t), c = std::cos(w * t);
      return {offset + amplitude * s, amplitude * w * c, -amplitude * w * w * s};
    }
    case SignalKind::kStep:
      return {t >= step_time ? height : 0.0, 0.0, 0.0};
    case SignalKind::kMultisine: {
      // Schroeder phases phi_k = -pi*k*(k-1)/N keep the crest factor low.
      SignalSample r{offset, 0.0, 0.0};
      const double component = amplitude / points;
      int k = 1;
      for (double f : frequencies()) {
        const double w = kTwoPi * f;
        const double phase = -std::numbers::pi * k * (k - 1) / points;
        const double s = std::sin(w * t + phase), c = std::cos(w * t + phase);
        r.value += component * s;
        r.rate += component * w * c;
        r.acceleration -= component * w * w * s;
        ++k;
      }
      return r;
    }
    case SignalKind::kChirp: {
      // phase(t) = 2*pi*(f0*t + (f1 - f0)*t^2/(2*T)), T = duration.
      const double rate = (to - from) / duration;
      const double phase = kTwoPi * (from * t + 0.5 * rate * t * t);
      const double w = kTwoPi * (from + rate * t), dw = kTwoPi * rate;
      const double s = std::sin(phase), c = std::cos(phase);
      return {offset + amplitude * s, amplitude * w * c, amplitude * (dw * c - w * w * s)};
    }
    case SignalKind::kCsv:
      return samples->Evaluate(t);
    case SignalKind::kSweep:
      break;
  }
  throw std::logic_error("Signal::Evaluate: a sweep is a set of sines; expand it first");
}

double Signal::scale() const {
  switch (kind) {
    case SignalKind::kStep:
      return std::abs(height);
    case SignalKind::kCsv:
      return samples ? samples->max_abs() : 0.0;
    default:
      return std::abs(amplitude);
  }
}

double Signal::peak_rate() const {
  return kind == SignalKind::kSine ? kTwoPi * frequency * std::abs(amplitude) : 0.0;
}

double Signal::highest_frequency() const {
  switch (kind) {
    case SignalKind::kSine:
      return frequency;
    case SignalKind::kSweep:
    case SignalKind::kMultisine:
    case SignalKind::kChirp:
      return std::max(from, to);
    default:
      return 0.0;
  }
}

namespace {
// "0.0002", not FormatNumber's "2e-04": a sample time as people write it.
std::string SecondsText(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", seconds);
  return text;
}
}  // namespace

void RequireBelowNyquist(const Signal& signal, double sample_time, std::string_view field) {
  const double nyquist = 0.5 / sample_time;
  detail::RequireText(
      signal.highest_frequency() < nyquist, field, signal.ToString(),
      "frequencies < " + FormatNumber(nyquist) +
          " Hz, the Nyquist frequency 1/(2 Ts) at Ts = " + SecondsText(sample_time) + " s");
}

std::string Signal::ToString() const {
  auto num = [](double v) { return FormatNumber(v); };
  std::string text;
  switch (kind) {
    case SignalKind::kSine:
      text = "sine:amplitude=" + num(amplitude) + ",frequency=" + num(frequency);
      if (offset != 0.0) text += ",offset=" + num(offset);
      break;
    case SignalKind::kStep:
      text = "step:height=" + num(height);
      if (step_time != 0.0) text += ",time=" + num(step_time);
      break;
    case SignalKind::kSweep:
      text = "sweep:from=" + num(from) + ",to=" + num(to) + ",points=" + std::to_string(points) +
             ",amplitude=" + num(amplitude);
      break;
    case SignalKind::kMultisine:
      text = "multisine:amplitude=" + num(amplitude) + ",from=" + num(from) + ",to=" + num(to) +
             ",points=" + std::to_string(points);
      if (offset != 0.0) text += ",offset=" + num(offset);
      break;
    case SignalKind::kChirp:
      text = "chirp:amplitude=" + num(amplitude) + ",from=" + num(from) + ",to=" + num(to);
      if (offset != 0.0) text += ",offset=" + num(offset);
      break;
    case SignalKind::kCsv:
      return "csv:" + csv_path;
  }
  if (duration > 0.0) text += ",duration=" + num(duration);
  return text;
}

void Signal::Validate(std::string_view what) const {
  const std::string w(what);
  auto finite = [](double v) { return std::isfinite(v); };
  detail::Require(finite(offset), w + ".offset", offset, "finite");
  detail::Require(finite(duration) && duration >= 0.0, w + ".duration", duration,
                  "duration >= 0 [s]");
  switch (kind) {
    case SignalKind::kSine:
      detail::Require(finite(amplitude), w + ".amplitude", amplitude, "finite");
      detail::Require(finite(frequency) && frequency > 0.0, w + ".frequency", frequency,
                      "frequency > 0 [Hz]");
      break;
    case SignalKind::kStep:
      detail::Require(finite(height), w + ".height", height, "finite");
      detail::Require(finite(step_time) && step_time >= 0.0, w + ".time", step_time,
                      "time >= 0 [s]");
      break;
    case SignalKind::kSweep:
    case SignalKind::kMultisine:
    case SignalKind::kChirp:
      detail::Require(finite(amplitude), w + ".amplitude", amplitude, "finite");
      detail::Require(finite(from) && from > 0.0, w + ".from", from, "from > 0 [Hz]");
      detail::Require(finite(to) && to > from, w + ".to", to, "to > from [Hz]");
      if (kind == SignalKind::kChirp) {
        detail::Require(duration > 0.0, w + ".duration", duration, "duration > 0 for a chirp [s]");
      } else {
        detail::RequireInRange(points, 1, kMaxSignalPoints, w + ".points");
      }
      break;
    case SignalKind::kCsv:
      if (!samples) throw InputError(w + ": csv reference '" + csv_path + "' not loaded");
      break;
  }
}

namespace {

struct KindInfo {
  SignalKind kind;
  std::vector<std::string> keys;
  std::vector<std::string> required;
};

const KindInfo& FindKind(const std::string& kind, const std::string& context) {
  static const std::map<std::string, KindInfo> kKinds = {
      {"sine",
       {SignalKind::kSine,
        {"amplitude", "frequency", "offset", "duration"},
        {"amplitude", "frequency"}}},
      {"step", {SignalKind::kStep, {"height", "time", "duration"}, {"height"}}},
      {"sweep",
       {SignalKind::kSweep,
        {"from", "to", "points", "amplitude", "duration"},
        {"from", "to", "points"}}},
      {"multisine",
       {SignalKind::kMultisine,
        {"amplitude", "from", "to", "points", "offset", "duration"},
        {"amplitude", "from", "to", "points"}}},
      {"chirp",
       {SignalKind::kChirp,
        {"amplitude", "from", "to", "offset", "duration"},
        {"amplitude", "from", "to", "duration"}}},
  };
  const auto found = kKinds.find(kind);
  if (found == kKinds.end())
    throw InputError(context + ": unknown kind '" + kind +
                     "' (expected sine, step, sweep, multisine, chirp or csv:PATH)");
  return found->second;
}

// The key=value pairs after the colon: each key one of the kind's, a finite number, once.
std::map<std::string, double> KeyValues(std::string_view rest, const KindInfo& info,
                                        const std::string& context) {
  std::map<std::string, double> values;
  while (!rest.empty()) {
    const auto comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos)
      throw InputError(context + ": expected key=value, got '" + std::string(item) + "'");
    const std::string key(item.substr(0, eq));
    const std::string_view value_text = item.substr(eq + 1);
    if (std::find(info.keys.begin(), info.keys.end(), key) == info.keys.end()) {
      std::string list;
      for (const auto& k : info.keys) list += (list.empty() ? "" : ", ") + k;
      throw InputError(context + ": unknown key '" + key + "' (expected " + list + ")");
    }
    double value = 0.0;
    const auto [ptr, ec] =
        std::from_chars(value_text.data(), value_text.data() + value_text.size(), value);
    if (ec != std::errc() || ptr != value_text.data() + value_text.size() || !std::isfinite(value))
      throw InputError(context + ": " + key + " = '" + std::string(value_text) +
                       "' is not a finite number");
    if (values.count(key)) throw InputError(context + ": key '" + key + "' given twice");
    values[key] = value;
  }
  for (const auto& key : info.required)
    if (!values.count(key)) throw InputError(context + ": missing key '" + key + "'");
  return values;
}

void SetKey(Signal& s, const std::string& key, double value, const std::string& context) {
  if (key == "amplitude") {
    s.amplitude = value;
  } else if (key == "frequency") {
    s.frequency = value;
  } else if (key == "offset") {
    s.offset = value;
  } else if (key == "height") {
    s.height = value;
  } else if (key == "time") {
    s.step_time = value;
  } else if (key == "from") {
    s.from = value;
  } else if (key == "to") {
    s.to = value;
  } else if (key == "duration") {
    s.duration = value;
  } else if (key == "points") {
    // A whole number an int holds (Signal::Validate bounds it).
    if (value != std::floor(value) || std::abs(value) > std::numeric_limits<int>::max())
      throw InputError(context + ": points = " + FormatNumber(value) + " must be a whole number");
    s.points = static_cast<int>(value);
  }
}

}  // namespace

Signal ParseSignal(std::string_view text, std::string_view what) {
  const std::string context = std::string(what) + " '" + std::string(text) + "'";
  const auto colon = text.find(':');
  const std::string kind(text.substr(0, colon));
  Signal s;
  if (kind == "csv") {
    if (colon == std::string_view::npos || colon + 1 >= text.size())
      throw InputError(context + ": expected csv:PATH");
    s.kind = SignalKind::kCsv;
    s.csv_path = std::string(text.substr(colon + 1));
    return s;
  }
  const KindInfo& info = FindKind(kind, context);
  s.kind = info.kind;
  if (s.kind == SignalKind::kSweep) s.amplitude = 50e-6;  // the paper's reference amplitude
  const std::string_view rest =
      colon == std::string_view::npos ? std::string_view{} : text.substr(colon + 1);
  for (const auto& [key, value] : KeyValues(rest, info, context)) SetKey(s, key, value, context);
  s.Validate(what);
  return s;
}

std::vector<Signal> ExpandSweep(const Signal& sweep) {
  std::vector<Signal> sines;
  for (double f : sweep.frequencies()) {
    Signal s;
    s.kind = SignalKind::kSine;
    s.amplitude = sweep.amplitude;
    s.frequency = f;
    sines.push_back(s);
  }
  return sines;
}

double DefaultDuration(const Signal& signal) {
  if (signal.duration > 0.0) return signal.duration;
  if (signal.kind == SignalKind::kSine) return std::max(1.0, 10.0 / signal.frequency);
  if (signal.kind == SignalKind::kCsv && signal.samples) return signal.samples->end();
  return 1.0;
}

}  // namespace piezotune
