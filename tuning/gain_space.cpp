#include "piezotune/tuning/gain_space.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/model/constraint.hpp"

namespace piezotune {

namespace {

void AddDimension(const std::string& name, const Range& range, std::vector<std::string>& names,
                  std::vector<double>& lower, std::vector<double>& upper) {
  auto ok = [](double v) { return std::isfinite(v) && v > 0.0; };
  detail::Require(ok(range.lower), "GainBounds::" + name + ".lower", range.lower, "finite and > 0");
  detail::Require(ok(range.upper) && range.upper >= range.lower, "GainBounds::" + name + ".upper",
                  range.upper, "finite and >= lower");
  names.push_back("log10_" + name);
  lower.push_back(std::log10(range.lower));
  upper.push_back(std::log10(range.upper));
}

}  // namespace

GainSpace::GainSpace(const GainBounds& b, int harmonics)
    : tied_lambdas_(b.lambda1_equals_lambda2),
      has_theta_(b.theta_max.has_value()),
      harmonics_(harmonics) {
  detail::Require(harmonics >= 0 && harmonics <= kMaxHarmonics, "GainSpace::harmonics", harmonics,
                  "0 <= harmonics <= kMaxHarmonics");
  AddDimension("beta", b.beta, names_, lower_, upper_);
  AddDimension("alpha", b.alpha, names_, lower_, upper_);
  AddDimension("lambda1", b.lambda1, names_, lower_, upper_);
  if (!tied_lambdas_) AddDimension("lambda2", b.lambda2, names_, lower_, upper_);
  AddDimension("gamma", b.gamma, names_, lower_, upper_);
  if (has_theta_) AddDimension("theta_max", *b.theta_max, names_, lower_, upper_);
  if (harmonics_ == 0) return;
  AddDimension("harmonic_gain", b.harmonic_gain_or_default(), names_, lower_, upper_);
  const Range phase = b.harmonic_phase_or_default();
  for (int i = 1; i <= harmonics_; ++i) {
    names_.push_back("harmonic_phase" + std::to_string(i));
    lower_.push_back(phase.lower);
    upper_.push_back(phase.upper);
  }
}

std::vector<double> GainSpace::center() const {
  std::vector<double> c(lower_.size());
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = 0.5 * (lower_[i] + upper_[i]);
  return c;
}

GainSet GainSpace::ToGains(const std::vector<double>& x) const {
  if (x.size() != lower_.size())
    throw InputError("GainSpace::ToGains: expected " + std::to_string(lower_.size()) +
                     " coordinates, got " + std::to_string(x.size()));
  std::size_t i = 0;
  auto next = [&] { return std::pow(10.0, x[i++]); };
  GainSet g;
  g.beta = next();
  g.alpha = next();
  g.lambda1 = next();
  g.lambda2 = tied_lambdas_ ? g.lambda1 : next();
  g.gamma = next();
  if (has_theta_) g.theta_max = next();
  if (harmonics_ > 0) {
    g.harmonic_gain = next();
    for (int h = 0; h < harmonics_; ++h) g.harmonic_phase.push_back(x[i++]);
  }
  return g;
}

std::vector<double> GainSpace::FromGains(const GainSet& g) const {
  std::vector<double> x;
  auto push = [&](double v) {
    const std::size_t i = x.size();
    const double l = v > 0.0 && std::isfinite(v) ? std::log10(v) : upper_[i];
    x.push_back(std::clamp(l, lower_[i], upper_[i]));
  };
  push(g.beta);
  push(g.alpha);
  push(g.lambda1);
  if (!tied_lambdas_) push(g.lambda2);
  push(g.gamma > 0.0 ? g.gamma : std::pow(10.0, lower_[x.size()]));
  if (has_theta_) push(g.theta_max);
  if (harmonics_ == 0) return x;
  // A gain set without the term starts it at the bottom of its gain range (nearly off)
  // and each phase at the middle of its range.
  push(g.harmonic_gain > 0.0 ? g.harmonic_gain : std::pow(10.0, lower_[x.size()]));
  for (int h = 0; h < harmonics_; ++h) {
    const std::size_t i = x.size();
    const double phase = static_cast<std::size_t>(h) < g.harmonic_phase.size()
                             ? g.harmonic_phase[static_cast<std::size_t>(h)]
                             : 0.5 * (lower_[i] + upper_[i]);
    x.push_back(std::clamp(phase, lower_[i], upper_[i]));
  }
  return x;
}

}  // namespace piezotune
