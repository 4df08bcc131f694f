#include "piezotune/tuning/tune_summary.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <ostream>
#include <sstream>

#include "piezotune/io/gain_table.hpp"
#include "piezotune/tuning/assessment.hpp"

namespace piezotune {

std::string FixedText(double v, int digits) {
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

std::string RequirementText(double v) {
  if (!std::isfinite(v)) return FixedText(v, 0);
  char text[32];
  std::snprintf(text, sizeof text, "%.*g", kRequirementDigits, v);
  return text;
}

namespace {

std::string Sci(double v) {
  if (!std::isfinite(v)) return FixedText(v, 0);
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

std::string BandwidthText(const ColumnAssessment& a, const Signal& sweep) {
  if (std::isinf(a.bandwidth)) return ">" + FixedText(sweep.to, 0);
  return FixedText(a.bandwidth, 1);
}

void PrintHeader(std::ostream& out) {
  char line[256];
  std::snprintf(line, sizeof line,
                "  %-8s %-9s %-9s %-9s %-9s %-9s %11s %9s %11s %11s %10s %12s  %s\n", "column",
                "beta", "alpha", "lambda1", "lambda2", "gamma", "error %", "max|u| V",
                "settling ms", "overshoot %", "step|u| V", "bandwidth Hz", "meets");
  out << line;
}

void PrintRow(std::ostream& out, const TuningSpec& spec, const ColumnAssessment& a) {
  const SpecColumn& c = spec.column(a.name);
  std::string error = FixedText(a.reference.worst_error_percent, 3);
  if (c.requirements.max_error_percent)
    error += "/" + RequirementText(*c.requirements.max_error_percent);
  std::string settling = FixedText(1e3 * a.step.worst_settling_time, 2);
  if (c.requirements.settling_time)
    settling += "/" + RequirementText(1e3 * *c.requirements.settling_time);
  std::string overshoot = FixedText(a.step.worst_overshoot_percent, 1);
  if (c.requirements.max_overshoot_percent)
    overshoot += "/" + RequirementText(*c.requirements.max_overshoot_percent);
  std::string bandwidth = BandwidthText(a, spec.sweep);
  if (c.requirements.min_bandwidth)
    bandwidth += "/" + RequirementText(*c.requirements.min_bandwidth);
  std::string failed = a.reference.finite() && a.step.diverged == 0 ? "" : "diverged";
  for (const RequirementCheck& check : a.checks)
    if (!check.met) failed += (failed.empty() ? "" : ",") + check.name;
  char line[320];
  std::snprintf(
      line, sizeof line, "  %-8s %-9s %-9s %-9s %-9s %-9s %11s %9s %11s %11s %10s %12s  %s\n",
      a.name.c_str(), Sci(a.gains.beta).c_str(), Sci(a.gains.alpha).c_str(),
      Sci(a.gains.lambda1).c_str(), Sci(a.gains.lambda2).c_str(), Sci(a.gains.gamma).c_str(),
      error.c_str(), FixedText(a.reference.max_abs_u_cmd, 2).c_str(), settling.c_str(),
      overshoot.c_str(), Sci(a.step.max_abs_u_cmd).c_str(), bandwidth.c_str(),
      a.meets ? "yes" : ("no: " + failed).c_str());
  out << line;
}

// "10.00" for +-10 V, "[0.00, 10.00]" for a range (FixedText digits).
std::string RangeText(const VoltageRange& u, int digits) {
  if (u.symmetric()) return FixedText(u.max, digits);
  return "[" + FixedText(u.min, digits) + ", " + FixedText(u.max, digits) + "]";
}

// Per column: the feasibility bound (no controller needs less) and the worst plant found.
void PrintRobustness(std::ostream& out, const TuningSpec& spec, const VariantOutcome& winner) {
  out << "\nfeasibility bound (peak |u| of the plant's exact inverse) and worst case found:\n";
  for (std::size_t c = 0; c < winner.assessments.size(); ++c) {
    const ColumnAssessment& a = winner.assessments[c];
    out << "  " << a.name << ": bound " << FixedText(a.nominal_bound, 2) << " V nominal, "
        << FixedText(a.worst_bound.bound, 2) << " V worst (" << a.worst_bound.plant << ")";
    if (!spec.saturation.symmetric())
      out << ", which needs "
          << RangeText({a.worst_bound.min_voltage, a.worst_bound.max_voltage}, 2) << " V";
    if (!a.infeasible.empty())
      out << "; " << a.infeasible.size() << " plant" << (a.infeasible.size() == 1 ? "" : "s")
          << " above U = " << RangeText(spec.saturation, 2) << " V "
          << (a.excluded ? "excluded" : "NOT excluded");
    out << "\n    worst error at " << a.worst_plant;
    for (const ColumnOutcome& o : winner.columns) {
      if (o.name != a.name) continue;
      out << "; analysis: " << o.analysis.rounds << " round" << (o.analysis.rounds == 1 ? "" : "s")
          << ", " << o.analysis.search_evaluations << " box-search plants, active set "
          << o.analysis.active_plants << " plants";
      if (!o.analysis.worst_plant.empty()) out << ", worst plant found: " << o.analysis.worst_plant;
      if (o.agreement.starts > 0) out << "\n    search: " << AgreementText(o.agreement);
    }
    const SpecColumn& sc = spec.column(a.name);
    const std::string tracking =
        TrackingText(a.reference.worst_error_percent, a.misalignment_floor, a.error_convergence,
                     sc.requirements.max_error_percent.value_or(kNotMeasured));
    if (!tracking.empty()) out << "\n    tracking: " << tracking;
    for (const RequirementCheck& check : a.checks)
      if (check.name == "max_sensitivity_db")
        out << "\n    sensitivity: peak |S| " << FixedText(check.achieved, 2)
            << " dB (required <= " << RequirementText(check.required) << " dB"
            << (check.met ? "" : ": MISSED") << ") at " << check.worst_plant;
    out << "\n";
  }
}

}  // namespace

std::string AgreementText(const SearchAgreement& a) {
  std::ostringstream s;
  s << a.agreeing << " of " << a.starts << " starts agree within " << 100.0 * kAgreementTolerance
    << "% (cost ";
  if (a.feasible == 0)
    s << "none feasible";
  else
    s << Sci(a.best_cost) << " best, " << Sci(a.worst_cost) << " worst of " << a.feasible
      << " feasible";
  s << ")";
  if (a.warn()) s << "; WARNING: " << a.warning();
  return s.str();
}

std::string TrackingText(double worst, double floor, double convergence, double required) {
  std::ostringstream s;
  s << std::setprecision(3);
  if (!std::isnan(floor))
    s << "worst " << worst << " % against a misalignment floor of " << floor
      << " % (the compensated delay's "
      << "largest |d - d_c| at the reference's frequency)";
  if (!std::isnan(convergence)) {
    if (!s.str().empty()) s << "; ";
    s << "within " << RequirementText(required) << " % ";
    if (std::isinf(convergence))
      s << "NOT reached by every run";
    else if (convergence == 0.0)
      s << "from the first sample in every run";
    else
      s << "after " << convergence << " s in every run";
  }
  return s.str();
}

std::string RobustSetText(const TuningSpec& spec, const ScenarioFactory& factory) {
  std::ostringstream s;
  const RobustnessSpec& r = spec.robustness;
  s << factory.plants().size() << " plant" << (factory.plants().size() == 1 ? "" : "s");
  if (r.kind == RobustnessKind::kBox) {
    s << " (" << (r.include_nominal ? "nominal, " : "");
    if (r.corners) s << "the " << (std::size_t{1} << r.parameters.size()) << " corners and ";
    s << r.samples << " draws of the +-" << r.percent << "% box)";
  }
  if (r.kind == RobustnessKind::kCovariance) s << " (covariance draws at " << r.scale << " sigma)";
  s << " x delay" << (factory.delays().size() == 1 ? " " : "s {");
  for (std::size_t i = 0; i < factory.delays().size(); ++i)
    s << (i ? ", " : "") << factory.delays()[i];
  s << (factory.delays().size() == 1 ? "" : "}") << " samples x " << factory.noise_seeds()
    << " noise seed" << (factory.noise_seeds() == 1 ? "" : "s");
  return s.str();
}

std::string VariantText(const Variant& v) {
  return ToString(v.control_law) + ", n=" + ToString(v.nominal_term) +
         (v.hysteresis_feedforward ? ", hysteresis ff" : "") + ", observer " +
         ToString(v.observer_model) + ", " + ToString(v.discretization) +
         " N=" + std::to_string(v.substeps);
}

void PrintTuneSummary(std::ostream& out, const TuningSpec& spec, const ModelFile& model,
                      const std::string& spec_path, const std::string& model_path,
                      const TuneResult& result, const TuneSummaryOptions& o) {
  const ScenarioFactory factory(spec, model, model_path);
  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  out << "piezotune tune: " << spec_path << " on " << model_path
      << (o.interrupted ? " (INTERRUPTED)" : "") << "\n";
  out << "setting: Ts = " << spec.sample_time << " s, U = " << spec.saturation.text()
      << " V, quantisation " << spec.measurement.quantization << " m, noise "
      << spec.measurement.noise_std << " m; robust set: " << RobustSetText(spec, factory)
      << "; seed " << spec.seed;
  if (spec.search_seed) out << ", search seed " << *spec.search_seed;
  out << "\n";
  if (!o.delay_source.empty())
    out << "measurement delay: " << o.delay_source << " (the spec gives none)\n";
  for (const std::string& line : spec.defaults_applied) out << line << "\n";
  out << "numbers: worst case over the robust set; error = steady-state max |x - xd| in % of the "
         "reference scale; settling (2%) and overshoot: of a step column's own reference, of "
      << spec.step_test.ToString() << " for the others; bandwidth = -3 dB of "
      << spec.sweep.ToString() << "; a/b = achieved/required\n";
  if (result.variants.size() > 1) {
    out << "\nvariants searched (score = worst achieved/required ratio over the error, settling "
           "and bandwidth "
           "requirements, <= 1 meets them):\n";
    for (std::size_t v = 0; v < result.variants.size(); ++v) {
      const VariantOutcome& vo = result.variants[v];
      const auto meeting = std::count_if(vo.assessments.begin(), vo.assessments.end(),
                                         [](const ColumnAssessment& a) { return a.meets; });
      out << (static_cast<int>(v) == result.winner ? "  * " : "    ") << VariantText(vo.variant)
          << ": score " << Sci(vo.score) << (vo.feasible ? "" : " (infeasible)") << ", " << meeting
          << "/" << spec.columns.size() << " columns meet; error %";
      for (const ColumnAssessment& a : vo.assessments)
        out << " " << a.name << " " << FixedText(a.reference.worst_error_percent, 3);
      out << "\n";
    }
  }
  out << "\ntuned (" << VariantText(winner.variant) << "):\n";
  PrintHeader(out);
  for (const ColumnAssessment& a : winner.assessments) PrintRow(out, spec, a);
  PrintRobustness(out, spec, winner);
  for (const ColumnMargins& m : winner.margins) out << "\n" << MarginsText(m);
  for (const ColumnOutcome& c : winner.columns)
    if (!c.margin_repair.empty())
      out << "margin repair " << c.name << ": " << c.margin_repair << "\n";

  if (spec.baseline) {
    const GainTable baseline = ReadBaseline(spec);
    const Variant variant = spec.baseline->use_spec_variant ? spec.variant : baseline.variant;
    out << "\nbaseline " << spec.baseline->file.string() << " (" << VariantText(variant)
        << ", in this spec's setting):\n";
    PrintHeader(out);
    for (const SpecColumn& c : spec.columns) {
      for (const GainColumn& b : baseline.columns) {
        if (b.name != c.name) continue;
        PrintRow(out, spec, AssessColumn(spec, factory, c, b.gains, variant, o.threads));
      }
    }
  }
}

namespace {

// "keep max |u_cmd| <= 10 V over the robust set (requirements.max_abs_u; least violating:
// 12.34 V)" for the constraint `c` of column `name`.
std::string ConstraintText(const TuningSpec& spec, const ConstraintCheck& c,
                           const AggregateMetrics& m) {
  const std::string over = " over the robust set (";
  switch (c.kind) {
    case ConstraintCheck::Kind::kMaxAbsU:
      return "keep max |u_cmd| <= " + RequirementText(c.limit) + " V" + over +
             "requirements.max_abs_u; least violating: " + FixedText(c.achieved, 2) + " V)";
    case ConstraintCheck::Kind::kURange:
      return "keep u_cmd in " + spec.u_range.text() + " V" + over +
             "requirements.u_range; least violating: u_cmd in [" + FixedText(m.min_u_cmd, 2) +
             ", " + FixedText(m.max_u_cmd, 2) + "] V)";
    case ConstraintCheck::Kind::kOvershoot:
      return "keep the overshoot <= " + RequirementText(c.limit) + " %" + over +
             "max_overshoot_percent; least violating: " + FixedText(c.achieved, 2) + " %)";
  }
  return "";
}

}  // namespace

std::string ColumnWithoutGainsText(const TuningSpec& spec, const ColumnOutcome& column,
                                   bool interrupted) {
  if (interrupted)
    return "interrupted: column " + column.name + ": no feasible gains yet (" +
           std::to_string(column.evaluations) + " evaluations)";
  if (!column.margin_failure.empty())
    return "infeasible: column " + column.name + ": misses a required margin, " +
           column.margin_failure + " (" + column.margin_repair + ")";
  const std::string head = "infeasible: column " + column.name + ": no gains found that ";
  if (column.evaluations == 0) return "infeasible: column " + column.name + ": no gains evaluated";
  const AggregateMetrics& m = column.best.metrics;
  if (m.diverged > 0)
    return head + "keep every run bounded over the robust set (least violating: " +
           std::to_string(m.diverged) + " of " + std::to_string(m.runs) + " runs diverged)";
  const std::vector<ConstraintCheck> checks =
      CheckConstraints(m, ConstraintsOfColumn(spec, spec.column(column.name)));
  const auto binding = std::max_element(
      checks.begin(), checks.end(),
      [](const ConstraintCheck& a, const ConstraintCheck& b) { return a.violation < b.violation; });
  if (binding->violation <= 0.0)
    return head + "keep the nominal bandwidth sweep bounded (least violating: the sweep diverged)";
  return head + ConstraintText(spec, *binding, m);
}

void PrintTuneTiming(std::ostream& out, const TuneResult& result) {
  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  const double evals_per_second =
      result.wall_seconds > 0 ? result.evaluations / result.wall_seconds : 0.0;
  const double share =
      result.column_seconds > 0 ? result.batch_seconds / result.column_seconds : 0.0;
  char line[512];
  std::snprintf(line, sizeof line,
                "\ntiming: wall %.2f s (assessment %.2f s), %d evaluations, %.1f evaluations/s, "
                "%.1f Msamples simulated (%.1f Msamples/s), %.1f%% of the optimisers' thread time "
                "inside RunBatch\n",
                result.wall_seconds, result.assessment_seconds, result.evaluations,
                evals_per_second, 1e-6 * static_cast<double>(result.samples),
                result.wall_seconds > 0
                    ? 1e-6 * static_cast<double>(result.samples) / result.wall_seconds
                    : 0.0,
                100.0 * share);
  out << line;
  for (const ColumnOutcome& c : winner.columns)
    out << "  " << c.name << ": " << c.evaluations << " evaluations (" << c.global.algorithm << " "
        << c.global.evaluations << ", " << c.global.termination << "; " << c.local.algorithm << " "
        << c.local.evaluations << ", " << c.local.termination << "), " << FixedText(c.seconds, 2)
        << " s, " << FixedText(c.seconds > 0 ? 100.0 * c.batch_seconds / c.seconds : 0.0, 1)
        << "% in RunBatch\n";
}

void PrintInfeasiblePlants(std::ostream& out, const TuningSpec& spec, const TuneResult& result) {
  for (const InfeasiblePlant& p : result.infeasible)
    if (spec.saturation.symmetric())
      out << "  " << p.column << ": " << p.plant << ": needs " << FixedText(p.bound, 2)
          << " V > U = " << RangeText(spec.saturation, 2) << " V\n";
    else
      out << "  " << p.column << ": " << p.plant << ": needs "
          << RangeText({p.min_voltage, p.max_voltage}, 2)
          << " V, outside U = " << RangeText(spec.saturation, 2) << " V\n";
}

}  // namespace piezotune
