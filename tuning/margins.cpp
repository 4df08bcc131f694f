#include "piezotune/tuning/margins.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

#include "piezotune/error.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/io/units.hpp"
#include "piezotune/sim/measurement.hpp"
#include "piezotune/tuning/scenario_set.hpp"

namespace piezotune {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The stability search's stride on the delay grid: instability, once reached, persists.
constexpr int kDelayStabilityStride = 4;
constexpr double kNoiseStepOctaves = 0.25;  // the noise grid's step: a factor 2^(1/4)
constexpr double kGridRounding = 1e-9;      // of (top - 1) / step, so that a grid ends on its top

bool IsGain(MarginKind kind) {
  return kind == MarginKind::kGainLow || kind == MarginKind::kGainHigh;
}

// The largest scale of the spec's uncertainty that its bounds allow (0: it has none).
double MaxScale(const RobustnessSpec& r) {
  if (r.kind == RobustnessKind::kBox) return r.percent > 0.0 ? kMaxBoxPercent / r.percent : 0.0;
  if (r.kind == RobustnessKind::kCovariance) return kMaxCovarianceScale / r.scale;
  return 0.0;
}

}  // namespace

std::string ToString(MarginKind kind) {
  switch (kind) {
    case MarginKind::kDelay:
      return "delay";
    case MarginKind::kGainLow:
      return "gain_low";
    case MarginKind::kGainHigh:
      return "gain_high";
    case MarginKind::kUncertainty:
      return "uncertainty";
    case MarginKind::kNoise:
      return "noise";
  }
  return "?";
}

std::string UnitOf(MarginKind kind) {
  if (kind == MarginKind::kDelay) return "samples";
  if (IsGain(kind)) return "dB";
  if (kind == MarginKind::kNoise) return "m";
  return "";
}

int MarginGridPoints(const TuningSpec& spec, MarginKind kind) {
  switch (kind) {
    case MarginKind::kDelay:
      return kMaxMeasurementDelay - *std::max_element(spec.delays.begin(), spec.delays.end()) + 1;
    case MarginKind::kGainLow:
    case MarginKind::kGainHigh:
      return static_cast<int>(std::lround(kMaxGainDb / kGainStepDb)) + 1;
    case MarginKind::kUncertainty: {
      const double top = MaxScale(spec.robustness);
      return top < 1.0 ? 0
                       : static_cast<int>(std::floor((top - 1.0) / kScaleStep + kGridRounding)) + 1;
    }
    case MarginKind::kNoise:
      return kNoiseGridPoints;
  }
  return 0;
}

double MarginGridValue(const TuningSpec& spec, MarginKind kind, int i) {
  switch (kind) {
    case MarginKind::kDelay:
      return i;
    case MarginKind::kGainLow:
      return -i * kGainStepDb;
    case MarginKind::kGainHigh:
      return i * kGainStepDb;
    case MarginKind::kUncertainty:
      return 1.0 + i * kScaleStep;
    case MarginKind::kNoise: {
      const double sigma = spec.measurement.noise_std;
      if (i == 0) return sigma;
      return (sigma > 0.0 ? sigma : kNoiseGridFloor) * std::exp2(kNoiseStepOctaves * i);
    }
  }
  return kNaN;
}

int MarginStride(MarginKind kind) {
  if (kind == MarginKind::kDelay) return 1;
  if (IsGain(kind)) return kGainStride;
  if (kind == MarginKind::kUncertainty) return kScaleStride;
  return kNoiseStride;
}

TuningSpec MarginSetting(const TuningSpec& spec, MarginKind kind, int i) {
  TuningSpec s = spec;
  const double value = MarginGridValue(spec, kind, i);
  switch (kind) {
    case MarginKind::kDelay:
      for (int& d : s.delays) d += i;
      s.measurement.delay = s.delays.front();
      break;
    case MarginKind::kGainLow:
    case MarginKind::kGainHigh:
      s.actuator_gain = spec.actuator_gain * std::pow(10.0, value / 20.0);
      break;
    case MarginKind::kUncertainty:
      if (s.robustness.kind == RobustnessKind::kBox) s.robustness.percent *= value;
      if (s.robustness.kind == RobustnessKind::kCovariance) s.robustness.scale *= value;
      break;
    case MarginKind::kNoise:
      s.measurement.noise_std = value;
      break;
  }
  return s;
}

