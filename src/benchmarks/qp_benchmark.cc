#include "swarmpc/benchmarks/qp_benchmark.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "../common/enum_names.h"
#include "swarmpc/common/check.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/nlp/qp_solvers.h"
#include "swarmpc/qp/riccati_qp_solver.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxHalfPlanes = 4;
constexpr int kMaxHorizon = 1000;

// --- closed loop ----------------------------------------------------------------------------

/// One RK4 step of the nonlinear model (2.6) with constant absolute input `u`.
State Rk4(const VehicleParams& vehicle, const State& x, const Input& u, double h) {
  const State k1 = MultirotorDerivative<double>(vehicle, x, u);
  const State k2 = MultirotorDerivative<double>(vehicle, State(x + 0.5 * h * k1), u);
  const State k3 = MultirotorDerivative<double>(vehicle, State(x + 0.5 * h * k2), u);
  const State k4 = MultirotorDerivative<double>(vehicle, State(x + h * k3), u);
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

/// Nearest-rank percentile (as `SampleStats` of the simulation runner) of a non-empty sample.
double NearestRank(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  const auto idx = static_cast<size_t>(std::ceil(p * static_cast<double>(values.size()))) - 1;
  return values[std::min(idx, values.size() - 1)];
}

/// Floating-point operations per iteration of backend `solver` on `qp`, where known. The only
/// call of `RiccatiFlopsPerIteration` (implemented with the structured backend).
double FlopsPerIteration(const std::string& solver, const OcpQp& qp) {
  if (solver != "riccati") return 0.0;
  return RiccatiFlopsPerIteration(qp);
}

struct BackendRun {
  std::unique_ptr<QpSolver> solver;
  OcpQpSolution solution;
  bool have_solution = false;
  QpBackendStats stats;
};

/// Solves `qp` with `run`'s backend, timed; appends the time to the stats, and the iterations,
/// status, objective and first input when `record` (the first pass over a sequence).
void SolveTimed(const OcpQp& qp, const QpSolverOptions& base, bool warm, bool record,
                BackendRun* run) {
  QpSolverOptions options = base;
  options.warm_start = warm && run->have_solution;
  if (options.warm_start) {
    ShiftOcpQpSolution(qp.x0, &run->solution);
  } else {
    run->solution = OcpQpSolution{};
  }
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  const QpSummary summary = run->solver->Solve(qp, options, &run->solution);
  const Clock::time_point stop = Clock::now();
  const OcpQpSolution& s = run->solution;
  const bool ok = summary.ok() && s.u.size() == static_cast<size_t>(qp.horizon()) &&
                  (s.u.empty() || s.u[0].allFinite());
  run->have_solution = ok;
  QpBackendStats& st = run->stats;
  st.solve_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
  if (!record) return;
  st.iterations.push_back(summary.iterations);
  st.status.push_back(ok ? QpStatus::kSolved
                         : (summary.ok() ? QpStatus::kNumericalError : summary.status));
  st.objective.push_back(ok ? s.objective : std::numeric_limits<double>::quiet_NaN());
  st.first_input.push_back(ok && !s.u.empty() ? s.u[0] : Eigen::VectorXd());
}

/// Timing statistics over every timed solve (all passes), iteration and failure counts over
/// the instances (first pass; the passes repeat the same computation).
void Summarise(const std::vector<OcpQp>& instances, QpBackendStats* st) {
  const size_t n = st->iterations.size(), timed = st->solve_ms.size();
  if (n == 0 || timed == 0) return;
  st->median_ms = NearestRank(st->solve_ms, 0.50);
  st->p95_ms = NearestRank(st->solve_ms, 0.95);
  st->max_ms = *std::max_element(st->solve_ms.begin(), st->solve_ms.end());
  double total_ms = 0.0, total_iterations = 0.0;
  for (double ms : st->solve_ms) total_ms += ms;
  for (size_t i = 0; i < n; ++i) {
    total_iterations += st->iterations[i];
    st->max_iterations = std::max(st->max_iterations, st->iterations[i]);
    if (st->status[i] != QpStatus::kSolved) ++st->failures;
  }
  st->mean_ms = total_ms / static_cast<double>(timed);
  st->mean_iterations = total_iterations / static_cast<double>(n);
  // Every instance of a sequence has the same sizes, so one flop count serves all.
  st->flops_per_iteration = FlopsPerIteration(st->solver, instances.front());
  if (st->flops_per_iteration > 0.0 && st->mean_ms > 0.0) {
    st->gflops = st->flops_per_iteration * st->mean_iterations / (st->mean_ms * 1e-3) / 1e9;
  }
}

/// %.17g: every double round-trips (glibc spells the infinities "inf" and "-inf").
std::string CsvNumber(double v) {
  char buffer[32];
  const int n = std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return std::string(buffer, static_cast<size_t>(n));
}

std::string StepFileName(int step, int steps) {
  // Zero-padded to the width of the last step (at least 3) so that names sort by step.
  std::string number = std::to_string(step);
  const size_t width = std::max<size_t>(3, std::to_string(std::max(steps - 1, 0)).size());
  if (number.size() < width) number.insert(0, width - number.size(), '0');
  return std::string("step_") + number + ".txt";
}

nlohmann::json BackendJson(const QpBackendStats& s) {
  nlohmann::json failed = nlohmann::json::array();
  for (size_t i = 0; i < s.status.size(); ++i) {
    if (s.status[i] != QpStatus::kSolved) {
      failed.push_back({{"step", i}, {"status", ToString(s.status[i])}});
    }
  }
  // Mean time over all timed passes per mean iteration count (the passes repeat the same
  // iterations).
  const double ms_per_iteration = s.mean_iterations > 0 ? s.mean_ms / s.mean_iterations : 0.0;
  nlohmann::json j = {{"solver", s.solver},
                      {"median_ms", s.median_ms},
                      {"p95_ms", s.p95_ms},
                      {"mean_ms", s.mean_ms},
                      {"max_ms", s.max_ms},
                      {"iterations", s.mean_iterations},
                      {"max_iterations", s.max_iterations},
                      {"ms_per_iteration", ms_per_iteration},
                      {"failures", s.failures},
                      {"failed_steps", failed}};
  if (s.flops_per_iteration > 0.0) {
    j["flops_per_iteration"] = s.flops_per_iteration;
    j["gflops"] = s.gflops;
  }
  return j;
}

}  // namespace

