// The ORCA-MPC control step as a Google Benchmark: N drones on the benchmark sphere
// (`OrcaBenchmarkScenario`: 2 m spacing, antipodal swap, horizon 20, K = 10), flown closed loop
// on the nonlinear plant; each benchmark iteration is one `OrcaMpc::Step` of the whole swarm
// (manual time: the plant between steps is not timed). The flight restarts from rest every
// `kStepsPerFlight` steps, so the sample is steps 1..29 of the first 3 s of the swap (step 0,
// all drones cold, is flown untimed); `swarmpc bench orca` also counts step 0 in its medians.
//   build/swarmpc_benchmarks --benchmark_filter=BM_OrcaMpcStep --benchmark_repetitions=5
#include "swarmpc/benchmarks/orca_benchmark.h"

#include <benchmark/benchmark.h>

#include <memory>

namespace swarmpc {
namespace {

constexpr int kStepsPerFlight = 30;

/// range(0): drones; range(1): controller threads.
void BM_OrcaMpcStep(benchmark::State& state) {
  const int agents = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const OrcaBenchmarkOptions options;
  const Scenario scenario = OrcaBenchmarkScenario(options, agents, threads);
  std::unique_ptr<OrcaBenchmarkFlight> flight;
  double drone_s = 0.0, neighbors = 0.0;
  long drone_steps = 0;
  for (auto _ : state) {
    if (!flight || flight->steps() == kStepsPerFlight) {
      // A new flight from rest; its first step (every drone solving cold) is not timed.
      flight = std::make_unique<OrcaBenchmarkFlight>(scenario);
      flight->Step();
    }
    const OrcaMpcResult& r = flight->Step();
    state.SetIterationTime(flight->last_step_wall_s());
    for (size_t i = 0; i < r.solve_times_s.size(); ++i) {
      drone_s += r.solve_times_s[i];
      neighbors += r.neighbors[i];
    }
    drone_steps += static_cast<long>(r.solve_times_s.size());
  }
  const double n = static_cast<double>(drone_steps > 0 ? drone_steps : 1);
  state.counters["drone_ms"] = benchmark::Counter(1e3 * drone_s / n);  // mean per drone step
  state.counters["neighbors"] = benchmark::Counter(neighbors / n);
}
BENCHMARK(BM_OrcaMpcStep)
    ->ArgNames({"drones", "threads"})
    ->Args({16, 1})
    ->Args({64, 1})
    ->Args({256, 1})
    ->Args({64, 2})
    ->Args({256, 2})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace swarmpc
