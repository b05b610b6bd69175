// The centralised OBCA MPC (thesis ch. 3): one controller call for the whole swarm, measured
// along a closed-loop flight of the circle swap on the nonlinear plant (only the call is timed).
//   build/swarmpc_benchmarks --benchmark_filter=Centralized
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/sim/simulator.h"

namespace swarmpc {
namespace {

/// hexagon-swap with `n` drones on its 4 m circle (n = 6 is the built-in).
Scenario CircleSwap(int n, const std::string& method) {
  return LoadScenario("hexagon-swap", {ParseOverride("controller.type=centralized"),
                                       ParseOverride("controller.method=" + method),
                                       ParseOverride("agents.0.count=" + std::to_string(n))});
}

/// Times `CentralizedMpc::Step` along flights of `scenario` (restarted every `ticks` calls, so
/// the sample mixes the approach, the crossing at the centre and the arrival).
void RunFlights(benchmark::State& state, const Scenario& scenario, int ticks) {
  const int n = static_cast<int>(scenario.agents.size());
  std::vector<Polytope> obstacles;
  for (const ObstacleSpec& o : scenario.world.obstacles) obstacles.push_back(o.shape);
  const CentralizedMpcOptions options = CentralizedMpcOptionsFor(scenario);
  const int steps = static_cast<int>(scenario.controller.dt * scenario.simulation.rate + 0.5);
  std::vector<Vec3> goals;
  for (const AgentSpec& a : scenario.agents) goals.push_back(a.goal);
  std::vector<State> measured(static_cast<size_t>(n));

  auto mpc = std::make_unique<CentralizedMpc>(scenario.vehicle, obstacles, n, options);
  auto sim = std::make_unique<Simulator>(scenario);
  int tick = 0;
  long failures = 0;
  std::vector<double> call_ms;
  for (auto _ : state) {
    if (tick == ticks) {
      state.PauseTiming();
      mpc = std::make_unique<CentralizedMpc>(scenario.vehicle, obstacles, n, options);
      sim = std::make_unique<Simulator>(scenario);
      tick = 0;
      state.ResumeTiming();
    }
    for (int i = 0; i < n; ++i) measured[static_cast<size_t>(i)] = sim->Measure(i);
    const auto start = std::chrono::steady_clock::now();
    const CentralizedMpcResult r = mpc->Step(measured, goals);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(seconds);
    call_ms.push_back(1e3 * seconds);
    failures += r.failures;
    for (int i = 0; i < n; ++i) sim->SetCommand(i, r.wrenches[static_cast<size_t>(i)]);
    sim->Advance(steps);
    ++tick;
  }
  // Problem size: the joint NLP (3.6) at the start, and the per-drone SQP QP.
  const ObcaNlpProblem nlp = mpc->BuildProblem(measured, goals, mpc->Predictions(measured),
                                               CentralizedCoupling::kFixedPrisms);
  const ObcaNlpEvaluator eval(nlp);
  state.counters["drones"] = n;
  state.counters["nlp_vars"] = eval.num_variables();
  state.counters["nlp_cons"] = eval.num_constraints();
  state.counters["nlp_nnz"] = eval.jacobian_nonzeros() + eval.hessian_nonzeros();
  state.counters["qp_rows_per_stage"] = mpc->rows_per_stage();
  state.counters["failures"] = static_cast<double>(failures);
  if (!call_ms.empty()) {
    std::sort(call_ms.begin(), call_ms.end());
    state.counters["p50_ms"] = call_ms[call_ms.size() / 2];
    state.counters["p95_ms"] = call_ms[std::min(call_ms.size() - 1, call_ms.size() * 95 / 100)];
  }
}

/// The speed target: 6 drones, horizon 20, SQP on the default QP backend.
void BM_CentralizedHexagonSwapStep(benchmark::State& state) {
  RunFlights(state, CircleSwap(6, "sqp"), 100);
}
BENCHMARK(BM_CentralizedHexagonSwapStep)
    ->Iterations(100)  // one 10 s flight: take-off, crossing at the centre, arrival (6.7 s)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

/// Growth with the number of drones (circle swap, SQP).
void BM_CentralizedCircleSwapSqp(benchmark::State& state) {
  RunFlights(state, CircleSwap(static_cast<int>(state.range(0)), "sqp"), 100);
}
BENCHMARK(BM_CentralizedCircleSwapSqp)
    ->Arg(2)
    ->Arg(4)
    ->Arg(6)
    ->Arg(8)
    ->Arg(12)
    ->Iterations(100)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

/// The reference: problem (3.6) for all drones as one IPOPT NLP (slow; few iterations).
void BM_CentralizedCircleSwapIpopt(benchmark::State& state) {
  RunFlights(state, CircleSwap(static_cast<int>(state.range(0)), "ipopt"), 60);
}
BENCHMARK(BM_CentralizedCircleSwapIpopt)
    ->Arg(2)
    ->Arg(6)
    ->Iterations(60)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace swarmpc