// --- cases ----------------------------------------------------------------------------------

std::string QpBenchmarkCase::Name() const {
  std::string name = std::string("N") + std::to_string(horizon) + std::string("-g") +
                     std::to_string(constraints_per_stage);
  if (constraints_per_stage > 0) name += soft ? "-soft" : "-hard";
  return name;
}

bool QpBenchmarkCase::IsValid(std::string* error) const {
  if (horizon < 1 || horizon > kMaxHorizon) {
    return Invalid(error, "horizon must be in 1.." + std::to_string(kMaxHorizon) + ", got " +
                              std::to_string(horizon));
  }
  if (constraints_per_stage < 0 || constraints_per_stage > kMaxHalfPlanes) {
    return Invalid(error, "constraints_per_stage must be in 0.." + std::to_string(kMaxHalfPlanes) +
                              ", got " + std::to_string(constraints_per_stage));
  }
  if (error != nullptr) error->clear();
  return true;
}

std::vector<QpBenchmarkCase> StandardQpBenchmarkCases(const std::vector<int>& horizons) {
  std::vector<QpBenchmarkCase> cases;
  for (int n : horizons) {
    cases.push_back({n, 0, false});
    cases.push_back({n, 4, true});
    cases.push_back({n, 4, false});
  }
  return cases;
}

std::vector<PositionHalfPlane> QpBenchmarkHalfPlanes(double t) {
  std::vector<PositionHalfPlane> planes(kMaxHalfPlanes);
  planes[0] = {Vec3::UnitX(), 1.5 + 0.8 * t};
  planes[1] = {Vec3::UnitY(), std::max(2.0 - 0.25 * t, -0.5)};
  const double ceiling_norm = std::hypot(0.25, 1.0);
  planes[2] = {Vec3(0.25, 0.0, 1.0) / ceiling_norm, (2.7 - 0.05 * t) / ceiling_norm};
  const double phi = -0.5 * std::numbers::pi + std::min(0.2 * t, 1.4);
  const Vec3 gate_normal(std::cos(phi), std::sin(phi), 0.0);
  planes[3] = {gate_normal, gate_normal.dot(Vec3(4.0, -1.5, 0.0))};
  return planes;
}

const char* ToString(QpBenchmarkPlant plant) {
  static constexpr EnumName<QpBenchmarkPlant> kPlantNames[] = {
      {QpBenchmarkPlant::kLinear, "linear"},
      {QpBenchmarkPlant::kNonlinear, "nonlinear"},
  };
  return NameIn(kPlantNames, plant, "unknown");
}

