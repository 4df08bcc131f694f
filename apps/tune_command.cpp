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
#include "piezotune/error.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/tuning/checkpoint.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/gain_table_export.hpp"
#include "piezotune/tuning/tune_summary.hpp"
#include "piezotune/tuning/tuner.hpp"

namespace piezotune::app {

namespace {

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, the shell's convention

// Where an interrupted tune writes what it has: gains.json -> gains.partial.json.
std::string PartialPath(const std::string& out) {
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".partial" + p.extension().string())).string();
}

// Where a tune keeps its checkpoint by default: gains.json -> gains.checkpoint.jsonl.
std::string CheckpointPath(const std::string& out) {
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".checkpoint.jsonl")).string();
}

// Set by SIGINT and SIGTERM (and by SIGUSR1, which mpirun passes on to every rank); the tuner polls
// g_stop_agreed before each objective evaluation. One process: the same flag. Several MPI
// ranks: g_stop_agreed takes rank 0's request at each batch (cluster::ShareStop).
std::atomic<bool> g_stop_requested{false}, g_stop_agreed{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT flag must be signal safe");

extern "C" void OnInterrupt(int signal_number) {
  g_stop_requested.store(true);
  std::signal(signal_number, SIG_DFL);  // a second signal ends the program at once
}

struct TuneCommandOptions {
  std::string model, spec, out;
  int threads = 0;
  std::optional<std::uint64_t> seed;
  std::string checkpoint;  // "" -> CheckpointPath(out)
  bool time = false, quiet = false, search_variants = false, resume = false;
};

int RunTune(const TuneCommandOptions& o) {
  const std::string checkpoint_path = o.checkpoint.empty() ? CheckpointPath(o.out) : o.checkpoint;
  CheckOutputs({{"--model", o.model}, {"--spec", o.spec}}, {{"--out", o.out}, {"--out (partial)", PartialPath(o.out)},
                                                           {"--checkpoint", checkpoint_path}});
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

  // Every evaluated batch goes to the checkpoint; --resume replays what it holds.
  const std::string fingerprint = CheckpointFingerprint(spec, Sha256OfFile(o.model));
  std::unique_ptr<TuneCheckpoint> checkpoint =
      o.resume ? TuneCheckpoint::Resume(checkpoint_path, fingerprint, cluster::Size())
               : TuneCheckpoint::Create(checkpoint_path, fingerprint, cluster::Size());
  // Kept only by an interruption (for --resume); a run that ends, or fails, removes it.
  struct RemoveUnlessKept {
    TuneCheckpoint& checkpoint;
    bool keep = false;
    ~RemoveUnlessKept() {
      if (!keep) checkpoint.Remove();
    }
  } checkpoint_guard{*checkpoint};
  if (o.resume && !o.quiet && cluster::IsOutputRank())
    std::cerr << "tune: resuming from " << checkpoint_path << ": " << checkpoint->recorded_batches()
              << " recorded batches replayed, then the search goes on\n";

  g_stop_requested = false;
  g_stop_agreed = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGUSR1, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);  // Slurm's end of an allocation
  const bool several_ranks = cluster::Size() > 1;
  if (several_ranks) cluster::ShareStop(&g_stop_requested, &g_stop_agreed);
  std::atomic<bool>& stop = several_ranks ? g_stop_agreed : g_stop_requested;
  struct RestoreSignal {
    ~RestoreSignal() {
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGUSR1, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      cluster::ShareStop(nullptr, nullptr);
    }
  } restore;

  const int evaluations_per_column =
      (spec.algorithm.global == GlobalAlgorithm::kNone ? 0 : spec.algorithm.global_evaluations) +
      (spec.algorithm.local == LocalAlgorithm::kNone ? 0 : spec.algorithm.local_evaluations);
  const std::int64_t planned = static_cast<std::int64_t>(evaluations_per_column) *
                               static_cast<std::int64_t>(spec.columns.size() * spec.variants_to_search().size());
  Progress progress("tune", planned, ProgressForCommand(o.quiet));
  TuneOptions options;
  options.threads = o.threads;
  options.stop = &stop;
  options.checkpoint = checkpoint.get();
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
  const bool interrupted = stop.load();
  if (result.refused) {
    std::cout << "infeasible: " << o.spec << " asks for references that no controller can track under U = "
              << spec.saturation.text() << " V on these plants (\"infeasible\": \"error\"):\n";
    PrintInfeasiblePlants(std::cout, spec, result);
    std::cout << "no gain table written (set \"infeasible\": \"exclude\" to tune over the feasible part)\n";
    return 1;
  }

  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  PrintTuneSummary(std::cout, spec, model, o.spec, o.model, result, {interrupted, delay_source, o.threads});
  if (o.time) PrintTuneTiming(std::cout, result);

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
        if (spec.u_range.symmetric())
          std::cout << "\ninfeasible: column " << c.name << ": no gains found that keep max |u_cmd| <= "
                    << spec.u_range.max << " V over the robust set";
        else
          std::cout << "\ninfeasible: column " << c.name << ": no gains found that keep u_cmd in "
                    << spec.u_range.text() << " V over the robust set";
      }
      if (c.evaluations > 0) {
        const AggregateMetrics& m = c.best.metrics;
        if (spec.u_range.symmetric())
          std::cout << " (least violating: max |u_cmd| = " << FixedText(m.max_abs_u_cmd, 2) << " V";
        else
          std::cout << " (least violating: u_cmd in [" << FixedText(m.min_u_cmd, 2) << ", " << FixedText(m.max_u_cmd, 2)
                    << "] V";
        std::cout << (m.diverged > 0 ? ", diverged runs" : "") << ")";
      }
      std::cout << "\n";
    }
    // A complete run with an infeasible column is a negative verdict: nothing written.
    // An interrupted one keeps what it has: the feasible columns, marked incomplete.
    if (!interrupted || feasible_columns == 0) {
      std::cout << "no gain table written\n";
      checkpoint_guard.keep = interrupted;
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
  if (interrupted) {
    std::cout << "checkpoint: " << checkpoint_path << " (continue with the same command and --resume)\n";
    checkpoint_guard.keep = true;
    return kExitInterrupted;
  }
  return 0;
}

}  // namespace

