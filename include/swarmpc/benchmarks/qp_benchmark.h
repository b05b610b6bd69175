// The closed-loop QP benchmark: the firefly tracking QP with moving half-planes, a
// closed-loop MPC sequence of stored instances, and the timing of two backends on them.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/qp/ocp_qp.h"
#include "swarmpc/qp/ocp_qp_dump.h"
#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// One QP family of the benchmark: the firefly tracking QP of `TrackingMpc` (ZOH hover model,
/// dt 0.1 s, soft state bounds, hard input bounds, LQR terminal cost) at horizon N, with the
/// first `constraints_per_stage` of the four moving half-planes of `QpBenchmarkHalfPlanes` as
/// general rows on the positions of stages 1..N.
struct QpBenchmarkCase {
  int horizon = 20;               ///< N, 1 ≤ N ≤ 1000
  int constraints_per_stage = 4;  ///< 0 ≤ ng ≤ 4 half-planes per stage 1..N
  /// Soft half-planes: slack penalty ½ w_l2 s² + w_l1 s (weights in
  /// `QpBenchmarkSequenceOptions`); hard otherwise. Meaningless (and reported false) for ng = 0.
  bool soft = true;

  /// "N20-g4-soft", "N20-g4-hard", "N20-g0".
  std::string Name() const;
  bool IsValid(std::string* error) const;
};

/// The standard cases of `swarmpc bench qp`: for each horizon, g0, g4-soft and g4-hard.
std::vector<QpBenchmarkCase> StandardQpBenchmarkCases(const std::vector<int>& horizons);

/// A half-plane n·p ≤ b on the position p [m] (world frame, z up); n is a unit vector.
struct PositionHalfPlane {
  Vec3 normal = Vec3::UnitX();
  double offset = 0.0;  ///< b [m]
};

/// Start and goal of the benchmark flight (hover at rest, yaw 0): about 6.2 m apart.
inline const Vec3 kQpBenchmarkStart = Vec3(0.0, 0.0, 1.0);
inline const Vec3 kQpBenchmarkGoal = Vec3(6.0, 1.0, 1.5);

/// The four moving half-planes at time t [s] (t ≥ 0), in this order:
///   0 receding wall ahead:      x ≤ 1.5 + 0.8 t (the drone wants 1.5 m/s; active while the
///                               wall is between the drone and the goal, until t ≈ 5.6 s);
///   1 side wall sliding in:     y ≤ max(2 − 0.25 t, −0.5) (cuts the goal's y = 1 from t = 4 s);
///   2 sloped ceiling lowering:  (0.25 x + z)/‖(0.25, 0, 1)‖ ≤ (2.7 − 0.05 t)/‖(0.25, 0, 1)‖
///                               (the goal, 0.25·6 + 1.5 = 3, is always above it);
///   3 swinging gate:            n(φ)·(p − (4, −1.5, 0)) ≤ 0, n = (cos φ, sin φ, 0),
///                               φ = −π/2 + min(0.2 t, 1.4) rad (a barrier hinged at x 4, y −1.5
///                               that swings shut in front of the goal and stops at t = 7 s).
/// Stage k of the MPC step at time t uses the half-planes at t + k dt (their known motion).
std::vector<PositionHalfPlane> QpBenchmarkHalfPlanes(double t);

/// How the closed loop propagates the state between MPC steps.
enum class QpBenchmarkPlant {
  kLinear,     ///< x⁺ = A x + B u0: the MPC's own model (the next x0 is the plan's x1)
  kNonlinear,  ///< the nonlinear model (2.6), RK4 with 10 substeps over dt, input u_eq + u0
};

const char* ToString(QpBenchmarkPlant plant);

/// How the closed-loop sequence is generated.
struct QpBenchmarkSequenceOptions {
  int steps = 100;                  ///< MPC steps = stored instances, ≥ 1
  std::string generator = "ipopt";  ///< backend (by `MakeQpSolver` name) that flies the loop
  /// Nonlinear by default: model mismatch, as in flight, so the shifted warm start is good but
  /// not exact.
  QpBenchmarkPlant plant = QpBenchmarkPlant::kNonlinear;
  /// Slack penalty of soft half-planes (as the state bounds of the tracking MPC), each ≥ 0 and
  /// not both zero.
  double half_plane_l2 = 1e4, half_plane_l1 = 1e3;
  /// Options of the generator's solves (warm-started from the shifted previous solution when
  /// `warm_start`).
  QpSolverOptions solver_options;

  bool IsValid(std::string* error) const;
};

/// A stored closed-loop sequence: instance i is the QP of MPC step i (time i·dt).
struct QpBenchmarkSequence {
  QpBenchmarkCase bench_case;
  QpBenchmarkSequenceOptions options;
  std::vector<OcpQp> instances;
  /// The generator's solve of each instance (its u0 flew the loop; on a failed solve the
  /// tracking MPC's braking fallback flew instead).
  std::vector<OcpQpSolution> generator_solutions;
  std::vector<QpSummary> generator_summaries;
  /// Number of general rows active (value within 1e-6 of d_hi, or beyond) in each generator
  /// solution, summed over stages.
  std::vector<int> active_rows;
  int generator_failures = 0;  ///< generator solves that did not end kSolved
};

