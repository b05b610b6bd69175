// The ORCA-MPC benchmark (`swarmpc bench orca`): the per-drone step of the
// decentralised controller with its 10 neighbours at horizon 20, and the wall time of a whole
// control step as the swarm grows, flown closed loop on the nonlinear plant.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/scenario/scenario.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {

/// Settings of `RunOrcaBenchmark`. Every flight is the built-in `sphere-swap-32` (its weights,
/// limits and 10 Hz control) with the overrides of `OrcaBenchmarkOverrides`: N drones on a
/// Fibonacci sphere whose radius r = spacing·√(N / 4π) keeps the area per drone at spacing²,
/// each flying to its antipodal point through the centre.
struct OrcaBenchmarkOptions {
  // --- the per-drone case (the target) ---
  /// Drones of the per-drone case, ≥ max_neighbors + 1 so that every drone can have K
  /// neighbours; at 64 and the default spacing (r 8.5 m) every drone senses more than K
  /// within its sensing radius, so each problem holds exactly K neighbours.
  int drone_case_agents = 64;
  /// Control steps flown in the per-drone case, ≥ 1 (80 = 8 s: the approach, the crowd at the
  /// centre and most of the way out).
  int drone_case_steps = 80;
  /// Drones of the per-drone case whose QPs are also solved by `reference_solver`, every step
  /// (0 ≤ n ≤ drone_case_agents; 0 skips the reference). IPOPT takes about 0.1 s per QP.
  int reference_drones = 4;
  std::string reference_solver = "ipopt";  ///< same-run baseline backend (`MakeQpSolver`)

  // --- the scaling case ---
  std::vector<int> sizes = {16, 64, 256, 1024};  ///< swarm sizes, each 2..10000
  /// Worker threads of the controller (`ControllerSpec::threads`), each 0..1024 (0: one per
  /// core). The flights are identical for every thread count; only their speed differs.
  std::vector<int> threads = {1, 2};
  /// Control steps flown per (size, threads), ≥ 1: from rest, the first 3 s of the swap.
  int scaling_steps = 30;

  // --- shared ---
  /// [m] √(area per drone) on the start sphere, ≥ 1; default: sphere-swap-32's density
  /// (32 drones on 6 m), at which the built-in flies without collision.
  double spacing = 3.76;
  int horizon = 20;                ///< MPC horizon N, 1..200
  int max_neighbors = 10;          ///< K, 1..64: `OrcaSpec::max_neighbors`
  double sensing_radius = 10.0;    ///< [m] > 0: `OrcaSpec::sensing_radius`
  std::string solver = "riccati";  ///< the controller's QP backend
  /// The per-drone case flown again with each of these risk types (`RiskSpec`, its
  /// default α, θ and 10 samples per look-ahead step; no reference solver), against the
  /// deterministic per-drone case of the same run.
  std::vector<RiskType> risks;

  bool IsValid(std::string* error) const;
};

/// The `--set` overrides of `sphere-swap-32` that give the flight of `agents` drones with
/// `threads` controller threads: `swarmpc run sphere-swap-32 --set <each>` flies the same case.
std::vector<std::string> OrcaBenchmarkOverrides(const OrcaBenchmarkOptions& options, int agents,
                                                int threads,
                                                RiskType risk = RiskType::kDeterministic);
/// That scenario (throws ScenarioError for options the scenario format rejects).
Scenario OrcaBenchmarkScenario(const OrcaBenchmarkOptions& options, int agents, int threads,
                               RiskType risk = RiskType::kDeterministic);
/// Radius of the start sphere of `agents` drones [m]: spacing·√(agents / 4π).
double OrcaBenchmarkSphereRadius(const OrcaBenchmarkOptions& options, int agents);

/// A closed loop of `OrcaMpc` on the nonlinear plant: one `MultirotorPlant` and the mixer per
/// drone at the scenario's physics rate, perfect sensing, no wind — the plant of `Simulator`
/// without its all-pairs safety monitor (O(N²) every physics step, which would dominate at
/// 1024 drones). Per control step: measure, `OrcaMpc::Step` (timed), apply, advance dt.
class OrcaBenchmarkFlight {
 public:
  /// Throws std::invalid_argument when the controller cannot be built from `scenario`.
  explicit OrcaBenchmarkFlight(const Scenario& scenario);
  ~OrcaBenchmarkFlight();

  /// One control step; returns the controller's result for it.
  const OrcaMpcResult& Step();

  int num_agents() const;
  int steps() const { return steps_; }  ///< control steps flown so far
  /// Wall time of the last `OrcaMpc::Step` [s]: index build and every drone's step.
  double last_step_wall_s() const { return last_step_wall_s_; }
  /// CPU time of the whole process during the last `OrcaMpc::Step` [s] (all its threads;
  /// `std::clock`): CPU / wall is the number of cores the step actually got.
  double last_step_cpu_s() const { return last_step_cpu_s_; }
  /// The states the last step was computed from (one per drone).
  const std::vector<State>& last_measured() const { return measured_; }
  /// Smallest distance between two drone centres at the last step, minus 2 body radii [m]
  /// (O(N log N) with a k-d tree).
  double last_min_clearance() const;
  const OrcaMpc& mpc() const { return *mpc_; }
  const Scenario& scenario() const { return scenario_; }