void RegisterTune(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<TuneCommandOptions>();
  CLI::App* c = root.add_subcommand(
      "tune", "Tune the observer and controller gains of every spec reference (robust, |u| <= U) "
              "and write a gain table");
  AddModelOption(*c, options->model);
  AddSpecOption(*c, options->spec, "spec.json tuning specification");
  c->add_option("--out", options->out, "gains.json to write (atomically)")->required();
  AddThreadsOption(*c, options->threads);
  c->add_option("--seed", options->seed, "Override the spec's seed");
  c->add_flag("--time", options->time, "Print timing: evaluations/s and the share of time in RunBatch");
  AddQuietOption(*c, options->quiet);
  c->add_option("--checkpoint", options->checkpoint,
                "Where the tune records its evaluations as it runs (default: beside --out, NAME.checkpoint.jsonl; "
                "removed when the table is written)");
  c->add_flag("--resume", options->resume,
              "Continue an interrupted tune (SIGINT, SIGTERM, kill -9, the end of an allocation) from its checkpoint: "
              "the same inputs end with the table an uninterrupted run writes");
  c->add_flag("--search-variants", options->search_variants,
              "Tune every spec variant_candidates entry and keep the best (as \"search_variants\": true)");
  c->footer("Exit codes: 0 tuned (the table says which requirements are met), 1 infeasible (no gains keep "
            "max |u_cmd| <= U; nothing written), 2 bad input, 130 interrupted by SIGINT (the best feasible "
            "gains so far are written beside --out as NAME.partial.json, for the columns that have some, with "
            "\"complete\": false; --out is left as it was; the checkpoint is kept for --resume).");
  table[c] = [options] { return RunTune(*options); };
}

}  // namespace piezotune::app
