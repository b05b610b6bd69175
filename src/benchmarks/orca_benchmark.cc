// `RunOrcaBenchmark` (include/swarmpc/benchmarks/orca_benchmark.h). The file is not called
// orca_benchmark.cc: the build takes *_benchmark.cc for Google Benchmark programs.
#include "swarmpc/benchmarks/orca_benchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "swarmpc/common/check.h"
#include "swarmpc/dynamics/mixer.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/nlp/qp_solvers.h"
#include "swarmpc/risk/risk_measures.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/sim/multirotor_plant.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kBaseScenario = "sphere-swap-32";

double Ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

bool QpBackendAvailable(const std::string& name) { return MakeQpSolver(name) != nullptr; }

/// A solver beside the controller that solves a drone's QP again, warm-started exactly as
/// `OrcaQpProblem::Solve` does: its own previous solution shifted by one stage, a cold retry
/// after a failed warm solve.
struct ShadowSolver {
  std::unique_ptr<QpSolver> solver;
  OcpQpSolution solution;
  bool have_warm = false;

  /// Solves `qp`; returns the wall time [ms] (shift and retry included) and the iterations.
  double Solve(const OcpQp& qp, const QpSolverOptions& base, int* iterations, bool* ok) {
    const Clock::time_point start = Clock::now();
    QpSolverOptions options = base;
    options.warm_start = have_warm;
    if (have_warm) ShiftOcpQpSolution(qp.x0, &solution);
    QpSummary summary = solver->Solve(qp, options, &solution);
    int total = summary.iterations;
    if (!summary.ok() && options.warm_start) {
      options.warm_start = false;
      summary = solver->Solve(qp, options, &solution);
      total += summary.iterations;
    }
    const double ms = Ms(start);
    have_warm = summary.ok();
    *iterations = total;
    *ok = summary.ok();
    return ms;
  }
};

void Report(const OrcaBenchmarkProgress& progress, const std::string& message) {
  if (progress) progress(message);
}

}  // namespace

// --- options ---------------------------------------------------------------------------------

bool OrcaBenchmarkOptions::IsValid(std::string* error) const {
  if (max_neighbors < 1 || max_neighbors > 64) {
    return Invalid(error, "max_neighbors must be in 1..64, got " + std::to_string(max_neighbors));
  }
  if (drone_case_agents < max_neighbors + 1 || drone_case_agents > 10000) {
    return Invalid(error, "drone_case_agents must be in " + std::to_string(max_neighbors + 1) +
                              "..10000 (every drone needs max_neighbors others), got " +
                              std::to_string(drone_case_agents));
  }
  if (drone_case_steps < 1) return Invalid(error, "drone_case_steps must be >= 1");
  if (reference_drones < 0 || reference_drones > drone_case_agents) {
    return Invalid(error, "reference_drones must be in 0..drone_case_agents (" +
                              std::to_string(drone_case_agents) + "), got " +
                              std::to_string(reference_drones));
  }
  if (sizes.empty()) return Invalid(error, "sizes: give at least one swarm size");
  for (int n : sizes) {
    if (n < 2 || n > 10000) {
      return Invalid(error, "size " + std::to_string(n) + " is not in 2..10000");
    }
  }
  if (threads.empty()) return Invalid(error, "threads: give at least one thread count");
  for (int t : threads) {
    if (t < 0 || t > 1024) {
      return Invalid(error,
                     "thread count " + std::to_string(t) + " is not in 0..1024 (0: one per core)");
    }
  }
  if (scaling_steps < 1) return Invalid(error, "scaling_steps must be >= 1");
  if (!(spacing >= 1.0) || !std::isfinite(spacing)) return Invalid(error, "spacing must be >= 1 m");
  if (horizon < 1 || horizon > 200) return Invalid(error, "horizon must be in 1..200");
  if (!(sensing_radius > 0) || !std::isfinite(sensing_radius)) {
    return Invalid(error, "sensing_radius must be > 0");
  }
  if (solver.empty()) return Invalid(error, "solver: empty backend name");
  if (reference_drones > 0 && reference_solver.empty()) {
    return Invalid(error, "reference_solver: empty backend name");
  }
  return true;
}