bool QpBenchmarkSequenceOptions::IsValid(std::string* error) const {
  if (steps < 1) return Invalid(error, "steps must be at least 1, got " + std::to_string(steps));
  if (!(half_plane_l2 >= 0.0) || !(half_plane_l1 >= 0.0) || !std::isfinite(half_plane_l2) ||
      !std::isfinite(half_plane_l1) || half_plane_l2 + half_plane_l1 <= 0.0) {
    return Invalid(error, "half-plane penalties must be finite, >= 0 and not both zero");
  }
  return solver_options.IsValid(error);
}

// --- generator ------------------------------------------------------------------------------

int CountActiveGeneralRows(const OcpQp& qp, const OcpQpSolution& solution, double tol) {
  int active = 0;
  for (int k = 0; k <= qp.horizon(); ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    if (st.ng() == 0 || static_cast<size_t>(k) >= solution.x.size()) continue;
    Eigen::VectorXd v = st.C * solution.x[static_cast<size_t>(k)];
    if (st.nu() > 0 && static_cast<size_t>(k) < solution.u.size()) {
      v += st.D * solution.u[static_cast<size_t>(k)];
    }
    for (int i = 0; i < st.ng(); ++i) {
      if ((std::isfinite(st.d_hi[i]) && v[i] >= st.d_hi[i] - tol) ||
          (std::isfinite(st.d_lo[i]) && v[i] <= st.d_lo[i] + tol)) {
        ++active;
      }
    }
  }
  return active;
}

QpBenchmarkSequence GenerateQpBenchmarkSequence(const QpBenchmarkCase& bench_case,
                                                const QpBenchmarkSequenceOptions& options) {
  RequireValid(bench_case, "QP benchmark case");
  RequireValid(options, "QP benchmark options");
  std::unique_ptr<QpSolver> solver = MakeQpSolver(options.generator);
  if (!solver) {
    throw std::invalid_argument(std::string("QP benchmark: QP backend '") + options.generator +
                                "' is not available (MakeQpSolver returned none)");
  }

  // The tracking MPC's own QP (firefly preset, default weights and limits).
  const VehicleParams vehicle = FireflyParams();
  TrackingMpcOptions mpc_options;
  mpc_options.horizon = bench_case.horizon;
  const TrackingMpc mpc(vehicle, mpc_options);
  const DiscreteLinearModel& model = mpc.model();
  const double dt = mpc_options.dt;
  const int N = bench_case.horizon;
  const int ng = bench_case.constraints_per_stage;
  OcpQp qp = mpc.qp();

  // Reference: hover at the goal. q_k = −Q_k x_ref on stages 1..N, as TrackingMpc::Step sets it
  // (its Q_k is twice the (2.9) weight, and the last stage carries the LQR terminal weight).
  State x_ref = State::Zero();
  x_ref.segment<3>(kX) = kQpBenchmarkGoal;
  for (int k = 1; k <= N; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    st.q = -(st.Q * x_ref);
    st.C = Eigen::MatrixXd::Zero(ng, st.nx());
    st.D = Eigen::MatrixXd::Zero(ng, st.nu());
    st.d_lo = Eigen::VectorXd::Constant(ng, -kInf);
    st.d_hi = Eigen::VectorXd::Zero(ng);
    if (bench_case.soft && ng > 0) {
      st.d_soft_l2 = Eigen::VectorXd::Constant(ng, options.half_plane_l2);
      st.d_soft_l1 = Eigen::VectorXd::Constant(ng, options.half_plane_l1);
    } else {
      st.d_soft_l2.resize(0);
      st.d_soft_l1.resize(0);
    }
  }

  QpBenchmarkSequence seq;
  seq.bench_case = bench_case;
  seq.bench_case.soft = bench_case.soft && ng > 0;
  seq.options = options;
  seq.instances.reserve(static_cast<size_t>(options.steps));
  seq.generator_solutions.reserve(static_cast<size_t>(options.steps));

  State x = State::Zero();
  x.segment<3>(kX) = kQpBenchmarkStart;
  OcpQpSolution solution;
  bool have_solution = false;
  constexpr int kSubsteps = 10;
  for (int step = 0; step < options.steps; ++step) {
    const double t = step * dt;
    qp.x0 = x;
    for (int k = 1; k <= N && ng > 0; ++k) {
      OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
      const std::vector<PositionHalfPlane> planes = QpBenchmarkHalfPlanes(t + k * dt);
      for (int i = 0; i < ng; ++i) {
        st.C.row(i).segment<3>(kX) = planes[static_cast<size_t>(i)].normal.transpose();
        st.d_hi[i] = planes[static_cast<size_t>(i)].offset;
      }
    }
    seq.instances.push_back(qp);

    QpSolverOptions solver_options = options.solver_options;
    solver_options.warm_start = options.solver_options.warm_start && have_solution;
    if (solver_options.warm_start) {
      ShiftOcpQpSolution(qp.x0, &solution);
    } else {
      solution = OcpQpSolution{};
    }
    const QpSummary summary = solver->Solve(qp, solver_options, &solution);
    const bool ok =
        summary.ok() && solution.u.size() == static_cast<size_t>(N) && solution.u[0].allFinite();
    have_solution = ok;
    if (!ok) ++seq.generator_failures;
    seq.generator_summaries.push_back(summary);
    seq.active_rows.push_back(ok ? CountActiveGeneralRows(qp, solution) : 0);
    seq.generator_solutions.push_back(solution);

    // The first input flies (the braking fallback of the tracking MPC on a failed solve).
    const Input u0 = ok ? Input(solution.u[0]) : Input(mpc.FallbackWrench(x) - model.u_eq);
    if (options.plant == QpBenchmarkPlant::kLinear) {
      x = model.A * x + model.B * u0;
    } else {
      const Input u = model.u_eq + u0;
      for (int i = 0; i < kSubsteps; ++i) x = Rk4(vehicle, x, u, dt / kSubsteps);
    }
  }
  return seq;
}

