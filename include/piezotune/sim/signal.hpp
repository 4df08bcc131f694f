#pragma once
// Time signals: references xd(t) [m] for the closed loop and voltage experiments u(t)
// [V] for open-loop runs share one type. Derivatives are exact (analytic for sine,
// step, chirp and multisine; of the interpolating natural cubic spline for csv).
//
// Text form (command line and spec files), keys in SI units:
//   sine:amplitude=50e-6,frequency=10[,offset=0][,duration=S]    zero initial phase
//   step:height=50e-6[,time=0][,duration=S]
//   sweep:from=1,to=1000,points=30[,amplitude=50e-6]     log-spaced sines, one run each
//   multisine:amplitude=A,from=F0,to=F1,points=N[,offset=0][,duration=S]  Schroeder phases
//   chirp:amplitude=A,from=F0,to=F1,duration=S[,offset=0]    linear frequency sweep
//   csv:PATH                                             a recorded xd(t), loaded by the app

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "piezotune/model/fields.hpp"

namespace piezotune {

struct SignalSample {
  double value = 0.0, rate = 0.0, acceleration = 0.0;  // s(t), s'(t), s''(t)
};

// Natural cubic spline through (t_i, s_i), t strictly increasing; constant outside.
class CubicSpline {
 public:
  CubicSpline(std::vector<double> t, std::vector<double> s);
  SignalSample Evaluate(double t) const;
  double start() const { return t_.front(); }
  double end() const { return t_.back(); }
  double max_abs() const;

 private:
  std::vector<double> t_, s_, second_;  // second_: spline second derivatives at the knots
};

inline constexpr int kMaxSignalPoints = 10000;  // frequencies of a sweep or multisine

enum class SignalKind { kSine, kStep, kSweep, kMultisine, kChirp, kCsv };

struct Signal {
  SignalKind kind = SignalKind::kSine;
  double amplitude = 0.0;       // sine/multisine/chirp/sweep amplitude [unit of the signal]
  double frequency = 0.0;       // sine frequency [Hz]
  double offset = 0.0;          // added to sine, multisine, chirp [unit]
  double height = 0.0;          // step height [unit]
  double step_time = 0.0;       // step instant [s]
  double from = 0.0, to = 0.0;  // sweep/multisine/chirp frequency range [Hz]
  int points = 0;               // sweep/multisine number of frequencies
  double duration = 0.0;        // optional run length carried by the text [s], 0 = unset
  std::string csv_path;         // csv: file, loaded by the caller into `samples`
  std::shared_ptr<const CubicSpline> samples;

  // Not valid for kSweep, which is a set of sines (ExpandSweep).
  SignalSample Evaluate(double t) const;
  bool periodic() const { return kind == SignalKind::kSine; }
  double period() const { return kind == SignalKind::kSine ? 1.0 / frequency : 0.0; }
  // Scale for percentages: sine/multisine/chirp amplitude, step height, csv peak.
  double scale() const;
  // Peak |s'| (sine: 2*pi*f*amplitude), 0 where not defined.
  double peak_rate() const;
  // The highest frequency the signal holds [Hz]: a sine's, the top of a sweep, multisine or
  // chirp; 0 for a step and a csv record.
  double highest_frequency() const;
  // Frequencies of a sweep or multisine, log spaced from `from` to `to`.
  std::vector<double> frequencies() const;
  std::string ToString() const;
  void Validate(std::string_view what) const;  // throws InputError
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, Signal>&&...) void VisitFields(F&& f, P&... p) {
  f("kind", p.kind...);
  f("amplitude", p.amplitude...);
  f("frequency", p.frequency...);
  f("offset", p.offset...);
  f("height", p.height...);
  f("step_time", p.step_time...);
  f("from", p.from...);
  f("to", p.to...);
  f("points", p.points...);
  f("duration", p.duration...);
  f("csv_path", p.csv_path...);
  f("samples", p.samples...);
}

// A signal sampled every `sample_time` s holds no frequency at or above the Nyquist
// frequency 1/(2 sample_time): throws InputError::Field(field, the signal's text, "frequencies
// < 2500 Hz, the Nyquist frequency 1/(2 Ts) at Ts = 0.0002 s") otherwise.
void RequireBelowNyquist(const Signal& signal, double sample_time, std::string_view field);

// Parses the text form above. `what` names the source in messages ("--reference").
// Throws InputError: "--reference 'sine:freq=1': unknown key 'freq' (...)".
Signal ParseSignal(std::string_view text, std::string_view what);

// One sine per frequency of a sweep, each with the sweep's amplitude.
std::vector<Signal> ExpandSweep(const Signal& sweep);

// The default run length for a reference: max(1 s, 10 periods) for a sine, the
// signal's own duration if it has one, else 1 s (csv: the record's length).
double DefaultDuration(const Signal& signal);

}  // namespace piezotune