double OrcaBenchmarkSphereRadius(const OrcaBenchmarkOptions& options, int agents) {
  return options.spacing * std::sqrt(static_cast<double>(agents) / (4.0 * std::numbers::pi));
}

std::vector<std::string> OrcaBenchmarkOverrides(const OrcaBenchmarkOptions& options, int agents,
                                                int threads, RiskType risk) {
  const double r = OrcaBenchmarkSphereRadius(options, agents);
  const double side = r + 5.0;  // flight volume: 5 m around the sphere, 3 m above the ground
  const double zc = r + 3.0;
  return {
      "agents.0.count=" + std::to_string(agents),
      "agents.0.radius=" + Num(r),
      "agents.0.center=[0,0," + Num(zc) + "]",
      "world.bounds.min=[" + Num(-side) + "," + Num(-side) + ",0]",
      "world.bounds.max=[" + Num(side) + "," + Num(side) + "," + Num(2.0 * zc) + "]",
      "controller.horizon=" + std::to_string(options.horizon),
      "controller.solver=" + options.solver,
      "controller.threads=" + std::to_string(threads),
      "controller.orca.max_neighbors=" + std::to_string(options.max_neighbors),
      "controller.orca.sensing_radius=" + Num(options.sensing_radius),
      "controller.risk.type=" + std::string(RiskTypeName(risk)),
  };
}

Scenario OrcaBenchmarkScenario(const OrcaBenchmarkOptions& options, int agents, int threads,
                               RiskType risk) {
  std::vector<ScenarioOverride> overrides;
  for (const std::string& s : OrcaBenchmarkOverrides(options, agents, threads, risk)) {
    overrides.push_back(ParseOverride(s));
  }
  return LoadScenario(kBaseScenario, overrides);
}

// --- the closed loop ---------------------------------------------------------------------------

struct OrcaBenchmarkFlight::Plants {
  explicit Plants(const Scenario& s) : mixer(s.vehicle) {
    PlantOptions po;
    po.rotor_dynamics = s.simulation.rotor_dynamics;
    po.drag = s.simulation.drag;
    physics_dt = 1.0 / s.simulation.rate;
    steps_per_tick =
        std::max(1, static_cast<int>(std::lround(s.controller.dt * s.simulation.rate)));
    plants.reserve(s.agents.size());
    for (const AgentSpec& a : s.agents) {
      plants.emplace_back(s.vehicle, po);
      plants.back().Reset(a.start, a.start_yaw);
    }
  }
  Mixer mixer;
  std::vector<MultirotorPlant> plants;
  Eigen::VectorXd omega;
  double physics_dt = 1e-3;
  int steps_per_tick = 100;
};

OrcaBenchmarkFlight::OrcaBenchmarkFlight(const Scenario& scenario) : scenario_(scenario) {
  const int n = static_cast<int>(scenario.agents.size());
  mpc_ =
      std::make_unique<OrcaMpc>(scenario.vehicle, scenario.world, n, OrcaMpcOptionsFor(scenario));
  plants_ = std::make_unique<Plants>(scenario);
  measured_.resize(static_cast<size_t>(n));
  goals_.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) goals_[static_cast<size_t>(i)] = scenario.agents[i].goal;
}

OrcaBenchmarkFlight::~OrcaBenchmarkFlight() = default;

int OrcaBenchmarkFlight::num_agents() const { return mpc_->num_agents(); }

