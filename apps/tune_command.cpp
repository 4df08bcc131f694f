// piezotune tune: robust, voltage-limited gain tuning of every spec reference (one
// gain-table column each), written as a gain table. Exit 0: tuned (the table says
// whether the requirements are met), 1: infeasible (no gains meet the hard constraints:
// |u| within the limit, a step column's overshoot), 2: bad input, 130: interrupted (the
// best feasible gains so far are written beside the target as NAME.partial.json, for the
// columns that have some, with "complete": false; the target itself is never replaced by
// an interrupted run).
#include <atomic>
#include <filesystem>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "piezotune/error.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/gain_table.hpp"
#include "piezotune/io/model_file.hpp"
#include "piezotune/io/progress.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/sim/cluster.hpp"
#include "piezotune/tuning/checkpoint.hpp"
#include "piezotune/tuning/spec_file.hpp"
#include "piezotune/tuning/tune_run.hpp"
#include "piezotune/tuning/tune_summary.hpp"
#include "piezotune/tuning/tuner.hpp"
#include "stop_on_signal.hpp"
#include "tune_outcome.hpp"

namespace piezotune::app {

namespace {

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, the shell's convention

// Where a tune keeps its checkpoint by default: gains.json -> gains.checkpoint.jsonl.
std::string CheckpointPath(const std::string& out) {
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".checkpoint.jsonl")).string();
}

struct TuneCommandOptions {
  std::string model, spec, out;
  int threads = 0;
  std::optional<std::uint64_t> seed;
  std::string checkpoint;  // "" -> CheckpointPath(out)
  bool time = false, quiet = false, search_variants = false, resume = false, margins = false;
};

// The command's --seed and --search-variants over the spec's.
void ApplyCommandOptions(const TuneCommandOptions& o, TuningSpec& spec) {
  if (o.seed) spec.search_seed = *o.seed;
  if (o.search_variants) {
    if (spec.variant_candidates.empty())
      throw InputError(
          o.spec + ": /variant_candidates: --search-variants needs a list of candidate variants");
    spec.search_variants = true;
  }
}

// Kept only by an interruption (for --resume); a run that ends, or fails, removes it.
struct RemoveUnlessKept {
  TuneCheckpoint& checkpoint;
  bool keep = false;
  ~RemoveUnlessKept() {
    if (!keep) checkpoint.Remove();
  }
};