 private:
  struct Plants;
  Scenario scenario_;
  std::unique_ptr<OrcaMpc> mpc_;
  std::unique_ptr<Plants> plants_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
  OrcaMpcResult result_;
  double last_step_wall_s_ = 0.0;
  double last_step_cpu_s_ = 0.0;
  int steps_ = 0;
};

/// The per-drone case: one thread, every drone's step of every control step.
struct OrcaDroneCaseResult {
  int agents = 0, steps = 0, horizon = 0, max_neighbors = 0;
  RiskType risk = RiskType::kDeterministic;
  /// Largest risk tightening of each drone's rows per step [m] (`OrcaMpc::last_max_margin`).
  SampleStats max_margin_m;
  double sphere_radius_m = 0.0;
  std::vector<std::string> overrides;  ///< of `sphere-swap-32`, see `OrcaBenchmarkOverrides`
  /// Per drone per control step [ms]: `OrcaMpcResult::solve_times_s`, the drone's whole step
  /// (predictions, neighbour query, ORCA rows, QP solve, fallback bookkeeping).
  SampleStats step_ms;
  SampleStats neighbors;   ///< neighbours in each problem (`OrcaMpcResult::neighbors`)
  long full_problems = 0;  ///< problems with exactly max_neighbors neighbours (of step_ms.count)
  int min_neighbors = 0;   ///< fewest neighbours in any problem
  /// The split of the step, measured beside the controller in the same run on the same data:
  /// each drone's QP (`OrcaMpc::last_qp`) solved again by a shadow solver of the controller's
  /// backend that is warm-started as the controller is (its own previous solution shifted by
  /// one stage; a cold retry after a failed warm solve), and each drone's neighbour query
  /// (`NeighborIndex::Nearest` on the same positions).
  SampleStats qp_ms, qp_iterations, query_ms;
  /// step − QP − query per sample [ms]: predictions, ORCA planes (N·K of them), row writes,
  /// the warm-start shift and the copies of the plan.
  SampleStats rest_ms;
  int fallbacks = 0;             ///< drone-steps on which the fallback flew
  double min_clearance_m = 0.0;  ///< smallest `last_min_clearance` over the steps

  /// Same-run baseline: `reference_solver` on the very QPs of `reference_drones` drones (every
  /// step, warm-started the same way), against the shadow solves of those same QPs.
  std::string reference_solver;
  int reference_drones = 0;
  SampleStats reference_qp_ms, reference_iterations;
  SampleStats candidate_qp_ms_same_problems;
  int reference_failures = 0;
  /// reference_qp_ms.p50 / candidate_qp_ms_same_problems.p50 (0 without a reference).
  double reference_speedup = 0.0;
};

/// Figures for context: the target and the Python prototype (not measured here).
inline constexpr double kOrcaTargetMedianMs = 0.5;
inline constexpr double kOrcaPrototypeStepMs = 60.0;
/// The target for the risk-aware QP (10 samples, 10 neighbours, horizon 20).
inline constexpr double kOrcaRiskTargetMedianMs = 2.0;

/// One (size, threads) of the scaling case.
struct OrcaScalingRow {
  int agents = 0, threads = 0, steps = 0;
  double sphere_radius_m = 0.0;
  SampleStats step_wall_ms;   ///< `OrcaBenchmarkFlight::last_step_wall_s` per control step [ms]
  SampleStats drone_step_ms;  ///< per drone per control step [ms]
  double mean_neighbors = 0.0;
  int fallbacks = 0;
  double min_clearance_m = 0.0;
  /// Σ CPU time / Σ wall time of the steps: the cores the controller actually got (on a shared
  /// host a second thread helps only when a second core is free).
  double cores_used = 0.0;
  /// step_wall_ms.p50 / that of the first size with the same thread count.
  double growth = 0.0;
  /// The first thread count's step_wall_ms.p50 at the same size / this one's.
  double thread_speedup = 0.0;
};

struct OrcaBenchmarkResult {
  OrcaBenchmarkOptions options;
  OrcaDroneCaseResult drone_case;
  std::vector<OrcaDroneCaseResult> risk_cases;  ///< one per `OrcaBenchmarkOptions::risks`
  std::vector<OrcaScalingRow> scaling;          ///< sizes in order, thread counts within each size
};

/// Optional progress messages ("per-drone case: step 10 / 80", ...); may be empty.
using OrcaBenchmarkProgress = std::function<void(const std::string&)>;

/// Flies the per-drone case, then every (size, threads) of the scaling case, in this run.
/// Complexity of one control step of N drones, horizon T, K neighbours: the k-d tree build
/// O(N log N); then per drone the query O(log N + K), T·K ORCA planes and one structured QP of
/// O(T·((nx + nu)³ + K·nx²)) per interior-point iteration. So the step is
/// O(N log N + N·(log N + per-drone work)), the per-drone part spread over the threads: about
/// linear in N as long as every drone has K neighbours.
/// Throws std::invalid_argument for invalid options or an unavailable backend.
OrcaBenchmarkResult RunOrcaBenchmark(const OrcaBenchmarkOptions& options,
                                     const OrcaBenchmarkProgress& progress = {});

/// The `--json` document: {"options", "target_median_ms", "prototype_step_ms", "drone_case":
/// {...}, "scaling": [{"agents", "threads", "step_wall_ms": {"median", "p95", ...}, "growth",
/// "thread_speedup", ...}]}.
std::string OrcaBenchmarkJson(const OrcaBenchmarkResult& result);

}  // namespace swarmpc
