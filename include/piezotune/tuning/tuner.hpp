#pragma once
// Robust gain tuning (docs/design.md, "Tuning"; docs/robust-tuning.md, "The search"). For
// every variant to search and every column of the spec: a global stage and then a local
// polish, under the hard constraint max |u_cmd| <= U over every scenario. The default
// global stage is batched: a space-filling design, then `starts` CMA-ES instances in
// lockstep, then the local algorithm (COBYLA) from each instance's best, in lockstep, so
// that every round of the search is ONE RunBatch of many candidates (ColumnObjective::
// EvaluateMany); "multistart" runs `starts` local searches in lockstep. The NLopt global
// stages (isres, orig_direct_l, or direct_l / crs2 / mlsl_lds inside AUGLAG) evaluate one
// point at a time. Gains tuned for one column are independent of the others, so the
// columns (and variants) are separate problems: up to `threads` of them run at once,
// each with its own random streams (derived from the spec's seed and the column; so a
// variant found by a search gets the same gains when tuned alone), and each calls
// RunBatch with `threads` workers. The results depend on the spec and seed only, never
// on the thread, lane or rank count or the scheduling.
//
// Worst case over the box, not over draws (the spec's "analysis"): a column is first
// tuned on a small active set (the nominal plant and the `initial_plants` plants with the
// highest feasibility bound, each at every delay). Then an analysis step simulates the
// whole robust set at the tuned gains and an NLopt search (BOBYQA, from the worst plant)
// looks in the box for the plant that maximises the column's cost at those gains (a
// violation of a hard constraint counts above any cost). If the worst plant is
// significantly worse than the active set's (by the fraction `significance`), it joins
// the active set and the column is polished again from its gains. This repeats up to
// `rounds` times (MATLAB systune's robust loop, here on the nonlinear sampled-data loop).
// The result is the round's gains that do best on the whole set.
//
// The best feasible point seen in either stage is the column's result (not whatever
// the optimiser returns last). A column with no feasible point is reported infeasible
// with its least-violating point. A stop request (the flag, e.g. set by SIGINT) ends
// every stage at its next evaluation; the result then has complete = false.
//
// Margin requirements (min_delay_margin_samples, min_gain_margin_db, min_uncertainty_scale,
// min_noise_std) are hard constraints of their column, checked after the search on the
// winner's gains by the margin search verify runs (tuning/margins.hpp). A column that
// misses one is retuned once on WidenedForMargins' setting; if it still misses, the column
// is infeasible (docs/robust-tuning.md "Margin requirements").

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "piezotune/io/model_file.hpp"
#include "piezotune/tuning/assessment.hpp"
#include "piezotune/tuning/gain_space.hpp"
#include "piezotune/tuning/margins.hpp"
#include "piezotune/tuning/objective.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

struct StageReport {
  std::string algorithm;  // e.g. "isres", "auglag(bobyqa)", "multistart(16 x cobyla)"
  int evaluations = 0;
  int batches = 0;          // simulator batches of the multistart stage (0 for the serial stages)
  std::string termination;  // NLopt's reason, "budget", "interrupted" or "skipped"
};

// What the worst-case analysis of a column did and found.
struct WorstCaseAnalysis {
  int rounds = 0;                  // analysis steps run
  int search_evaluations = 0;      // plants simulated by the box searches
  std::vector<std::string> added;  // plants that joined the active set, in order
  std::size_t active_plants = 0;   // plants in the final active set
  std::string worst_plant;         // the worst plant found at the final gains ("" if none)
  double worst_badness = 0.0;      // its cost (kInfeasibleCost * (1 + violation) if violating)
  Evaluation whole_set;            // the final gains on the whole robust set
};

// How far the multistart's independent searches agree: a start agrees when its best
// feasible cost is within kAgreementTolerance of the best start's ("k of K starts agree").
inline constexpr double kAgreementTolerance = 0.01;
// Fewer agreeing starts than this: the column's optimum may not be the global one (warned).
inline constexpr int kMinAgreeingStarts = 2;
struct SearchAgreement {
  int starts = 0;                                              // K (0: no multistart stage ran)
  int feasible = 0;                                            // starts that found a feasible point
  int agreeing = 0;                                            // k
  double best_cost = std::numeric_limits<double>::infinity();  // over the feasible starts
  double worst_cost = std::numeric_limits<double>::infinity();  // the spread's other end
  std::vector<double> costs;  // each start's best feasible cost (+inf: none), start order
  bool warn() const { return starts > 0 && agreeing < kMinAgreeingStarts; }
  // "fewer than 2 starts agree: ..." when warn(), else "".
  std::string warning() const;
};

// The agreement of the starts' best costs (+inf: a start with no feasible point).
SearchAgreement AgreementOfStarts(std::vector<double> costs);

struct ColumnOutcome {
  std::string name;
  GainSet gains;          // best feasible (or least violating if none)
  std::vector<double> x;  // its decision vector (log10)
  // A batched search's polished points, best first (the rounds polish each again).
  std::vector<std::vector<double>> candidates;
  Evaluation best;
  bool feasible = false;
  int evaluations = 0;
  int batches = 0;  // simulator batches of the first tune (its evaluations' RunBatch calls)
  StageReport global, local;
  SearchAgreement agreement;
  double seconds = 0.0;        // wall time of this column's optimisation
  double batch_seconds = 0.0;  // of which inside RunBatch
  std::int64_t samples = 0;    // simulated samples
  bool interrupted = false;
  WorstCaseAnalysis analysis;
  // A column whose spec requires margins (tuning/margins.hpp): what their repair did ("": no
  // repair was needed), and the margin requirement it still misses, which makes the column
  // infeasible ("": none).
  std::string margin_repair, margin_failure;
};

