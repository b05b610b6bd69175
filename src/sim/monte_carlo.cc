#include "swarmpc/sim/monte_carlo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <tuple>

#include "swarmpc/common/check.h"
#include "swarmpc/common/thread_pool.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/sim/disturbances.h"

namespace swarmpc {

bool MonteCarloOptions::IsValid(std::string* error) const {
  if (trials < 1 || trials > 100000) {
    return Invalid(error, "trials: " + std::to_string(trials) + " is not in 1..100000");
  }
  if (threads < 0 || threads > 1024) {
    return Invalid(error,
                   "threads: " + std::to_string(threads) + " is not in 0..1024 (0: one per core)");
  }
  return true;
}

LowerTailStats LowerTailStats::Of(std::vector<double> values) {
  LowerTailStats s;
  s.count = static_cast<long>(values.size());
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / values.size();
  auto rank = [&](double p) {  // nearest rank, as SampleStats
    const auto idx = static_cast<size_t>(std::max(1.0, std::ceil(p * values.size()))) - 1;
    return values[std::min(idx, values.size() - 1)];
  };
  s.min = values.front();
  s.p5 = rank(0.05);
  s.p50 = rank(0.50);
  return s;
}

std::pair<double, double> WilsonInterval(int k, int n, double z) {
  if (n < 0 || k < 0 || k > n || !(z > 0) || !std::isfinite(z)) {
    throw std::invalid_argument("WilsonInterval: needs 0 <= k <= n and z > 0 (k = " +
                                std::to_string(k) + ", n = " + std::to_string(n) + ")");
  }
  if (n == 0) return {0.0, 1.0};
  const double nn = n, p = k / nn, z2 = z * z;
  const double denominator = 1.0 + z2 / nn;
  const double center = (p + z2 / (2.0 * nn)) / denominator;
  const double half = z / denominator * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn));
  // At k = 0 (k = n) the bound is 0 (1) exactly; do not leave rounding residue.
  const double low = k == 0 ? 0.0 : std::max(0.0, center - half);
  const double high = k == n ? 1.0 : std::min(1.0, center + half);
  return {low, high};
}

MonteCarloSummary SummarizeTrials(const std::vector<TrialOutcome>& trials) {
  MonteCarloSummary s;
  s.trials = static_cast<int>(trials.size());
  std::vector<double> makespans, clearances, solve_p50, solve_p95;
  for (const TrialOutcome& t : trials) {
    if (t.interrupted) {
      ++s.interrupted_trials;
      continue;
    }
    if (t.failed) {
      ++s.failed_trials;
      continue;
    }
    const RunMetrics& m = t.metrics;
    ++s.completed_trials;
    if (m.collisions > 0) ++s.collision_trials;
    s.collisions += m.collisions;
    if (m.all_reached) {
      ++s.all_reached_trials;
      if (m.makespan_s) makespans.push_back(*m.makespan_s);
    }
    std::optional<double> clearance = m.min_agent_clearance_m;
    if (m.min_obstacle_clearance_m) {
      clearance = clearance ? std::min(*clearance, *m.min_obstacle_clearance_m)
                            : *m.min_obstacle_clearance_m;
    }
    if (clearance) clearances.push_back(*clearance);
    if (m.solve_time_ms.count > 0) {
      solve_p50.push_back(m.solve_time_ms.p50);
      solve_p95.push_back(m.solve_time_ms.p95);
      s.solve_time_max_ms = std::max(s.solve_time_max_ms, m.solve_time_ms.max);
      s.solves += m.solve_time_ms.count;
    }
    s.solver_failures += m.solver_failures;
  }
  s.trials -= s.interrupted_trials;
  if (s.completed_trials > 0) {
    s.collision_probability = static_cast<double>(s.collision_trials) / s.completed_trials;
  }
  std::tie(s.ci95_low, s.ci95_high) = WilsonInterval(s.collision_trials, s.completed_trials);
  s.makespan_s = SampleStats::Of(std::move(makespans));
  s.min_clearance_m = LowerTailStats::Of(std::move(clearances));
  s.solve_time_p50_ms = SampleStats::Of(std::move(solve_p50));
  s.solve_time_p95_ms = SampleStats::Of(std::move(solve_p95));
  return s;
}

MonteCarloResult RunMonteCarlo(const Scenario& scenario, const MonteCarloOptions& options) {
  RequireValid(options, "RunMonteCarlo");
  const auto wall_start = std::chrono::steady_clock::now();

  MonteCarloResult result;
  result.trials.resize(options.trials);
  Scenario base = scenario;
  base.controller.threads = 1;  // the trials are the parallel unit
  RunOptions run_options;
  run_options.record_trajectory = false;
  run_options.stop_requested = options.stop_requested;

  std::mutex progress_mutex;
  int done = 0;
  ThreadPool pool(options.threads);
  result.threads = pool.threads();
  // Each call writes only its own trial: the outcome does not depend on the scheduling.
  pool.ForEach(options.trials, [&](int k) {
    TrialOutcome& outcome = result.trials[k];
    outcome.trial = k;
    outcome.seed = DeriveSeed(options.base_seed, static_cast<std::uint64_t>(k));
    if (options.stop_requested && options.stop_requested()) {
      outcome.interrupted = true;  // never started
      return;
    }
    try {
      Scenario trial = base;
      trial.simulation.seed = outcome.seed;
      outcome.metrics = RunScenario(trial, run_options).metrics;
      outcome.interrupted = outcome.metrics.interrupted;
    } catch (const std::exception& e) {
      outcome.failed = true;
      outcome.error = e.what();
    } catch (...) {  // a thread-pool task must not throw: whatever failed, the trial failed
      outcome.failed = true;
      outcome.error = "unknown exception";
    }
    if (options.progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      options.progress(++done, options.trials);
    }
  });
  result.summary = SummarizeTrials(result.trials);
  result.interrupted = result.summary.interrupted_trials > 0;
  result.wall_time_s = SecondsSince(wall_start);
  return result;
}

}  // namespace swarmpc