int FirstFailure(int n, int stride, const std::function<bool(int)>& passes) {
  if (n <= 0 || !passes(0)) return 0;
  int pass = 0;  // the last passing probe
  while (pass < n - 1) {
    const int probe = std::min(pass + std::max(stride, 1), n - 1);
    if (passes(probe)) {
      pass = probe;
      continue;
    }
    int fail = probe;
    while (fail - pass > 1) {
      const int mid = pass + (fail - pass) / 2;
      (passes(mid) ? pass : fail) = mid;
    }
    return fail;
  }
  return n;
}

TuningSpec OneColumnSpec(const TuningSpec& spec, const SpecColumn& column) {
  TuningSpec s = spec;
  s.columns = {column};
  return s;
}

MarginPoint EvaluateMarginPoint(const TuningSpec& setting, const ScenarioFactory& factory,
                                const SpecColumn& column, const GainSet& gains,
                                const Variant& variant, int threads, bool stability_only) {
  SpecColumn c = setting.column(column.name);
  // Stability reads the column's runs and the step test's, never the sweep.
  if (stability_only) c.requirements.min_bandwidth = c.requirements.max_peaking_db = std::nullopt;
  const ColumnAssessment a =
      AssessColumn(setting, factory, c, gains, variant, threads, AssessmentScope::kVerdict);
  MarginPoint p;
  p.meets = a.meets;
  p.runs = a.runs;
  p.samples = a.samples;
  const int diverged =
      a.reference.diverged + (c.reference.kind == SignalKind::kStep ? 0 : a.step.diverged);
  p.stable = diverged == 0 && !(a.reference.worst_error_percent > kUnstableErrorPercent);
  if (diverged > 0)
    p.instability = {"diverged_runs", a.reference.diverged > 0 ? a.worst_plant : a.step_worst_plant,
                     static_cast<double>(diverged), 0.0};
  else if (!p.stable)
    p.instability = {"max_error_percent", a.worst_plant, a.reference.worst_error_percent,
                     kUnstableErrorPercent};
  if (p.meets) return p;
  if (diverged > 0) {
    p.failure = p.instability;
    return p;
  }
  const RequirementCheck* worst = nullptr;
  for (const RequirementCheck& check : a.checks)
    if (!check.met && (!worst || check.ratio() > worst->ratio())) worst = &check;
  if (!worst)  // no run at all: every plant of the set is above U and excluded
    p.failure = {"runs", "every plant (all above U, excluded)"};
  else
    p.failure = {worst->name, worst->worst_plant, worst->achieved, worst->required};
  return p;
}

const Margin& ColumnMargins::of(MarginKind kind) const {
  for (const Margin& m : margins)
    if (m.kind == kind) return m;
  throw std::logic_error("ColumnMargins::of: no margin " + ToString(kind));
}

double ColumnMargins::gain_margin_db() const {
  return std::min(-of(MarginKind::kGainLow).margin, of(MarginKind::kGainHigh).margin);
}

namespace {

// One column's grid points, each evaluated at most once: in full (`meets`), or, for a
// point only the stability search asks about, without the sweep. Point 0 of every grid is
// the spec's own setting, judged once for all of them. The delay, gain and noise grids keep
// the spec's robust set and its bounds (WithSetting); the uncertainty's builds its own.
class MarginEvaluator {
 public:
  MarginEvaluator(const TuningSpec& spec, const ModelFile& model, const std::string& model_file,
                  const SpecColumn& column, const GainSet& gains, const Variant& variant,
                  int threads, ColumnMargins& out)
      : spec_(spec),
        model_(model),
        model_file_(model_file),
        column_(column),
        gains_(gains),
        variant_(variant),
        threads_(threads),
        base_(OneColumnSpec(spec, column), model, model_file, threads),
        out_(out) {}

  void Start(MarginKind kind) {
    kind_ = kind;
    full_.clear();
    stability_.clear();
    if (own_) full_.emplace(0, *own_);
  }
  const MarginPoint& Full(int i) { return Get(full_, i, false); }
  const MarginPoint& ForStability(int i) {
    if (auto it = full_.find(i); it != full_.end()) return it->second;
    return Get(stability_, i, true);
  }
  int evaluations = 0;