const OrcaMpcResult& OrcaBenchmarkFlight::Step() {
  Plants& p = *plants_;
  const size_t n = measured_.size();
  for (size_t i = 0; i < n; ++i) measured_[i] = p.plants[i].AsModelState();
  const double time = steps_ * scenario_.controller.dt;
  const std::clock_t cpu_start = std::clock();
  const Clock::time_point start = Clock::now();
  result_ = mpc_->Step(measured_, goals_, time);
  last_step_wall_s_ = 1e-3 * Ms(start);
  last_step_cpu_s_ = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  for (size_t i = 0; i < n; ++i) {
    p.mixer.ComputeRotorSpeeds(result_.wrenches[i], &p.omega);
    p.plants[i].SetRotorSetpoints(p.omega);
  }
  for (size_t i = 0; i < n; ++i) {
    for (int s = 0; s < p.steps_per_tick; ++s) p.plants[i].Step(p.physics_dt, Vec3::Zero());
  }
  ++steps_;
  return result_;
}

double OrcaBenchmarkFlight::last_min_clearance() const {
  const size_t n = measured_.size();
  if (n < 2) return kInf;
  std::vector<Vec3> positions(n);
  for (size_t i = 0; i < n; ++i) positions[i] = Position(measured_[i]);
  NeighborIndex index;
  index.Build(positions);
  std::vector<int> nearest;
  double best = kInf;
  for (size_t i = 0; i < n; ++i) {
    index.Nearest(positions[i], 1, kInf, static_cast<int>(i), &nearest);
    if (!nearest.empty()) {
      best = std::min(best, (positions[i] - positions[static_cast<size_t>(nearest[0])]).norm());
    }
  }
  return best - 2.0 * scenario_.vehicle.body_radius;
}

// --- the two cases ------------------------------------------------------------------------------