int RunTune(const TuneCommandOptions& o) {
  const std::string checkpoint_path = o.checkpoint.empty() ? CheckpointPath(o.out) : o.checkpoint;
  CheckOutputs({{"--model", o.model}, {"--spec", o.spec}}, {{"--out", o.out},
                                                            {"--out (partial)", PartialPath(o.out)},
                                                            {"--checkpoint", checkpoint_path}});
  const ModelFile model = ReadModelForCommand(o.model, "tune");
  TuningSpec spec = ReadSpecFile(o.spec);
  const std::string delay_source = ApplyModelDelay(spec, model, o.model);
  if (spec.baseline) {
    ReadBaseline(spec);  // a missing or unmatched baseline is refused before any work
    CheckOutputs({{"--spec baseline", spec.baseline->file}},
                 {{"--out", o.out}, {"--out (partial)", PartialPath(o.out)}});
  }
  ApplyCommandOptions(o, spec);

  // Every evaluated batch goes to the checkpoint; --resume replays what it holds.
  const std::string fingerprint = CheckpointFingerprint(spec, Sha256OfFile(o.model));
  std::unique_ptr<TuneCheckpoint> checkpoint =
      o.resume ? TuneCheckpoint::Resume(checkpoint_path, fingerprint, cluster::Size())
               : TuneCheckpoint::Create(checkpoint_path, fingerprint, cluster::Size());
  RemoveUnlessKept checkpoint_guard{*checkpoint};
  if (o.resume && !o.quiet && cluster::IsOutputRank())
    std::cerr << "tune: resuming from " << checkpoint_path << ": " << checkpoint->recorded_batches()
              << " recorded batches replayed, then the search goes on\n";

  StopOnSignal signals;
  std::atomic<bool>& stop = signals.flag();
  const std::int64_t planned = PlannedEvaluations(spec);
  // Shown from the search's first report: a refusal before the search is one line.
  std::optional<Progress> progress;
  TuneOptions options;
  options.threads = o.threads;
  options.stop = &stop;
  options.checkpoint = checkpoint.get();
  options.margins = o.margins;
  options.progress = [&](const TuneProgress& p) {
    if (!progress) progress.emplace("tune", planned, ProgressForCommand(o.quiet));
    // Shown as the planned evaluations' share of the work done, so the ETA is honest.
    progress->Update(static_cast<std::int64_t>(WorkShare(p) * static_cast<double>(planned)),
                     ProgressText(p));
  };
  const TuneResult result = Tune(spec, model, o.model, options);
  if (progress) progress->Finish();
  const bool interrupted = stop.load();
  if (result.refused) {
    PrintRefusal(o.spec, spec, result);
    return 1;
  }

  const VariantOutcome& winner = result.variants[static_cast<std::size_t>(result.winner)];
  PrintTuneSummary(std::cout, spec, model, o.spec, o.model, result,
                   {interrupted, delay_source, o.threads});
  if (o.time) PrintTuneTiming(std::cout, result);
  for (const ColumnOutcome& c : winner.columns)
    if (!winner.feasible && !c.feasible) PrintColumnWithoutGains(spec, c, interrupted);
  if (!HasGainTable(result, interrupted)) {
    std::cout << "no gain table written\n";
    checkpoint_guard.keep = interrupted;
    return interrupted ? kExitInterrupted : 1;
  }
  WriteTable(o.model, o.out, spec, result, interrupted);
  if (!interrupted) return 0;
  std::cout << "checkpoint: " << checkpoint_path
            << " (continue with the same command and --resume)\n";
  checkpoint_guard.keep = true;
  return kExitInterrupted;
}

}  // namespace

void RegisterTune(CLI::App& root, CommandTable& table) {
  auto options = std::make_shared<TuneCommandOptions>();
  CLI::App* c = root.add_subcommand(
      "tune",
      "Tune the observer and controller gains of every spec reference (robust, |u| <= U) "
      "and write a gain table");
  AddModelOption(*c, options->model);
  AddSpecOption(*c, options->spec, "spec.json tuning specification");
  c->add_option("--out", options->out, "gains.json to write (atomically)")->required();
  AddThreadsOption(*c, options->threads);
  c->add_option("--seed", options->seed,
                "The search's random stream (the spec's search_seed): the same problem searched "
                "again; the robust set's draws and noise keep the spec's seed");
  c->add_flag("--time", options->time,
              "Print timing: evaluations/s and the share of time in RunBatch");
  AddQuietOption(*c, options->quiet);
  c->add_option("--checkpoint", options->checkpoint,
                "Where the tune records its evaluations as it runs (default: beside --out, "
                "NAME.checkpoint.jsonl; "
                "removed when the table is written)");
  c->add_flag("--resume", options->resume,
              "Continue an interrupted tune (SIGINT, SIGTERM, kill -9, the end of an allocation) "
              "from its checkpoint: "
              "the same inputs end with the table an uninterrupted run writes");
  c->add_flag("--margins", options->margins,
              "Find every column's delay, gain, uncertainty and noise margins after the search "
              "and store them in the table (columns[].margins; docs/robust-tuning.md#margins)");
  c->add_flag(
      "--search-variants", options->search_variants,
      "Tune every spec variant_candidates entry and keep the best (as \"search_variants\": true)");
  c->footer(
      "Exit codes: 0 tuned (the table says which requirements are met), 1 infeasible (no gains "
      "keep "
      "max |u_cmd| <= U and a step column's overshoot within its limit; nothing written), 2 bad "
      "input, 130 interrupted by SIGINT (the best "
      "feasible "
      "gains so far are written beside --out as NAME.partial.json, for the columns that have some, "
      "with "
      "\"complete\": false; --out is left as it was; the checkpoint is kept for --resume).");
  table[c] = [options] { return RunTune(*options); };
}

}  // namespace piezotune::app