 private:
  const MarginPoint& Get(std::map<int, MarginPoint>& cache, int i, bool stability_only) {
    if (auto it = cache.find(i); it != cache.end()) return it->second;
    const TuningSpec setting = MarginSetting(spec_, kind_, i);
    const MarginPoint p =
        kind_ == MarginKind::kUncertainty && i > 0
            ? EvaluateMarginPoint(
                  setting,
                  ScenarioFactory(OneColumnSpec(setting, column_), model_, model_file_, threads_),
                  column_, gains_, variant_, threads_, stability_only)
            : EvaluateMarginPoint(setting, base_.WithSetting(setting), column_, gains_, variant_,
                                  threads_, stability_only);
    ++evaluations;
    out_.runs += p.runs;
    out_.samples += p.samples;
    if (i == 0 && !stability_only) own_ = p;
    return cache.emplace(i, p).first->second;
  }

  const TuningSpec& spec_;
  const ModelFile& model_;
  const std::string& model_file_;
  const SpecColumn& column_;
  const GainSet& gains_;
  const Variant& variant_;
  const int threads_;
  const ScenarioFactory base_;
  ColumnMargins& out_;
  MarginKind kind_ = MarginKind::kDelay;
  std::optional<MarginPoint> own_;
  std::map<int, MarginPoint> full_, stability_;
};

}  // namespace

