// Monte Carlo trials of a scenario: the same mission flown under many random seeds (sensor noise,
// wind, moving obstacles...), in parallel, summarised as a collision probability with its
// confidence interval and the spread of makespan, clearance and solve time.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "swarmpc/scenario/scenario.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {

/// z of a two-sided 95 % normal interval (Φ⁻¹(0.975)).
constexpr double kZ95 = 1.959963984540054;

/// Settings of a Monte Carlo study.
struct MonteCarloOptions {
  /// Number of trials, 1..100000.
  int trials = 100;
  /// Trial k flies with `simulation.seed = DeriveSeed(base_seed, k)`, k = 0 … trials − 1.
  std::uint64_t base_seed = 1;
  /// Trials run at once, 0..1024 (0: one per core). Each trial flies its controller on one thread
  /// (trials are the parallel unit); the results do not depend on this number, only the wall
  /// times do.
  int threads = 0;
  /// Called after each finished trial with (trials done, trials in all), serialised (never two
  /// calls at once) but from whichever worker thread finished the trial; may be empty, must not
  /// throw.
  std::function<void(int done, int total)> progress;
  /// Polled before each trial and after each control tick of the running ones: true stops the
  /// study; the trials it cuts short or never starts are `interrupted`. May be empty; called
  /// from the worker threads at once, so it must be thread-safe (an atomic flag).
  std::function<bool()> stop_requested;

  /// True when every field is in range; otherwise false and a message naming the field.
  bool IsValid(std::string* error) const;
};

/// One trial: what it flew and what the run measured.
struct TrialOutcome {
  int trial = 0;           ///< k, 0-based
  std::uint64_t seed = 0;  ///< simulation.seed of the trial, DeriveSeed(base_seed, k)
  /// True when the run threw (it should not: the controller is checked before the trials by
  /// the CLI); then `metrics` is empty and `error` says why.
  bool failed = false;
  std::string error;
  /// The study was asked to stop (`MonteCarloOptions::stop_requested`) before this trial ended
  /// (or began): it is left out of the summary, neither completed nor failed.
  bool interrupted = false;
  /// The run's metrics (metrics.json of `swarmpc run`); `solve_time_ms` holds the statistics of
  /// this trial's per-optimisation solve times.
  RunMetrics metrics;
};

/// Lower-tail statistics of a sample where small values matter (clearances); nearest-rank p5
/// and p50 as `SampleStats`. All zero for an empty sample.
struct LowerTailStats {
  double min = 0, p5 = 0, p50 = 0, mean = 0;
  long count = 0;
  static LowerTailStats Of(std::vector<double> values);
};

/// What a Monte Carlo study measured. Rates are over the completed trials (those that did not
/// throw); `failed_trials` counts the others.
struct MonteCarloSummary {
  int trials = 0;              ///< trials flown to their end, including failed ones
  int completed_trials = 0;    ///< trials − failed_trials
  int failed_trials = 0;       ///< runs that threw
  int interrupted_trials = 0;  ///< not flown to their end: the study was stopped
  int collision_trials = 0;    ///< completed trials with at least one collision
  int all_reached_trials = 0;  ///< completed trials in which every drone reached its goal
  /// collision_trials / completed_trials (0 when none completed), with its 95 % Wilson score
  /// interval [ci95_low, ci95_high] ([0, 1] when none completed).
  double collision_probability = 0.0;
  double ci95_low = 0.0, ci95_high = 1.0;
  /// Makespan [s] over the trials where all drones reached their goal.
  SampleStats makespan_s;
  /// Per trial the smallest clearance [m] of the run: min(agent clearance, obstacle
  /// clearance), over the trials that have either (one drone without obstacles has none).
  /// Negative in contact.
  LowerTailStats min_clearance_m;
  /// Solve times [ms]. Per-optimisation times are summarised per trial (its median and p95);
  /// `solve_time_p50_ms` are the statistics over trials of the per-trial medians,
  /// `solve_time_p95_ms` those of the per-trial p95s (so `solve_time_p95_ms.p50` is the p95 of a
  /// typical trial), `solve_time_max_ms` the slowest single optimisation of any trial, and
  /// `solves` the optimisations of all trials. Wall-clock: not reproducible.
  SampleStats solve_time_p50_ms;
  SampleStats solve_time_p95_ms;
  double solve_time_max_ms = 0.0;
  long solves = 0;
  long solver_failures = 0;  ///< summed over the completed trials
  long collisions = 0;       ///< collision events summed over the completed trials
};

/// A Monte Carlo study: the trials in trial order and their summary.
struct MonteCarloResult {
  std::vector<TrialOutcome> trials;
  MonteCarloSummary summary;
  int threads = 1;           ///< trials run at once (after resolving 0)
  bool interrupted = false;  ///< stopped on request: some trials were not flown
  double wall_time_s = 0.0;  ///< of the whole study
};

/// Wilson score interval [low, high] ⊂ [0, 1] for k successes in n trials at normal quantile z:
///   (p̂ + z²/2n ± z √(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n),  p̂ = k/n.
/// Unlike the normal (Wald) interval it is not degenerate at k = 0 or k = n. Requires
/// 0 ≤ k ≤ n, z > 0; returns [0, 1] for n = 0. Throws std::invalid_argument otherwise.
std::pair<double, double> WilsonInterval(int k, int n, double z = kZ95);

/// Summarises `trials` (in any order) as `RunMonteCarlo` does.
MonteCarloSummary SummarizeTrials(const std::vector<TrialOutcome>& trials);

/// Flies `scenario` options.trials times: trial k with simulation.seed = DeriveSeed(base_seed,
/// k) — the same seeds whatever the controller, so two studies of one scenario are paired
/// comparisons — without recording the trajectory, controller.threads forced to 1; trials run in
/// parallel on a oneTBB task arena of options.threads threads. The trials are in trial order
/// and, but for wall-clock fields, identical for every thread count. A trial that throws is
/// recorded as failed with its message. Throws std::invalid_argument when the options are
/// invalid. Never prints.
MonteCarloResult RunMonteCarlo(const Scenario& scenario, const MonteCarloOptions& options);

}  // namespace swarmpc
