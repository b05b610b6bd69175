// Heap allocations of the control loops after warm-up: none for the QP-backed controllers
// (orca-mpc, tracking) when the caller reuses its result, commands and stats. The IPOPT-backed
// steps (centralized's problem build, obca-risk) allocate and are not tested here.
#include <gtest/gtest.h>

#include <functional>
#include <vector>

// Counting malloc calls (this test binary only).
#include "../common/malloc_counter_test_util.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/corridor_mpc.h"
#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/geometry/neighbor_index.h"

namespace swarmpc {
namespace {

#ifdef SWARMPC_COUNT_MALLOC
State Hover(const Vec3& p) {
  State x = State::Zero();
  x.segment<3>(kX) = p;
  return x;
}

/// Heap allocations of `step(k)` for k = warm_up .. warm_up + steps − 1, after the uncounted
/// steps 0 .. warm_up − 1.
long MallocsAfterWarmUp(int warm_up, int steps, const std::function<void(int)>& step) {
  long mallocs = 0;
  for (int k = 0; k < warm_up + steps; ++k) {
    const bool counted = k >= warm_up;
    g_mallocs = 0;
    g_count_mallocs = counted;
    step(k);
    g_count_mallocs = false;
    if (counted) mallocs += g_mallocs;
  }
  return mallocs;
}

/// Four drones crossing a square: their start states and goals.
const std::vector<Vec3> kGoals = {{6, 6, 3}, {0, 6, 3}, {0, 0, 3}, {6, 0, 3}};
std::vector<State> SquareStart() {
  return {Hover({0, 0, 3}), Hover({6, 0, 3}), Hover({6, 6, 3}), Hover({0, 6, 3})};
}

/// The next states of `x` under `wrenches` on the linear model.
void Advance(const DiscreteLinearModel& model, const std::vector<Input>& wrenches,
             std::vector<State>* x) {
  for (size_t i = 0; i < x->size(); ++i) {
    (*x)[i] = model.A * (*x)[i] + model.B * (wrenches[i] - model.u_eq);
  }
}

/// Heap allocations of `NeighborIndex::Build` of `n` points after a build of `first` points.
long IndexRebuildMallocs(size_t first, size_t n) {
  auto line = [](size_t count) {
    std::vector<Vec3> points(count);
    for (size_t i = 0; i < count; ++i) points[i] = Vec3(static_cast<double>(i), 0.5 * i, 3.0);
    return points;
  };
  const std::vector<Vec3> a = line(first), b = line(n);
  NeighborIndex index;
  index.Build(a);
  std::vector<int> out;
  index.Nearest(a[0], 8, 1e9, 0, &out);  // the thread's query scratch
  out.reserve(8);
  g_mallocs = 0;
  g_count_mallocs = true;
  index.Build(b);
  index.Nearest(b[0], 8, 1e9, 0, &out);
  g_count_mallocs = false;
  return g_mallocs;
}

/// Heap allocations per `Step` of `mpc` (four drones) crossing the square, after `warm_up`
/// steps, over `steps` steps (the states follow the linear model).
long SquareStepMallocs(DecentralizedMpc* mpc, int warm_up, int steps) {
  std::vector<State> x = SquareStart();
  const DiscreteLinearModel& model = mpc->problem().tracking().model();
  DecentralizedMpcResult result;
  return MallocsAfterWarmUp(warm_up, steps, [&](int k) {
    mpc->Step(x, kGoals, 0.1 * k, nullptr, &result);
    EXPECT_EQ(result.failures, 0) << "step " << k;
    Advance(model, result.wrenches, &x);
  });
}

/// Heap allocations per `Step` of `orca-mpc` on four drones crossing a square, after
/// `warm_up` steps, over `steps` steps (the states follow the linear model).
long OrcaMpcStepMallocs(int threads, bool share_plans, RiskType risk, int warm_up, int steps) {
  OrcaMpcOptions options;
  options.threads = threads;
  options.orca.share_plans = share_plans;
  options.risk.type = risk;
  OrcaMpc mpc(FireflyParams(), WorldSpec{}, 4, options);
  return SquareStepMallocs(&mpc, warm_up, steps);
}

/// Heap allocations per `Step` of `corridor-mpc` on the same square.
long CorridorMpcStepMallocs(int threads, RiskType risk, int warm_up, int steps) {
  const VehicleParams vehicle = FireflyParams();
  CorridorMpcOptions options;
  options.tracking.body_radius = vehicle.body_radius;
  options.corridor = CorridorSpecForVehicle(CorridorSpec{}, vehicle);
  options.threads = threads;
  options.risk.type = risk;
  CorridorMpc mpc(vehicle, WorldSpec{}, 4, options);
  return SquareStepMallocs(&mpc, warm_up, steps);
}

/// Heap allocations of a `SwarmController` flying the square, its commands and stats reused.
long ControllerMallocs(SwarmController* controller, const DiscreteLinearModel& model, int warm_up,
                       int steps) {
  std::vector<State> x = SquareStart();
  SwarmObservation observation;
  observation.agents.resize(x.size());
  std::vector<AgentCommand> commands;
  ControlStepStats stats;
  std::vector<Input> wrenches(x.size());
  return MallocsAfterWarmUp(warm_up, steps, [&](int k) {
    observation.time = 0.1 * k;
    for (size_t i = 0; i < x.size(); ++i) observation.agents[i] = {x[i], kGoals[i]};
    controller->Compute(observation, &commands, &stats);
    EXPECT_EQ(stats.solver_failures, 0) << "step " << k;
    for (size_t i = 0; i < x.size(); ++i) wrenches[i] = commands[i].wrench;
    Advance(model, wrenches, &x);
  });
}
#endif

TEST(StepMallocsTest, NeighbourIndexRebuildReusesItsStorage) {
#ifndef SWARMPC_COUNT_MALLOC
  GTEST_SKIP() << "malloc is not countable under AddressSanitizer";
#else
  EXPECT_EQ(IndexRebuildMallocs(4, 4), 0);
  EXPECT_EQ(IndexRebuildMallocs(1024, 1024), 0);
  EXPECT_EQ(IndexRebuildMallocs(1024, 1000), 0);
  EXPECT_EQ(IndexRebuildMallocs(1024, 3), 0);
  // More points than before: the storage grows (so the counter does see the index).
  EXPECT_GT(IndexRebuildMallocs(4, 1024), 0);
#endif
}

TEST(StepMallocsTest, OrcaMpcStepAllocatesNothingAfterWarmUp) {
#ifndef SWARMPC_COUNT_MALLOC
  GTEST_SKIP() << "malloc is not countable under AddressSanitizer";
#else
  // On one thread or on two (oneTBB reuses its task storage), for every risk measure. Two
  // threads warm up longer: a oneTBB worker that first joins the arena after the warm-up
  // allocates its task pool then (seen once in a loaded parallel ctest run after 5 steps).
  constexpr int kWarmUp = 5, kSteps = 10, kWarmUpTwoThreads = 30;
  EXPECT_EQ(OrcaMpcStepMallocs(1, false, RiskType::kDeterministic, kWarmUp, kSteps), 0);
  EXPECT_EQ(OrcaMpcStepMallocs(1, true, RiskType::kDeterministic, kWarmUp, kSteps), 0);
  EXPECT_EQ(OrcaMpcStepMallocs(2, false, RiskType::kDeterministic, kWarmUpTwoThreads, kSteps), 0);
  EXPECT_EQ(OrcaMpcStepMallocs(1, true, RiskType::kChance, kWarmUp, kSteps), 0);
  EXPECT_EQ(OrcaMpcStepMallocs(1, true, RiskType::kCvar, kWarmUp, kSteps), 0);
  EXPECT_EQ(OrcaMpcStepMallocs(2, true, RiskType::kCvar, kWarmUpTwoThreads, kSteps), 0);
  EXPECT_EQ(OrcaMpcStepMallocs(1, true, RiskType::kDrCvar, kWarmUp, kSteps), 0);
#endif
}

TEST(StepMallocsTest, CorridorMpcStepAllocatesNothingAfterWarmUp) {
#ifndef SWARMPC_COUNT_MALLOC
  GTEST_SKIP() << "malloc is not countable under AddressSanitizer";
#else
  constexpr int kWarmUp = 5, kSteps = 10, kWarmUpTwoThreads = 30;  // as for orca-mpc
  EXPECT_EQ(CorridorMpcStepMallocs(1, RiskType::kDeterministic, kWarmUp, kSteps), 0);
  EXPECT_EQ(CorridorMpcStepMallocs(2, RiskType::kDeterministic, kWarmUpTwoThreads, kSteps), 0);
  EXPECT_EQ(CorridorMpcStepMallocs(1, RiskType::kCvar, kWarmUp, kSteps), 0);
#endif
}

TEST(StepMallocsTest, OrcaMpcAndTrackingControllersAllocateNothingAfterWarmUp) {
#ifndef SWARMPC_COUNT_MALLOC
  GTEST_SKIP() << "malloc is not countable under AddressSanitizer";
#else
  const ControllerSetup setup{FireflyParams(), WorldSpec{}, 4};
  const TrackingMpc tracking(setup.vehicle, TrackingMpcOptions{});
  const DiscreteLinearModel& model = tracking.model();
  EXPECT_EQ(ControllerMallocs(MakeOrcaMpcController(setup, OrcaMpcOptions{}).get(), model, 5, 10),
            0);
  EXPECT_EQ(
      ControllerMallocs(MakeTrackingController(setup, TrackingMpcOptions{}).get(), model, 5, 10),
      0);

  // The tracking MPC itself, into a reused result.
  TrackingMpc mpc(setup.vehicle, TrackingMpcOptions{});
  std::vector<State> x = {Hover({0, 0, 3})};
  std::vector<Input> wrench(1);
  TrackingMpcResult result;
  const long mallocs = MallocsAfterWarmUp(5, 10, [&](int) {
    mpc.Step(x[0], Vec3(3, 3, 3), &result);
    EXPECT_FALSE(result.fallback);
    wrench[0] = result.wrench;
    Advance(model, wrench, &x);
  });
  EXPECT_EQ(mallocs, 0);
#endif
}

}  // namespace
}  // namespace swarmpc
