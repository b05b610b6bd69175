// Baseline figures of the foundation: physics step, safety check, neighbour index, tracking MPC
// with IPOPT.
//   build/swarmpc_benchmarks --benchmark_filter=. --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/neighbor_index.h"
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

/// What a decentralised controller's step asks of the neighbour index: a rebuild over n drones
/// on a sphere 1.5 m apart, then every drone's 3K = 30 nearest within the 10 m sensing radius.
void BM_NeighborIndexStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double radius = 1.5 * std::sqrt(n / (4.0 * std::numbers::pi));
  std::mt19937 rng(1);
  std::normal_distribution<double> g;
  std::vector<Vec3> positions(static_cast<size_t>(n));
  for (Vec3& p : positions) p = radius * Vec3(g(rng), g(rng), g(rng)).normalized();
  NeighborIndex index;
  std::vector<int> found;
  for (auto _ : state) {
    index.Build(positions);
    for (int i = 0; i < n; ++i) {
      index.Nearest(positions[static_cast<size_t>(i)], 30, 10.0, i, &found);
      benchmark::DoNotOptimize(found.data());
    }
  }
  state.SetComplexityN(n);
}
BENCHMARK(BM_NeighborIndexStep)->Arg(64)->Arg(1024)->Unit(benchmark::kMicrosecond);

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