/// Builds the base QP from `TrackingMpc` (firefly preset, `TrackingMpcOptions` defaults, horizon
/// N), adds the half-plane rows, and flies `options.steps` MPC steps from `kQpBenchmarkStart` at
/// rest toward `kQpBenchmarkGoal`. At step i: x0 = current state, q_k = −Q_k x_ref
/// (x_ref = hover at the goal, as `TrackingMpc::Step`), half-plane offsets at t = i dt + k dt;
/// the instance is stored, solved by the generator (warm-started from its previous solution
/// shifted by one stage, `ShiftOcpQpSolution`), and its first input propagates the state.
/// Deterministic: the same case and options give bit-identical instances.
/// Throws std::invalid_argument for an invalid case or options or an unavailable generator.
QpBenchmarkSequence GenerateQpBenchmarkSequence(const QpBenchmarkCase& bench_case,
                                                const QpBenchmarkSequenceOptions& options);

/// Number of general rows of `solution` with value ≥ d_hi − tol or ≤ d_lo + tol.
int CountActiveGeneralRows(const OcpQp& qp, const OcpQpSolution& solution, double tol = 1e-6);

/// Options of `RunQpBenchmark`.
struct QpBenchmarkRunOptions {
  /// Warm: each backend starts from its own solution of the previous instance, shifted by one
  /// stage (`ShiftOcpQpSolution`); instance 0 has none (a cold start, as the first MPC step).
  /// Cold: `QpSolverOptions::warm_start` = false and a fresh solution object every solve.
  bool warm_start = true;
  QpSolverOptions solver_options;  ///< for both backends; `warm_start` is overridden
  /// Passes of the candidate over the whole sequence (≥ 1): the first before the reference's
  /// one pass, the others after it; its timing statistics are over all of them.
  int candidate_passes = 3;
};

/// One backend's measurements on a sequence.
struct QpBackendStats {
  std::string solver;
  /// Steady-clock wall time around `Solve` [ms]: per instance, pass after pass (the
  /// candidate's passes, see `QpBenchmarkRunOptions::candidate_passes`). The other lists are
  /// per instance (first pass).
  std::vector<double> solve_ms;
  std::vector<int> iterations;
  std::vector<QpStatus> status;
  std::vector<double> objective;
  std::vector<Eigen::VectorXd> first_input;  ///< u0 of each solution
  /// Nearest-rank median and 95th percentile, mean and max of `solve_ms` [ms].
  double median_ms = 0.0, p95_ms = 0.0, mean_ms = 0.0, max_ms = 0.0;
  double mean_iterations = 0.0;
  int max_iterations = 0;
  int failures = 0;  ///< solves that did not end kSolved
  /// `RiccatiFlopsPerIteration` of the instances for the "riccati" backend; 0 = not known.
  double flops_per_iteration = 0.0;
  /// Σ flops·iterations / Σ time [GFlop/s] when `flops_per_iteration` is known, else 0.
  double gflops = 0.0;
};

/// Both backends on the same stored instances, in the same run.
struct QpBenchmarkResult {
  std::string name;  ///< case name + "-warm" / "-cold", e.g. "N20-g4-soft-warm"
  QpBenchmarkCase bench_case;
  bool warm_start = true;
  int steps = 0;
  QpBackendStats candidate;  ///< "swarmpc" in the JSON
  QpBackendStats reference;  ///< "ipopt" in the JSON
  double speedup = 0.0;      ///< reference.median_ms / candidate.median_ms (0 if undefined)
  /// Agreement over the instances both solved: max |f_c − f_r| / max(1, |f_r|) and
  /// max ‖u0_c − u0_r‖∞, with the step where each occurs (−1 when none compared).
  double max_objective_rel_diff = 0.0, max_first_input_diff = 0.0;
  int worst_objective_step = -1, worst_input_step = -1;
  int compared = 0;
  int generator_failures = 0;  ///< copied from the sequence
};

/// True when `MakeQpSolver(name)` returns a backend.
bool QpSolverAvailable(const std::string& name);

/// Times `candidate` and `reference` (backend names) on every instance of `sequence`: each
/// backend solves the sequence in passes of its own (a warm chain, as in an MPC), the
/// candidate `options.candidate_passes` times around the reference's one pass, all in the same
/// run. One solver object per backend for the whole run. Throws std::invalid_argument for an
/// unavailable backend or invalid options; failed solves are counted, not thrown.
QpBenchmarkResult RunQpBenchmark(const QpBenchmarkSequence& sequence, const std::string& candidate,
                                 const std::string& reference,
                                 const QpBenchmarkRunOptions& options);

/// The `--json` document: {"cases": [{"name", "horizon", "constraints_per_stage", "soft",
/// "warm_start", "steps", "swarmpc": {...}, "ipopt": {...}, "speedup", ...}]}; see docs/cli.md.
std::string QpBenchmarkJson(const std::vector<QpBenchmarkResult>& results);

/// Writes `sequence` to `directory`/<case name>/: step_000.txt … (one `WriteOcpQpDump` per
/// instance) and generator.csv (step, status, iterations, objective, u0 of the generator).
/// Creates the directories. Returns false with a message in `error` when a file cannot be
/// written.
bool WriteQpBenchmarkDump(const QpBenchmarkSequence& sequence, const std::string& directory,
                          std::string* error);

}  // namespace swarmpc