ColumnMargins ComputeMargins(const TuningSpec& spec, const ModelFile& model,
                             const std::string& model_file, const SpecColumn& column,
                             const GainSet& gains, const Variant& variant, int threads) {
  const auto start = std::chrono::steady_clock::now();
  ColumnMargins out;
  out.column = column.name;
  out.noise_std = spec.measurement.noise_std;
  out.actuator_gain = spec.actuator_gain;
  MarginEvaluator grid(spec, model, model_file, column, gains, variant, threads, out);
  for (const MarginKind kind : kMarginKinds) {
    Margin m;
    m.kind = kind;
    const int n = MarginGridPoints(spec, kind);
    m.applies = n > 0;
    if (!m.applies) {
      out.margins.push_back(m);
      continue;
    }
    grid.Start(kind);
    const int evaluations_before = grid.evaluations;
    auto value = [&](int i) { return MarginGridValue(spec, kind, i); };
    const int f = FirstFailure(n, MarginStride(kind), [&](int i) { return grid.Full(i).meets; });
    if (f < n) {
      m.failure = value(f);
      m.limit = grid.Full(f).failure;
    }
    if (f > 0) m.margin = value(f - 1);
    m.beyond_grid = f == n;
    if (n > 1) {
      const int next = std::clamp(f, 1, n - 1);
      m.step = std::abs(value(next) - value(next - 1));
    }
    if (kind == MarginKind::kDelay || IsGain(kind)) {
      m.stability_searched = true;
      const int stride = kind == MarginKind::kDelay ? kDelayStabilityStride : MarginStride(kind);
      const int g = FirstFailure(n, stride, [&](int i) { return grid.ForStability(i).stable; });
      if (g < n) {
        m.unstable = value(g);
        m.unstable_cause = grid.ForStability(g).instability;
      }
    }
    m.evaluations = grid.evaluations - evaluations_before;
    out.margins.push_back(m);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::vector<RequirementCheck> MarginChecks(const ColumnRequirements& q, const ColumnMargins& m) {
  std::vector<RequirementCheck> checks;
  auto add = [&](const char* name, const std::optional<double>& required, double achieved,
                 const Margin& limiting) {
    if (!required) return;
    RequirementCheck c{name, *required, achieved, false};
    c.met = !std::isnan(achieved) && achieved >= *required;
    c.worst_plant = limiting.limit.plant;
    checks.push_back(c);
  };
  add("min_delay_margin_samples", q.min_delay_margin_samples, m.of(MarginKind::kDelay).margin,
      m.of(MarginKind::kDelay));
  const Margin& low = m.of(MarginKind::kGainLow);
  const Margin& high = m.of(MarginKind::kGainHigh);
  add("min_gain_margin_db", q.min_gain_margin_db, m.gain_margin_db(),
      std::isnan(high.margin) || -low.margin < high.margin ? low : high);
  add("min_uncertainty_scale", q.min_uncertainty_scale, m.of(MarginKind::kUncertainty).margin,
      m.of(MarginKind::kUncertainty));
  add("min_noise_std", q.min_noise_std, m.of(MarginKind::kNoise).margin, m.of(MarginKind::kNoise));
  return checks;
}

namespace {

nlohmann::json CauseToJson(const MarginCause& p) {
  return {{"requirement", p.requirement},
          {"plant", p.plant},
          {"achieved", NumberOrNull(p.achieved)},
          {"required", NumberOrNull(p.required)}};
}

}  // namespace

nlohmann::json MarginsToJson(const ColumnMargins& margins) {
  nlohmann::json out = {{"definition",
                         "docs/robust-tuning.md#margins: the last grid point before the first at "
                         "which the column fails a requirement of its row; null: fails at the "
                         "spec's own setting"},
                        {"runs", margins.runs},
                        {"samples", margins.samples},
                        {"spec_noise_std", margins.noise_std},
                        {"spec_actuator_gain", margins.actuator_gain}};
  for (const Margin& m : margins.margins) {
    nlohmann::json j = {{"applies", m.applies}, {"unit", UnitOf(m.kind)}};
    if (m.applies) {
      j["margin"] = NumberOrNull(m.margin);
      j["first_failure"] = NumberOrNull(m.failure);
      j["beyond_grid"] = m.beyond_grid;
      j["resolution"] = m.step;
      j["stride"] = MarginStride(m.kind);
      j["evaluations"] = m.evaluations;
      if (!std::isnan(m.failure)) j["limited_by"] = CauseToJson(m.limit);
      if (IsGain(m.kind)) j["margin_factor"] = NumberOrNull(std::pow(10.0, m.margin / 20.0));
      if (m.stability_searched) {
        j["unstable"] = NumberOrNull(m.unstable);
        if (!std::isnan(m.unstable)) j["unstable_at"] = CauseToJson(m.unstable_cause);
      }
    }
    out[ToString(m.kind)] = j;
  }
  return out;
}

}  // namespace piezotune

namespace piezotune {

namespace {

std::string Num(double v, const char* format = "%.4g") {
  if (std::isnan(v)) return "n/a";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

// "at +2 samples: max_error_percent 2.63 (required 2) at corner ..., delay 1"
std::string FailText(MarginKind kind, double at, const MarginCause& p) {
  return "at " + MarginValueText(kind, at) + ": " + MarginCauseText(p);
}

std::string OneSide(const Margin& m) {
  if (!m.applies) return "n/a (the robust set has no uncertainty to scale)";
  std::string text = std::isnan(m.margin) ? "none: fails at the spec's own setting"
                                          : MarginValueText(m.kind, m.margin);
  if (m.beyond_grid) text += " or more (every grid point passes)";
  if (!std::isnan(m.failure)) text += "; fails " + FailText(m.kind, m.failure, m.limit);
  if (m.stability_searched)
    text += std::isnan(m.unstable) ? "; stable over the grid"
                                   : "; unstable " + FailText(m.kind, m.unstable, m.unstable_cause);
  return text;
}

}  // namespace

std::string MarginValueText(MarginKind kind, double v) {
  if (std::isnan(v)) return "n/a";
  if (kind == MarginKind::kDelay)
    return (v == 0.0 ? "0" : "+" + Num(v, "%.0f")) + (v == 1.0 ? " sample" : " samples");
  if (IsGain(kind)) return v == 0.0 ? "0 dB" : Num(v, "%+.1f") + " dB";
  if (kind == MarginKind::kUncertainty) return "x" + Num(v, "%.2f");
  return Num(v * 1e9, "%.4g") + " nm";
}

std::string MarginCauseText(const MarginCause& p) {
  std::string text = p.requirement;
  if (!std::isnan(p.achieved)) text += " " + Num(p.achieved);
  if (!std::isnan(p.required)) text += " (required " + Num(p.required) + ")";
  if (!p.plant.empty()) text += " at " + p.plant;
  return text;
}

std::string MarginsText(const ColumnMargins& margins) {
  std::string out = margins.column + " margins (docs/robust-tuning.md#margins; " +
                    std::to_string(margins.runs) + " runs):\n";
  for (const Margin& m : margins.margins) {
    char name[32];
    std::snprintf(name, sizeof name, "  %-12s ", ToString(m.kind).c_str());
    out += name + OneSide(m);
    if (IsGain(m.kind) && !std::isnan(m.margin))
      out += " (k x" + Num(margins.actuator_gain * std::pow(10.0, m.margin / 20.0), "%.3f") + ")";
    if (m.kind == MarginKind::kNoise && !std::isnan(m.margin) && margins.noise_std > 0)
      out += " (x" + Num(m.margin / margins.noise_std, "%.3g") + " the spec's " +
             FormatQuantity(margins.noise_std, Quantity::kLength) + ")";
    out += "\n";
  }
  return out;
}

}  // namespace piezotune