// --- runner ---------------------------------------------------------------------------------

bool QpSolverAvailable(const std::string& name) { return MakeQpSolver(name) != nullptr; }

QpBenchmarkResult RunQpBenchmark(const QpBenchmarkSequence& sequence, const std::string& candidate,
                                 const std::string& reference,
                                 const QpBenchmarkRunOptions& options) {
  RequireValid(options.solver_options, "QP benchmark");
  if (options.candidate_passes < 1) {
    throw std::invalid_argument("QP benchmark: candidate_passes must be at least 1");
  }
  if (sequence.instances.empty()) throw std::invalid_argument("QP benchmark: empty sequence");
  BackendRun runs[2];
  const std::string names[2] = {candidate, reference};
  for (int b = 0; b < 2; ++b) {
    runs[b].solver = MakeQpSolver(names[b]);
    if (!runs[b].solver) {
      throw std::invalid_argument(std::string("QP benchmark: QP backend '") + names[b] +
                                  "' is not available (MakeQpSolver returned none)");
    }
    runs[b].stats.solver = names[b];
    const size_t n = sequence.instances.size();
    runs[b].stats.solve_ms.reserve(n * static_cast<size_t>(b == 0 ? options.candidate_passes : 1));
    runs[b].stats.iterations.reserve(n);
    runs[b].stats.status.reserve(n);
    runs[b].stats.objective.reserve(n);
    runs[b].stats.first_input.reserve(n);
  }
  // Each backend solves the whole sequence in a pass of its own (the warm chain of an MPC),
  // the candidate `candidate_passes` times around the reference's one pass. Alternating per
  // instance instead put 10–300 ms of IPOPT between every two candidate solves, and that
  // alone made the candidate's solves about 1.5× slower (measured on N20-g4-soft: 0.16 ms
  // median alone, 0.25 ms alternated) — a property of the alternation, not of either solver.
  auto pass = [&](BackendRun* run, bool record) {
    run->have_solution = false;
    for (const OcpQp& qp : sequence.instances) {
      SolveTimed(qp, options.solver_options, options.warm_start, record, run);
    }
  };
  pass(&runs[0], true);
  pass(&runs[1], true);
  for (int p = 1; p < options.candidate_passes; ++p) pass(&runs[0], false);

  QpBenchmarkResult r;
  r.bench_case = sequence.bench_case;
  r.warm_start = options.warm_start;
  r.name = sequence.bench_case.Name() + (options.warm_start ? "-warm" : "-cold");
  r.steps = static_cast<int>(sequence.instances.size());
  r.generator_failures = sequence.generator_failures;
  r.candidate = std::move(runs[0].stats);
  r.reference = std::move(runs[1].stats);
  Summarise(sequence.instances, &r.candidate);
  Summarise(sequence.instances, &r.reference);
  r.speedup = r.candidate.median_ms > 0.0 ? r.reference.median_ms / r.candidate.median_ms : 0.0;
  for (int i = 0; i < r.steps; ++i) {
    const size_t s = static_cast<size_t>(i);
    if (r.candidate.status[s] != QpStatus::kSolved || r.reference.status[s] != QpStatus::kSolved) {
      continue;
    }
    ++r.compared;
    const double f_c = r.candidate.objective[s], f_r = r.reference.objective[s];
    const double df = std::abs(f_c - f_r) / std::max(1.0, std::abs(f_r));
    if (r.worst_objective_step < 0 || df > r.max_objective_rel_diff) {
      r.max_objective_rel_diff = df;
      r.worst_objective_step = i;
    }
    const Eigen::VectorXd& u_c = r.candidate.first_input[s];
    const Eigen::VectorXd& u_r = r.reference.first_input[s];
    const double du = u_c.size() == u_r.size()
                          ? (u_c.size() > 0 ? (u_c - u_r).cwiseAbs().maxCoeff() : 0.0)
                          : kInf;
    if (r.worst_input_step < 0 || du > r.max_first_input_diff) {
      r.max_first_input_diff = du;
      r.worst_input_step = i;
    }
  }
  return r;
}

