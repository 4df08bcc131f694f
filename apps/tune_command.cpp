// piezotune tune: robust, voltage-limited gain tuning of every spec reference (one
// gain-table column each), written as a gain table. Exit 0: tuned (the table says
// whether the requirements are met), 1: infeasible (no gains keep |u| within the
// limit), 2: bad input, 130: interrupted (the best feasible gains so far are written
// beside the target as NAME.partial.json, for the columns that have some, with
// "complete": false; the target itself is never replaced by an interrupted run).
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

#include "command.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/input_error.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/gain_table_export.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune::app {

namespace {

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, the shell's convention

// Where an interrupted tune writes what it has: gains.json -> gains.partial.json.
std::string PartialPath(const std::string& out) {
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".partial" + p.extension().string())).string();
}

// Set by SIGINT; polled by the tuner before each objective evaluation.
std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT flag must be signal safe");

extern "C" void OnInterrupt(int) {
  g_stop_requested.store(true);
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the program at once
}

struct TuneCommandOptions {
  std::string model, spec, out;
  int threads = 0;
  std::optional<std::uint64_t> seed;
  bool time = false, quiet = false, search_variants = false;
};

std::string Fixed(double v, int digits) {
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

std::string Sci(double v) {
  if (!std::isfinite(v)) return Fixed(v, 0);
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

std::string VariantText(const Variant& v) {
  return ToString(v.control_law) + ", n=" + ToString(v.nominal_term) +
         (v.hysteresis_feedforward ? ", hysteresis ff" : "") + ", observer " +
         ToString(v.observer_model) + ", " + ToString(v.discretization) + " N=" +
         std::to_string(v.substeps);
}

std::string BandwidthText(const ColumnAssessment& a, const Signal& sweep) {
  if (std::isinf(a.bandwidth)) return ">" + Fixed(sweep.to, 0);
  return Fixed(a.bandwidth, 1);
}

void PrintHeader(std::ostream& out) {
  char line[256];
  std::snprintf(line, sizeof line, "  %-8s %-9s %-9s %-9s %-9s %-9s %11s %9s %11s %11s %10s %12s  %s\n",
                "column", "beta", "alpha", "lambda1", "lambda2", "gamma", "error %", "max|u| V", "settling ms",
                "overshoot %", "step|u| V", "bandwidth Hz", "meets");
  out << line;
}

void PrintRow(std::ostream& out, const TuningSpec& spec, const ColumnAssessment& a) {
  const SpecColumn& c = spec.column(a.name);
  std::string error = Fixed(a.reference.worst_error_percent, 3);
  if (c.requirements.max_error_percent) error += "/" + Fixed(*c.requirements.max_error_percent, 1);
  std::string settling = Fixed(1e3 * a.step.worst_settling_time, 2);
  if (c.requirements.settling_time) settling += "/" + Fixed(1e3 * *c.requirements.settling_time, 1);
  std::string overshoot = Fixed(a.step.worst_overshoot_percent, 1);
  if (c.requirements.max_overshoot_percent) overshoot += "/" + Fixed(*c.requirements.max_overshoot_percent, 1);
  std::string bandwidth = BandwidthText(a, spec.sweep);
  if (c.requirements.min_bandwidth) bandwidth += "/" + Fixed(*c.requirements.min_bandwidth, 0);
  std::string failed = a.reference.finite() && a.step.diverged == 0 ? "" : "diverged";
  for (const RequirementCheck& check : a.checks)
    if (!check.met) failed += (failed.empty() ? "" : ",") + check.name;
  char line[320];
  std::snprintf(line, sizeof line, "  %-8s %-9s %-9s %-9s %-9s %-9s %11s %9s %11s %11s %10s %12s  %s\n",
                a.name.c_str(), Sci(a.gains.beta).c_str(), Sci(a.gains.alpha).c_str(),
                Sci(a.gains.lambda1).c_str(), Sci(a.gains.lambda2).c_str(),
                Sci(a.gains.gamma).c_str(), error.c_str(), Fixed(a.reference.max_abs_u_cmd, 2).c_str(),
                settling.c_str(), overshoot.c_str(), Sci(a.step.max_abs_u_cmd).c_str(), bandwidth.c_str(),
                a.meets ? "yes" : ("no: " + failed).c_str());
  out << line;
}

std::string RobustText(const TuningSpec& spec, const ScenarioFactory& factory) {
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
  for (std::size_t i = 0; i < factory.delays().size(); ++i) s << (i ? ", " : "") << factory.delays()[i];
  s << (factory.delays().size() == 1 ? "" : "}") << " samples x " << factory.noise_seeds() << " noise seed"
    << (factory.noise_seeds() == 1 ? "" : "s");
  return s.str();
}

// Per column: the feasibility bound (no controller needs less) and the worst plant found.
void PrintRobustness(std::ostream& out, const TuningSpec& spec, const VariantOutcome& winner) {
  out << "\nfeasibility bound (peak |u| of the plant's exact inverse) and worst case found:\n";
  for (std::size_t c = 0; c < winner.assessments.size(); ++c) {
    const ColumnAssessment& a = winner.assessments[c];
    out << "  " << a.name << ": bound " << Fixed(a.nominal_bound, 2) << " V nominal, " << Fixed(a.worst_bound.bound, 2)
        << " V worst (" << a.worst_bound.plant << ")";
    if (!a.infeasible.empty())
      out << "; " << a.infeasible.size() << " plant" << (a.infeasible.size() == 1 ? "" : "s") << " above U = "
          << Fixed(spec.saturation, 2) << " V " << (a.excluded ? "excluded" : "NOT excluded");
    out << "\n    worst error at " << a.worst_plant;
    for (const ColumnOutcome& o : winner.columns) {
      if (o.name != a.name) continue;
      out << "; analysis: " << o.analysis.rounds << " round" << (o.analysis.rounds == 1 ? "" : "s") << ", "
          << o.analysis.search_evaluations << " box-search plants, active set " << o.analysis.active_plants
          << " plants";
      if (!o.analysis.worst_plant.empty()) out << ", worst plant found: " << o.analysis.worst_plant;
    }
    out << "\n";
  }
}

int RunTune(const TuneCommandOptions& o) {
  CheckOutputs({{"--model", o.model}, {"--spec", o.spec}}, {{"--out", o.out}, {"--out (partial)", PartialPath(o.out)}});
  const ModelFile model = ReadModelForCommand(o.model, "tune");
  TuningSpec spec = ReadSpecFile(o.spec);
  const std::string delay_source = ApplyModelDelay(spec, model, o.model);
  if (spec.baseline)
    CheckOutputs({{"--spec baseline", spec.baseline->file}}, {{"--out", o.out}, {"--out (partial)", PartialPath(o.out)}});
  if (o.seed) spec.seed = *o.seed;
  if (o.search_variants) {
    if (spec.variant_candidates.empty())
      throw InputError(o.spec + ": /variant_candidates: --search-variants needs a list of candidate variants");
    spec.search_variants = true;
  }

  g_stop_requested = false;
  std::signal(SIGINT, OnInterrupt);
  struct RestoreSignal {
    ~RestoreSignal() { std::signal(SIGINT, SIG_DFL); }
  } restore;

  const int evaluations_per_column =
      (spec.algorithm.global == GlobalAlgorithm::kNone ? 0 : spec.algorithm.global_evaluations) +
      (spec.algorithm.local == LocalAlgorithm::kNone ? 0 : spec.algorithm.local_evaluations);
  const std::int64_t planned = static_cast<std::int64_t>(evaluations_per_column) *
                               static_cast<std::int64_t>(spec.columns.size() * spec.variants_to_search().size());
  Progress progress("tune", planned, ProgressForCommand(o.quiet));
  TuneOptions options;
  options.threads = o.threads;
  options.stop = &g_stop_requested;
  options.progress = [&](const TuneProgress& p) {
    // Work is counted in simulated samples (a 1 Hz run costs ten 10 Hz runs) and shown
    // as the equivalent share of the planned evaluations, so the ETA is honest.
    const double share = p.work_total > 0 ? static_cast<double>(p.work_done) / static_cast<double>(p.work_total) : 0.0;
    const auto equivalent = static_cast<std::int64_t>(share * static_cast<double>(planned));
    progress.Update(equivalent, "evaluations " + std::to_string(p.evaluations) +
                                    ", best cost (* infeasible so far) " + p.detail);
  };
  const TuneResult result = Tune(spec, model, o.model, options);
  progress.Finish();
  const bool interrupted = g_stop_requested.load();
  if (result.refused) {
    std::cout << "infeasible: " << o.spec << " asks for references that no controller can track under U = "
              << spec.saturation << " V on these plants (\"infeasible\": \"error\"):\n";
    for (const InfeasiblePlant& p : result.infeasible)
      std::cout << "  " << p.column << ": " << p.plant << ": needs " << Fixed(p.bound, 2) << " V > U = "
                << Fixed(spec.saturation, 2) << " V\n";
    std::cout << "no gain table written (set \"infeasible\": \"exclude\" to tune over the feasible part)\n";
    return 1;
  }

  const ScenarioFactory factory(spec, model, o.model);
  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  std::cout << "piezotune tune: " << o.spec << " on " << o.model << (interrupted ? " (INTERRUPTED)" : "") << "\n";
  std::cout << "setting: Ts = " << spec.sample_time << " s, U = " << spec.saturation
            << " V, quantisation " << spec.measurement.quantization << " m, noise " << spec.measurement.noise_std
            << " m; robust set: " << RobustText(spec, factory) << "; seed " << spec.seed << "\n";
  if (!delay_source.empty()) std::cout << "measurement delay: " << delay_source << " (the spec gives none)\n";
  std::cout << "numbers: worst case over the robust set; error = steady-state max |x - xd| in % of the "
               "reference scale; settling (2%) and overshoot: of " << spec.step_test.ToString()
            << "; bandwidth = -3 dB of " << spec.sweep.ToString() << "; a/b = achieved/required\n";
  if (result.variants.size() > 1) {
    std::cout << "\nvariants searched (score = worst achieved/required ratio over the error, settling and bandwidth "
                 "requirements, <= 1 meets them):\n";
    for (std::size_t v = 0; v < result.variants.size(); ++v) {
      const VariantOutcome& vo = result.variants[v];
      const auto meeting = std::count_if(vo.assessments.begin(), vo.assessments.end(),
                                         [](const ColumnAssessment& a) { return a.meets; });
      std::cout << (static_cast<int>(v) == result.winner ? "  * " : "    ") << VariantText(vo.variant)
                << ": score " << Sci(vo.score) << (vo.feasible ? "" : " (infeasible)") << ", " << meeting << "/"
                << spec.columns.size() << " columns meet; error %";
      for (const ColumnAssessment& a : vo.assessments)
        std::cout << " " << a.name << " " << Fixed(a.reference.worst_error_percent, 3);
      std::cout << "\n";
    }
  }
  std::cout << "\ntuned (" << VariantText(winner.variant) << "):\n";
  PrintHeader(std::cout);
  for (const ColumnAssessment& a : winner.assessments) PrintRow(std::cout, spec, a);
  PrintRobustness(std::cout, spec, winner);

  if (spec.baseline) {
    const GainTable baseline = ReadGainTable(spec.baseline->file);
    const Variant variant = spec.baseline->use_spec_variant ? spec.variant : baseline.variant;
    std::cout << "\nbaseline " << spec.baseline->file.string() << " (" << VariantText(variant)
              << ", in this spec's setting):\n";
    PrintHeader(std::cout);
    for (const SpecColumn& c : spec.columns) {
      for (const GainColumn& b : baseline.columns) {
        if (b.name != c.name) continue;
        PrintRow(std::cout, spec, AssessColumn(spec, factory, c, b.gains, variant, o.threads));
      }
    }
  }

  if (o.time) {
    const double evals_per_second = result.wall_seconds > 0 ? result.evaluations / result.wall_seconds : 0.0;
    const double share = result.column_seconds > 0 ? result.batch_seconds / result.column_seconds : 0.0;
    char line[512];
    std::snprintf(line, sizeof line,
                  "\ntiming: wall %.2f s (assessment %.2f s), %d evaluations, %.1f evaluations/s, "
                  "%.1f Msamples simulated (%.1f Msamples/s), %.1f%% of the optimisers' thread time inside RunBatch\n",
                  result.wall_seconds, result.assessment_seconds, result.evaluations, evals_per_second,
                  1e-6 * static_cast<double>(result.samples),
                  result.wall_seconds > 0 ? 1e-6 * static_cast<double>(result.samples) / result.wall_seconds : 0.0,
                  100.0 * share);
    std::cout << line;
    for (const ColumnOutcome& c : winner.columns)
      std::cout << "  " << c.name << ": " << c.evaluations << " evaluations (" << c.global.algorithm << " "
                << c.global.evaluations << ", " << c.global.termination << "; " << c.local.algorithm << " "
                << c.local.evaluations << ", " << c.local.termination << "), " << Fixed(c.seconds, 2) << " s, "
                << Fixed(c.seconds > 0 ? 100.0 * c.batch_seconds / c.seconds : 0.0, 1) << "% in RunBatch\n";
  }

  if (!winner.feasible) {
    int feasible_columns = 0;
    for (const ColumnOutcome& c : winner.columns) {
      if (c.feasible) {
        ++feasible_columns;
        continue;
      }
      if (interrupted) {
        std::cout << "\ninterrupted: column " << c.name << ": no feasible gains yet (" << c.evaluations
                  << " evaluations)";
      } else {
        std::cout << "\ninfeasible: column " << c.name << ": no gains found that keep max |u_cmd| <= "
                  << spec.max_abs_u << " V over the robust set";
      }
      if (c.evaluations > 0)
        std::cout << " (least violating: max |u_cmd| = " << Fixed(c.best.metrics.max_abs_u_cmd, 2) << " V"
                  << (c.best.metrics.diverged > 0 ? ", diverged runs" : "") << ")";
      std::cout << "\n";
    }
    // A complete run with an infeasible column is a negative verdict: nothing written.
    // An interrupted one keeps what it has: the feasible columns, marked incomplete.
    if (!interrupted || feasible_columns == 0) {
      std::cout << "no gain table written\n";
      return interrupted ? kExitInterrupted : 1;
    }
  }
  const GainTable table = MakeGainTable(spec, o.model, Sha256OfFile(o.model), result);
  const std::string written = interrupted ? PartialPath(o.out) : o.out;
  WriteGainTable(written, table);
  std::cout << "\ngain table: " << written
            << (table.complete ? "" : " (\"complete\": false: interrupted; " + o.out + " is left as it was)");
  if (table.columns.size() < spec.columns.size())
    std::cout << ", " << table.columns.size() << " of " << spec.columns.size() << " columns";
  std::cout << "\n";
  return interrupted ? kExitInterrupted : 0;
}

}  // namespace

void RegisterTune(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<TuneCommandOptions>();
  CLI::App* c = root.add_subcommand(
      "tune", "Tune the observer and controller gains of every spec reference (robust, |u| <= U) "
              "and write a gain table");
  c->add_option("--model", options->model, "model.json (SI units)")->required();
  c->add_option("--spec", options->spec, "spec.json tuning specification")->required();
  c->add_option("--out", options->out, "gains.json to write (atomically)")->required();
  AddThreadsOption(*c, options->threads);
  c->add_option("--seed", options->seed, "Override the spec's seed");
  c->add_flag("--time", options->time, "Print timing: evaluations/s and the share of time in RunBatch");
  c->add_flag("--quiet", options->quiet, "No progress line on stderr");
  c->add_flag("--search-variants", options->search_variants,
              "Tune every spec variant_candidates entry and keep the best (as \"search_variants\": true)");
  c->footer("Exit codes: 0 tuned (the table says which requirements are met), 1 infeasible (no gains keep "
            "max |u_cmd| <= U; nothing written), 2 bad input, 130 interrupted by SIGINT (the best feasible "
            "gains so far are written beside --out as NAME.partial.json, for the columns that have some, with "
            "\"complete\": false; --out is left as it was).");
  table[c] = [options] { return RunTune(*options); };
}

}  // namespace piezotune::app