namespace {

OrcaDroneCaseResult RunDroneCase(const OrcaBenchmarkOptions& options,
                                 const OrcaBenchmarkProgress& progress, RiskType risk) {
  OrcaDroneCaseResult r;
  r.risk = risk;
  const int n = options.drone_case_agents;
  r.agents = n;
  r.steps = options.drone_case_steps;
  r.horizon = options.horizon;
  r.max_neighbors = options.max_neighbors;
  r.sphere_radius_m = OrcaBenchmarkSphereRadius(options, n);
  r.overrides = OrcaBenchmarkOverrides(options, n, 1, risk);
  r.reference_solver = options.reference_drones > 0 ? options.reference_solver : "";
  r.reference_drones = options.reference_drones;

  OrcaBenchmarkFlight flight(OrcaBenchmarkScenario(options, n, 1, risk));
  const QpSolverOptions qp_options = flight.mpc().options().tracking.solver_options;
  const OrcaSpec& orca = flight.mpc().options().orca;
  std::vector<ShadowSolver> shadow(static_cast<size_t>(n));
  for (ShadowSolver& s : shadow) s.solver = MakeQpSolver(options.solver);
  // The reference drones, spread over the swarm: i = ⌊k·n / R⌋.
  std::vector<int> ref_agents;
  std::vector<ShadowSolver> reference;
  for (int k = 0; k < options.reference_drones; ++k) {
    ref_agents.push_back(static_cast<int>(static_cast<long>(k) * n / options.reference_drones));
    reference.emplace_back();
    reference.back().solver = MakeQpSolver(options.reference_solver);
  }

  std::vector<double> step_ms, neighbors, qp_ms, qp_iterations, query_ms, rest_ms, margins;
  std::vector<double> ref_ms, ref_iterations, cand_same_ms;
  std::vector<double> shadow_ms(static_cast<size_t>(n));
  std::vector<Vec3> positions(static_cast<size_t>(n));
  std::vector<int> found;
  NeighborIndex index;
  r.min_clearance_m = kInf;
  r.min_neighbors = std::numeric_limits<int>::max();
  for (int step = 0; step < r.steps; ++step) {
    if (step % 10 == 0) {
      Report(progress, "per-drone case: " + std::to_string(n) + " drones, step " +
                           std::to_string(step + 1) + " / " + std::to_string(r.steps));
    }
    const OrcaMpcResult& res = flight.Step();
    r.min_clearance_m = std::min(r.min_clearance_m, flight.last_min_clearance());
    const std::vector<State>& measured = flight.last_measured();
    for (size_t i = 0; i < positions.size(); ++i) positions[i] = Position(measured[i]);
    index.Build(positions);
    for (int i = 0; i < n; ++i) {
      const size_t is = static_cast<size_t>(i);
      const Clock::time_point start = Clock::now();
      index.Nearest(positions[is], orca.max_neighbors, orca.sensing_radius, i, &found);
      const double query = Ms(start);
      int iterations = 0;
      bool ok = false;
      const double qp = shadow[is].Solve(flight.mpc().last_qp(i), qp_options, &iterations, &ok);
      const double whole = 1e3 * res.solve_times_s[is];
      shadow_ms[is] = qp;
      step_ms.push_back(whole);
      margins.push_back(flight.mpc().last_max_margin(i));
      neighbors.push_back(res.neighbors[is]);
      r.full_problems += res.neighbors[is] == options.max_neighbors;
      r.min_neighbors = std::min(r.min_neighbors, res.neighbors[is]);
      r.fallbacks += res.fallback[is] != 0;
      qp_ms.push_back(qp);
      qp_iterations.push_back(iterations);
      query_ms.push_back(query);
      rest_ms.push_back(whole - qp - query);
    }
    for (size_t k = 0; k < ref_agents.size(); ++k) {
      const int i = ref_agents[k];
      int iterations = 0;
      bool ok = false;
      ref_ms.push_back(reference[k].Solve(flight.mpc().last_qp(i), qp_options, &iterations, &ok));
      ref_iterations.push_back(iterations);
      r.reference_failures += !ok;
      cand_same_ms.push_back(shadow_ms[static_cast<size_t>(i)]);
    }
  }
  r.step_ms = SampleStats::Of(std::move(step_ms));
  r.max_margin_m = SampleStats::Of(std::move(margins));
  r.neighbors = SampleStats::Of(std::move(neighbors));
  r.qp_ms = SampleStats::Of(std::move(qp_ms));
  r.qp_iterations = SampleStats::Of(std::move(qp_iterations));
  r.query_ms = SampleStats::Of(std::move(query_ms));
  r.rest_ms = SampleStats::Of(std::move(rest_ms));
  r.reference_qp_ms = SampleStats::Of(std::move(ref_ms));
  r.reference_iterations = SampleStats::Of(std::move(ref_iterations));
  r.candidate_qp_ms_same_problems = SampleStats::Of(std::move(cand_same_ms));
  if (r.candidate_qp_ms_same_problems.p50 > 0 && r.reference_qp_ms.count > 0) {
    r.reference_speedup = r.reference_qp_ms.p50 / r.candidate_qp_ms_same_problems.p50;
  }
  return r;
}

OrcaScalingRow RunScalingRow(const OrcaBenchmarkOptions& options, int agents, int threads,
                             const OrcaBenchmarkProgress& progress) {
  OrcaScalingRow row;
  row.agents = agents;
  row.threads = threads;
  row.steps = options.scaling_steps;
  row.sphere_radius_m = OrcaBenchmarkSphereRadius(options, agents);
  Report(progress, "scaling: " + std::to_string(agents) + " drones, " + std::to_string(threads) +
                       " thread" + (threads == 1 ? "" : "s") + ", " + std::to_string(row.steps) +
                       " steps");
  OrcaBenchmarkFlight flight(OrcaBenchmarkScenario(options, agents, threads));
  std::vector<double> wall, drone;
  drone.reserve(static_cast<size_t>(agents) * static_cast<size_t>(row.steps));
  double neighbor_sum = 0.0, cpu_sum = 0.0, wall_sum = 0.0;
  row.min_clearance_m = kInf;
  for (int step = 0; step < row.steps; ++step) {
    const OrcaMpcResult& res = flight.Step();
    wall.push_back(1e3 * flight.last_step_wall_s());
    wall_sum += flight.last_step_wall_s();
    cpu_sum += flight.last_step_cpu_s();
    for (size_t i = 0; i < res.solve_times_s.size(); ++i) {
      drone.push_back(1e3 * res.solve_times_s[i]);
      neighbor_sum += res.neighbors[i];
      row.fallbacks += res.fallback[i] != 0;
    }
    row.min_clearance_m = std::min(row.min_clearance_m, flight.last_min_clearance());
  }
  row.cores_used = wall_sum > 0 ? cpu_sum / wall_sum : 0.0;
  row.mean_neighbors = drone.empty() ? 0.0 : neighbor_sum / static_cast<double>(drone.size());
  row.step_wall_ms = SampleStats::Of(std::move(wall));
  row.drone_step_ms = SampleStats::Of(std::move(drone));
  return row;
}

nlohmann::json StatsJson(const SampleStats& s) {
  return {{"median", s.p50}, {"p95", s.p95}, {"mean", s.mean},
          {"std", s.std},    {"max", s.max}, {"count", s.count}};
}

}  // namespace

