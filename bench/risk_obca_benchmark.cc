// The decentralised risk-aware OBCA NLP of one drone (mission §5), solved by IPOPT: per-drone
// solve time along a short closed-loop-like sequence (the first solve cold, then shift the
// previous primal-dual solution and re-solve after the drone and its neighbours moved on).
//   build/swarmpc_benchmarks --benchmark_filter=RiskObca
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/nlp/risk_obca_nlp.h"
#include "swarmpc/risk/risk_measures.h"
#include "swarmpc/scenario/scenario.h"

namespace swarmpc {
namespace {

constexpr double kDt = 0.1;

/// The drone at (−3, 0, 1) flying to (3, 0, 1) through a crossing of `neighbors` drones that
/// start on a 3 m circle around the origin (heights 1 ± 0.3 m) and fly straight at 1 m/s to the
/// opposite side; each is a `DownwashPrism` (8-sided, `CentralizedSpec` defaults) at its
/// constant-velocity prediction, with S error samples per stage ~N(0, σ_l² I),
/// σ_l = 0.02 + 0.01 l [m] (errors grow with the look-ahead), kept as a sliding buffer: each
/// control period one new sample replaces the oldest (as the prediction-error buffers do).
class Crossing {
 public:
  Crossing(RiskType type, int neighbors, int horizon, int samples) : rng_(7) {
    TrackingMpcOptions tracking;
    tracking.horizon = horizon;
    problem_.qp = TrackingMpc(FireflyParams(), tracking).qp();
    problem_.qp.x0 = Eigen::VectorXd::Zero(kNx);
    problem_.qp.x0.head<3>() = Vec3(-3, 0, 1);
    Eigen::VectorXd x_ref = Eigen::VectorXd::Zero(kNx);
    x_ref.head<3>() = Vec3(3, 0, 1);
    for (int k = 1; k <= horizon; ++k) {
      OcpQpStage& st = problem_.qp.stages[static_cast<size_t>(k)];
      st.q = -st.Q * x_ref;
    }
    problem_.risk.type = type;   // α = 0.05, θ = 0.001 (the prototype's values)
    const CentralizedSpec spec;  // the default margins, penalty and prism (an octagon, ±1 m)
    const DownwashPrism& prism = spec.prism;
    auto shape = std::make_shared<const Polytope>(prism.At(Vec3::Zero()));
    for (int j = 0; j < neighbors; ++j) {
      const double angle = 2 * std::numbers::pi * (j + 0.5) / neighbors;
      const Vec3 start(3 * std::cos(angle), 3 * std::sin(angle), 1 + 0.3 * ((j % 3) - 1));
      position_.push_back(start);
      velocity_.push_back(Vec3(-start.x(), -start.y(), 0).normalized());
      RiskKeepOut k;
      k.shape = shape;
      k.d_min = spec.agent_margin;
      k.slack_l2 = spec.collision_l2;
      k.slack_l1 = spec.collision_l1;
      k.centers.resize(static_cast<size_t>(horizon));
      k.samples.assign(static_cast<size_t>(horizon),
                       std::vector<Vec3>(static_cast<size_t>(samples)));
      problem_.keep_outs.push_back(k);
    }
    Update();
  }

  const RiskObcaProblem& problem() const { return problem_; }

  /// One control period: the drone flies its plan's first step, the neighbours move on, new
  /// predictions and error samples.
  void Advance(const RiskObcaSolution& solution, bool ok) {
    if (ok) problem_.qp.x0 = solution.x[1];
    for (size_t j = 0; j < position_.size(); ++j) position_[j] += kDt * velocity_[j];
    Update();
  }

 private:
  void Update() {
    std::normal_distribution<double> g(0, 1);
    for (size_t j = 0; j < position_.size(); ++j) {
      RiskKeepOut& k = problem_.keep_outs[j];
      for (size_t l = 0; l < k.centers.size(); ++l) {
        k.centers[l] = position_[j] + (kDt * static_cast<double>(l + 1)) * velocity_[j];
        const double sigma = 0.02 + 0.01 * static_cast<double>(l + 1);
        auto& buffer = k.samples[l];
        if (!filled_) {
          for (Vec3& w : buffer) w = sigma * Vec3(g(rng_), g(rng_), g(rng_));
        } else {
          // A sliding buffer of the last S errors: one new sample replaces the oldest.
          buffer[static_cast<size_t>(step_) % buffer.size()] =
              sigma * Vec3(g(rng_), g(rng_), g(rng_));
        }
      }
    }
    filled_ = true;
    ++step_;
  }

  RiskObcaProblem problem_;
  bool filled_ = false;
  int step_ = 0;
  std::vector<Vec3> position_, velocity_;
  std::mt19937 rng_;
};

/// Args: risk type (0 deterministic, 1 chance, 2 cvar, 3 dr-cvar), neighbours, horizon.
/// Iteration 1 is the cold solve (counter `cold_ms`), the rest warm-started after a shift
/// (`p50_ms`, the median, is the figure to quote).
void BM_RiskObcaStep(benchmark::State& state) {
  const RiskType type = static_cast<RiskType>(state.range(0));
  const int neighbors = static_cast<int>(state.range(1));
  const int horizon = static_cast<int>(state.range(2));
  Crossing crossing(type, neighbors, horizon, 10);
  RiskObcaIpoptSolver solver;
  RiskObcaIpoptOptions options;
  RiskObcaSolution solution;
  std::vector<double> warm_ms, warm_iterations;
  double cold_ms = 0.0, cold_iterations = 0.0;
  long failures = 0, warm_solves = 0;
  RiskObcaSummary summary;
  bool first = true;
  for (auto _ : state) {
    summary = solver.Solve(crossing.problem(), options, &solution);
    state.SetIterationTime(summary.solve_time_s);
    if (!summary.ok()) ++failures;
    if (summary.warm_started) ++warm_solves;
    if (!first) {
      warm_ms.push_back(1e3 * summary.solve_time_s);
      warm_iterations.push_back(summary.iterations);
    } else {
      cold_ms = 1e3 * summary.solve_time_s;
      cold_iterations = summary.iterations;
    }
    first = false;
    crossing.Advance(solution, summary.ok());
    solver.ShiftWarmStart();
  }
  state.SetLabel(std::string(RiskTypeName(type)));
  state.counters["vars"] = summary.num_variables;
  state.counters["cons"] = summary.num_constraints;
  state.counters["nnz"] = summary.jacobian_nonzeros + summary.hessian_nonzeros;
  state.counters["cold_ms"] = cold_ms;
  state.counters["cold_iter"] = cold_iterations;
  state.counters["failures"] = static_cast<double>(failures);
  state.counters["warm"] = static_cast<double>(warm_solves);
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  state.counters["p50_ms"] = median(warm_ms);
  state.counters["p50_iter"] = median(warm_iterations);
}

void RiskObcaSizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"type", "neighbors", "N"});
  for (int type = 0; type < 4; ++type) {
    for (const auto& [neighbors, horizon] :
         std::vector<std::pair<int, int>>{{3, 10}, {3, 20}, {10, 10}, {10, 20}}) {
      b->Args({type, neighbors, horizon});
    }
  }
}
BENCHMARK(BM_RiskObcaStep)
    ->Apply(RiskObcaSizes)
    ->Iterations(11)  // one cold solve and 10 warm-started closed-loop steps (1 s of flight)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace swarmpc
