// Baseline figures of the foundation: physics step, safety check, tracking MPC with IPOPT.
//   build/swarmpc_benchmarks --benchmark_filter=. --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/sim/multirotor_plant.h"
#include "swarmpc/sim/safety_monitor.h"

namespace swarmpc {
namespace {

void BM_PlantStep(benchmark::State& state) {
  MultirotorPlant plant(FireflyParams(), PlantOptions{.rotor_dynamics = true, .drag = true});
  plant.Reset(Vec3(0, 0, 5), 0.0);
  for (auto _ : state) {
    plant.Step(1e-3, Vec3(0.5, 0, 0));
    benchmark::DoNotOptimize(plant.state());
  }
}
BENCHMARK(BM_PlantStep);

void BM_SafetyCheck(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  WorldSpec world;
  for (int i = 0; i < 4; ++i) {
    world.obstacles.push_back(
        {ObstacleSpec::Kind::kBox, Polytope::Box(Vec3(3.0 * i, 0, 2), Vec3(1, 1, 4), 0.3 * i)});
  }
  SafetyMonitor monitor(world, 0.32, n);
  std::vector<Vec3> positions;
  for (int i = 0; i < n; ++i) positions.push_back(Vec3(0.9 * i, 2.0, 1.0));
  for (auto _ : state) monitor.Check(0.0, positions);
  state.SetComplexityN(n);
}
BENCHMARK(BM_SafetyCheck)->Arg(6)->Arg(32)->Arg(128);

/// One tracking MPC step per benchmark iteration on backend `solver`, closed loop on the linear
/// model (the flight restarts at the goal, so cold-ish and warm solves mix).
void TrackingMpcSteps(benchmark::State& state, const char* solver) {
  TrackingMpcOptions options;
  options.horizon = static_cast<int>(state.range(0));
  options.solver = solver;
  TrackingMpc mpc(FireflyParams(), options);
  const DiscreteLinearModel& m = mpc.model();
  State x = State::Zero();
  const Vec3 goal(5, 3, 2);
  for (auto _ : state) {
    const TrackingMpcResult r = mpc.Step(x, goal);
    x = m.A * x + m.B * (r.wrench - m.u_eq);
    if ((x.head<3>() - goal).norm() < 0.05) x = State::Zero();  // restart the flight
  }
}
void BM_TrackingMpcRiccati(benchmark::State& state) { TrackingMpcSteps(state, "riccati"); }
void BM_TrackingMpcIpopt(benchmark::State& state) { TrackingMpcSteps(state, "ipopt"); }
BENCHMARK(BM_TrackingMpcRiccati)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TrackingMpcIpopt)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace swarmpc