struct VariantOutcome {
  Variant variant;
  std::vector<ColumnOutcome> columns;         // spec order
  std::vector<ColumnAssessment> assessments;  // spec order (empty if interrupted early)
  bool feasible = false;                      // every column feasible
  double score = 0.0;  // max requirement ratio over the columns (<= 1: all met)
  // The winner's margins: of every column with TuneOptions::margins, else of the columns
  // whose spec requires one (spec order).
  std::vector<ColumnMargins> margins;
};

struct TuneProgress {
  std::int64_t work_done = 0, work_total = 0;  // simulated samples
  int evaluations = 0;
  std::string detail;  // "1Hz 0.31 | 10Hz 0.42 | 30Hz 1.2* ..." (* infeasible so far)
};

class TuneCheckpoint;

struct TuneOptions {
  int threads = 0;  // 0: all hardware threads
  const std::atomic<bool>* stop = nullptr;
  // Records every evaluated batch and replays what it holds (tuning/checkpoint.hpp):
  // a resumed tune ends with an uninterrupted one's result, bit for bit.
  TuneCheckpoint* checkpoint = nullptr;
  std::function<void(const TuneProgress&)> progress;  // called from worker threads, serialised
  // The margins of every column of the winner (MarginsOfWinner), not only of those whose
  // spec requires one.
  bool margins = false;

  // Throws InputError naming the field ("TuneOptions::threads = -2. ...").
  void Validate() const;
};

// A plant whose feasibility bound for a column's reference exceeds U.
struct InfeasiblePlant : PlantBound {
  std::string column;
};

struct TuneResult {
  // Plants no controller can track under U, per column; with "infeasible": "error" and
  // any listed, nothing is tuned and `refused` is set.
  std::vector<InfeasiblePlant> infeasible;
  bool refused = false;
  std::vector<VariantOutcome> variants;  // in the order searched
  int winner = 0;                        // index of the variant kept
  bool complete = true;                  // false if stopped early
  bool feasible = false;                 // the winner is feasible in every column
  double wall_seconds = 0.0;
  double assessment_seconds = 0.0;
  int evaluations = 0;
  std::int64_t samples = 0;
  double batch_seconds = 0.0;   // summed over columns
  double column_seconds = 0.0;  // summed over columns
};

// Sees every point a column's search evaluates, in order (the start point, then each
// new point of the global and local stages; a point NLopt asks for again is not
// re-evaluated and not reported again): its decision vector and its evaluation.
using EvaluationObserver =
    std::function<void(const std::vector<double>& x, const Evaluation& evaluation)>;

// One column: global stage then polish. `seed` seeds the NLopt RNG of this thread.
// `start` (a decision vector inside the bounds) is evaluated first and given to the
// global stage as its initial point; without it the search starts at the centre.
// `on_evaluation` gets the best point so far after each evaluation, `on_point` the
// point just evaluated (an evaluation log).
ColumnOutcome TuneColumn(const ColumnObjective& objective, const GainSpace& space,
                         const AlgorithmSpec& algorithm, std::uint64_t seed,
                         const std::atomic<bool>* stop,
                         const std::function<void(int evaluations, const Evaluation& best,
                                                  bool feasible)>& on_evaluation = {},
                         const std::vector<double>* start = nullptr,
                         const EvaluationObserver& on_point = {});

// A batch of decision vectors (GainSpace order, log10) -> their evaluations, in order.
using DecisionBatchEvaluator =
    std::function<std::vector<Evaluation>(const std::vector<std::vector<double>>& points)>;

// The column search on any batch evaluator: what TuneColumn runs on a ColumnObjective
// (which evaluates each batch in one RunBatch), here on a function of the decision vector
// (a test's function with a known optimum). `samples` stays 0.
ColumnOutcome SearchGains(const DecisionBatchEvaluator& evaluate, const GainSpace& space,
                          const AlgorithmSpec& algorithm, std::uint64_t seed,
                          const std::atomic<bool>* stop = nullptr,
                          const std::vector<double>* start = nullptr);

// The spec a column that misses a required margin is retuned on: the column alone (without
// its margin requirements; `variant` is the spec-wide variant, the winner's, and the column
// keeps its own), every delay from the smallest to the largest plus
// min_delay_margin_samples (the worst case over them bounds the verdict at every extra delay
// up to it), the uncertainty scaled by min_uncertainty_scale, the sensor noise raised to
// min_noise_std and the actuator gain lowered by min_gain_margin_db (the side the voltage
// limit binds: tuned gains use U).
TuningSpec WidenedForMargins(const TuningSpec& spec, const SpecColumn& column,
                             const Variant& variant);

TuneResult Tune(const TuningSpec& spec, const ModelFile& model, const std::string& model_file,
                const TuneOptions& options = {});

}  // namespace piezotune