OrcaBenchmarkResult RunOrcaBenchmark(const OrcaBenchmarkOptions& options,
                                     const OrcaBenchmarkProgress& progress) {
  RequireValid(options, "bench orca");
  if (!QpBackendAvailable(options.solver)) {
    throw std::invalid_argument("bench orca: QP backend '" + options.solver +
                                "' is not available in this build");
  }
  if (options.reference_drones > 0 && !QpBackendAvailable(options.reference_solver)) {
    throw std::invalid_argument("bench orca: reference QP backend '" + options.reference_solver +
                                "' is not available in this build");
  }
  OrcaBenchmarkResult result;
  result.options = options;
  result.drone_case = RunDroneCase(options, progress, RiskType::kDeterministic);
  for (RiskType risk : options.risks) {
    OrcaBenchmarkOptions risky = options;
    risky.reference_drones = 0;
    Report(progress, "per-drone case with risk type " + std::string(RiskTypeName(risk)));
    result.risk_cases.push_back(RunDroneCase(risky, progress, risk));
  }
  for (int agents : options.sizes) {
    for (int threads : options.threads) {
      result.scaling.push_back(RunScalingRow(options, agents, threads, progress));
    }
  }
  // Ratios within this run: against the first size (same threads) and the first thread count.
  for (OrcaScalingRow& row : result.scaling) {
    for (const OrcaScalingRow& base : result.scaling) {
      if (base.threads == row.threads && base.agents == options.sizes.front() &&
          base.step_wall_ms.p50 > 0) {
        row.growth = row.step_wall_ms.p50 / base.step_wall_ms.p50;
        break;
      }
    }
    for (const OrcaScalingRow& base : result.scaling) {
      if (base.agents == row.agents && base.threads == options.threads.front() &&
          row.step_wall_ms.p50 > 0) {
        row.thread_speedup = base.step_wall_ms.p50 / row.step_wall_ms.p50;
        break;
      }
    }
  }
  return result;
}

