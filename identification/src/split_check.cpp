#include "piezotune/identification/split_check.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "piezotune/error.hpp"
#include "piezotune/io/json_util.hpp"

namespace piezotune::identification {

namespace {

// The two-sided 95 % point for `count` comparisons at once (Bonferroni): Phi(z) =
// 1 - 0.025/count, solved by bisection on Phi(z) = erfc(-z/sqrt 2)/2.
double BonferroniZ(int count) {
  const double target = 1.0 - 0.025 / std::max(count, 1);
  double lo = 0.0, hi = 10.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

const ParameterEstimate* Find(const IdentificationResult& r, const std::string& name) {
  for (const ParameterEstimate& e : r.estimates)
    if (e.record < 0 && e.name == name) return &e;
  return nullptr;
}

// The first half: the record cut at its middle. The second half: the whole record with
// residuals from the middle on, so the plant reaches the middle in the state the input
// before it left (a record is not at rest at its middle: a step still rings, a sine's
// hysteresis is mid-loop), and the two halves' residuals are disjoint.
Record Half(const Record& r, bool second) {
  const std::size_t mid = r.size() / 2;
  Record h = r;
  h.file = r.file + (second ? " (second half)" : " (first half)");
  if (second) {
    h.scored_from = mid;
  } else {
    h.t.resize(mid);
    h.u.resize(mid);
    h.y.resize(mid);
  }
  return h;
}

std::string Percent(double value) {
  char text[32];
  std::snprintf(text, sizeof text, value >= 10.0 ? "%.0f" : value >= 1.0 ? "%.1f" : "%.2g", value);
  return text;
}

}  // namespace

SplitCheck CheckSplit(std::span<const Record> fit, const IdentificationOptions& options,
                      const IdentificationResult& full) {
  if (fit.empty()) throw InputError("CheckSplit: no fitting records");
  std::vector<Record> halves[2];
  for (const Record& r : fit)
    for (int h = 0; h < 2; ++h) halves[h].push_back(Half(r, h == 1));
  IdentificationOptions o = options;
  o.initial = full.parameters;
  IdentificationResult result[2];
  for (int h = 0; h < 2; ++h) {
    try {
      result[h] = Identify(halves[h], {}, o);
    } catch (const InputError& e) {
      throw InputError(std::string("CheckSplit: the ") + (h ? "second" : "first") +
                       " halves cannot be fitted: " + e.what());
    }
  }
  SplitCheck check;
  check.first_delay = result[0].delay;
  check.second_delay = result[1].delay;
  std::vector<const ParameterEstimate*> compared;
  for (const ParameterEstimate& e : full.estimates)
    if (e.record < 0 && e.free && e.identifiable) compared.push_back(&e);
  check.z = BonferroniZ(static_cast<int>(compared.size()));
  for (const ParameterEstimate* e : compared) {
    SplitParameter p;
    p.name = e->name;
    p.unit = e->unit;
    p.full = e->value;
    const ParameterEstimate* a = Find(result[0], e->name);
    const ParameterEstimate* b = Find(result[1], e->name);
    if (!a || !b) continue;
    p.first = a->value;
    p.second = b->value;
    p.first_std_error = a->std_error;
    p.second_std_error = b->std_error;
    p.first_std_error_white = a->std_error_white;
    p.second_std_error_white = b->std_error_white;
    const double scale = std::abs(p.full);
    if (scale > 0.0) {
      p.spread_percent = 100.0 * std::abs(p.first - p.second) / scale;
      const double se = std::hypot(p.first_std_error, p.second_std_error);
      if (std::isfinite(se)) p.allowed_percent = 100.0 * check.z * se / scale;
    }
    // A half that cannot estimate the parameter (no standard error) is not a stable fit either.
    p.exceeds = !(p.spread_percent <= p.allowed_percent);
    if (p.exceeds)
      check.warnings.push_back(p.name + " moves " + Percent(p.spread_percent) +
                               " % between the halves of the records, " +
                               (std::isfinite(p.allowed_percent)
                                    ? "its interval allows " + Percent(p.allowed_percent) + " %"
                                    : std::string("and a half gives it no interval")) +
                               ": the model does not describe these records within its stated "
                               "uncertainty (check the delay, the "
                               "input's inter-sample behaviour, creep)");
    check.parameters.push_back(p);
  }
  if (check.first_delay != check.second_delay)
    check.warnings.push_back("the input delay moves from " + std::to_string(check.first_delay) +
                             " to " + std::to_string(check.second_delay) +
                             " samples between the halves of the records");
  return check;
}

nlohmann::json SplitCheckToJson(const SplitCheck& check) {
  nlohmann::json parameters = nlohmann::json::array();
  for (const SplitParameter& p : check.parameters)
    parameters.push_back({{"name", p.name},
                          {"unit", p.unit},
                          {"full", p.full},
                          {"first_half", p.first},
                          {"second_half", p.second},
                          {"first_half_std_error", NumberOrNull(p.first_std_error)},
                          {"second_half_std_error", NumberOrNull(p.second_std_error)},
                          {"first_half_std_error_white", NumberOrNull(p.first_std_error_white)},
                          {"second_half_std_error_white", NumberOrNull(p.second_std_error_white)},
                          {"spread_percent", NumberOrNull(p.spread_percent)},
                          {"allowed_percent", NumberOrNull(p.allowed_percent)},
                          {"exceeds", p.exceeds}});
  return {
      {"method",
       "the fit repeated on the first and the second half of every fitting record (the second "
       "half's "
       "residuals only, the plant carried into it by the input before); a parameter exceeds when "
       "|first - second| > z sqrt(se_first^2 + se_second^2), sandwich (HAC) standard errors, z the "
       "two-sided 95 % point Bonferroni-corrected for the parameters compared; std_error_white: "
       "sigma^2 (J'J)^-1, for comparison"},
      {"z", check.z},
      {"input_delay_samples", {check.first_delay, check.second_delay}},
      {"parameters", parameters},
      {"warnings", check.warnings}};
}

std::string FormatSplitCheck(const SplitCheck& check) {
  std::ostringstream out;
  char line[256];
  out << "\nsplit check: the fit on each half of the records (delay " << check.first_delay
      << " and " << check.second_delay << " samples), spread against z = " << Percent(check.z)
      << " x the standard error of the difference\n";
  std::snprintf(line, sizeof line, "  %-6s %12s %12s %9s %9s %12s %9s %9s %9s %9s\n", "", "full",
                "first half", "se", "se white", "second half", "se", "se white", "spread %",
                "allowed %");
  out << line;
  for (const SplitParameter& p : check.parameters) {
    std::snprintf(line, sizeof line,
                  "  %-6s %12.6g %12.6g %9.2g %9.2g %12.6g %9.2g %9.2g %9s %9s%s\n", p.name.c_str(),
                  p.full, p.first, p.first_std_error, p.first_std_error_white, p.second,
                  p.second_std_error, p.second_std_error_white,
                  std::isfinite(p.spread_percent) ? Percent(p.spread_percent).c_str() : "-",
                  std::isfinite(p.allowed_percent) ? Percent(p.allowed_percent).c_str() : "-",
                  p.exceeds ? "  MOVES" : "");
    out << line;
  }
  out << "  se: sandwich (HAC) standard error, allowing for correlated residuals; se white: "
         "assuming white "
         "residuals\n";
  out << (check.warnings.empty() ? "  stable: every parameter within what its interval allows\n"
                                 : "");
  return out.str();
}

}  // namespace piezotune::identification