std::string QpBenchmarkJson(const std::vector<QpBenchmarkResult>& results) {
  nlohmann::json cases = nlohmann::json::array();
  for (const QpBenchmarkResult& r : results) {
    cases.push_back({{"name", r.name},
                     {"horizon", r.bench_case.horizon},
                     {"constraints_per_stage", r.bench_case.constraints_per_stage},
                     {"soft", r.bench_case.soft},
                     {"warm_start", r.warm_start},
                     {"steps", r.steps},
                     {"swarmpc", BackendJson(r.candidate)},
                     {"ipopt", BackendJson(r.reference)},
                     {"speedup", r.speedup},
                     {"compared", r.compared},
                     {"max_objective_rel_diff", r.max_objective_rel_diff},
                     {"worst_objective_step", r.worst_objective_step},
                     {"max_first_input_diff", r.max_first_input_diff},
                     {"worst_input_step", r.worst_input_step},
                     {"generator_failures", r.generator_failures}});
  }
  return nlohmann::json{{"cases", cases}}.dump(2) + "\n";
}

bool WriteQpBenchmarkDump(const QpBenchmarkSequence& sequence, const std::string& directory,
                          std::string* error) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(directory) / sequence.bench_case.Name();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return Invalid(error,
                   dir.string() + ": cannot create directory" + (ec ? ": " + ec.message() : ""));
  }
  const int steps = static_cast<int>(sequence.instances.size());
  const double dt = TrackingMpcOptions{}.dt;
  for (int i = 0; i < steps; ++i) {
    const size_t s = static_cast<size_t>(i);
    const fs::path file = dir / StepFileName(i, steps);
    std::ofstream out(file);
    char comment[512];
    const QpSummary& summary = sequence.generator_summaries[s];
    std::snprintf(comment, sizeof comment,
                  "swarmpc bench qp: case %s, step %d of %d (t = %.1f s), %s plant\n"
                  "generator %s: %s, %d iterations, objective %.17g\n"
                  "format: docs/qp-dump-format.md",
                  sequence.bench_case.Name().c_str(), i, steps, i * dt,
                  ToString(sequence.options.plant), sequence.options.generator.c_str(),
                  ToString(summary.status), summary.iterations, summary.objective);
    WriteOcpQpDump(sequence.instances[s], out, comment);
    out.close();
    if (!out) return Invalid(error, file.string() + ": cannot write");
  }
  const fs::path csv_path = dir / "generator.csv";
  std::ofstream csv(csv_path);
  csv << "step,status,iterations,objective,u0_0,u0_1,u0_2,u0_3,active_rows\n";
  for (int i = 0; i < steps; ++i) {
    const size_t s = static_cast<size_t>(i);
    const QpSummary& summary = sequence.generator_summaries[s];
    const OcpQpSolution& solution = sequence.generator_solutions[s];
    std::string line = std::to_string(i) + "," + ToString(summary.status) + "," +
                       std::to_string(summary.iterations) + ",";
    line += CsvNumber(summary.objective);
    for (int j = 0; j < kNu; ++j) {
      const bool have = !solution.u.empty() && solution.u[0].size() == kNu;
      line += ',';  // (not "," + …: GCC 12 warns falsely with -Wrestrict)
      line += CsvNumber(have ? solution.u[0][j] : std::numeric_limits<double>::quiet_NaN());
    }
    csv << line << ',' << sequence.active_rows[s] << '\n';
  }
  csv.close();
  if (!csv) return Invalid(error, csv_path.string() + ": cannot write");
  if (error != nullptr) error->clear();
  return true;
}

}  // namespace swarmpc