std::string OrcaBenchmarkJson(const OrcaBenchmarkResult& result) {
  const OrcaBenchmarkOptions& o = result.options;
  const OrcaDroneCaseResult& d = result.drone_case;
  nlohmann::json options = {{"base_scenario", kBaseScenario},
                            {"drone_case_agents", o.drone_case_agents},
                            {"drone_case_steps", o.drone_case_steps},
                            {"reference_drones", o.reference_drones},
                            {"reference_solver", o.reference_solver},
                            {"sizes", o.sizes},
                            {"threads", o.threads},
                            {"scaling_steps", o.scaling_steps},
                            {"spacing_m", o.spacing},
                            {"horizon", o.horizon},
                            {"max_neighbors", o.max_neighbors},
                            {"sensing_radius_m", o.sensing_radius},
                            {"solver", o.solver}};
  nlohmann::json reference = nullptr;
  if (d.reference_drones > 0) {
    reference = {{"solver", d.reference_solver},
                 {"drones", d.reference_drones},
                 {"qp_ms", StatsJson(d.reference_qp_ms)},
                 {"iterations", StatsJson(d.reference_iterations)},
                 {"failures", d.reference_failures},
                 {"candidate_qp_ms", StatsJson(d.candidate_qp_ms_same_problems)},
                 {"speedup", d.reference_speedup}};
  }
  const double median = d.step_ms.p50;
  nlohmann::json drone_case = {
      {"agents", d.agents},
      {"steps", d.steps},
      {"threads", 1},
      {"horizon", d.horizon},
      {"max_neighbors", d.max_neighbors},
      {"sphere_radius_m", d.sphere_radius_m},
      {"overrides", d.overrides},
      {"step_ms", StatsJson(d.step_ms)},
      {"neighbors", StatsJson(d.neighbors)},
      {"full_problems", d.full_problems},
      {"min_neighbors", d.min_neighbors},
      {"qp_ms", StatsJson(d.qp_ms)},
      {"qp_iterations", StatsJson(d.qp_iterations)},
      {"query_ms", StatsJson(d.query_ms)},
      {"rest_ms", StatsJson(d.rest_ms)},
      {"fallbacks", d.fallbacks},
      {"min_clearance_m", std::isfinite(d.min_clearance_m) ? nlohmann::json(d.min_clearance_m)
                                                           : nlohmann::json(nullptr)},
      {"target_met", median > 0 && median <= kOrcaTargetMedianMs},
      {"prototype_ratio", median > 0 ? kOrcaPrototypeStepMs / median : 0.0},
      {"reference", reference}};
  nlohmann::json scaling = nlohmann::json::array();
  for (const OrcaScalingRow& row : result.scaling) {
    scaling.push_back({{"agents", row.agents},
                       {"threads", row.threads},
                       {"steps", row.steps},
                       {"sphere_radius_m", row.sphere_radius_m},
                       {"step_wall_ms", StatsJson(row.step_wall_ms)},
                       {"drone_step_ms", StatsJson(row.drone_step_ms)},
                       {"mean_neighbors", row.mean_neighbors},
                       {"fallbacks", row.fallbacks},
                       {"min_clearance_m", std::isfinite(row.min_clearance_m)
                                               ? nlohmann::json(row.min_clearance_m)
                                               : nlohmann::json(nullptr)},
                       {"cores_used", row.cores_used},
                       {"growth", row.growth},
                       {"thread_speedup", row.thread_speedup}});
  }
  nlohmann::json risk_cases = nlohmann::json::array();
  for (const OrcaDroneCaseResult& rc : result.risk_cases) {
    risk_cases.push_back(
        {{"risk", std::string(RiskTypeName(rc.risk))},
         {"overrides", rc.overrides},
         {"step_ms", StatsJson(rc.step_ms)},
         {"qp_ms", StatsJson(rc.qp_ms)},
         {"qp_iterations", StatsJson(rc.qp_iterations)},
         {"rest_ms", StatsJson(rc.rest_ms)},
         {"neighbors", StatsJson(rc.neighbors)},
         {"full_problems", rc.full_problems},
         {"max_margin_m", StatsJson(rc.max_margin_m)},
         {"fallbacks", rc.fallbacks},
         {"ratio_to_deterministic", median > 0 ? rc.step_ms.p50 / median : 0.0},
         {"target_median_ms", kOrcaRiskTargetMedianMs},
         {"target_met", rc.step_ms.p50 > 0 && rc.step_ms.p50 <= kOrcaRiskTargetMedianMs}});
  }
  return nlohmann::json{{"options", options},
                        {"target_median_ms", kOrcaTargetMedianMs},
                        {"prototype_step_ms", kOrcaPrototypeStepMs},
                        {"drone_case", drone_case},
                        {"risk_cases", risk_cases},
                        {"scaling", scaling}}
             .dump(2) +
         "\n";
}

}  // namespace swarmpc
