#include "swarmpc/sim/runner.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/sim/monte_carlo.h"

namespace swarmpc {
namespace {

/// hexagon-swap with a rotor lag the 1 kHz physics step cannot integrate (RK4 is stable up to
/// h / tau = 2.8; here 10), set past the parser, which refuses it: the plant turns to NaN.
Scenario DivergingSwap() {
  Scenario s = LoadScenario("hexagon-swap");
  s.duration = 3.0;
  s.vehicle.motor_time_constant = 1e-4;
  return s;
}

/// Commands hover thrust, then NaN from `bad_tick` on, for drone `bad_agent`.
class BrokenController final : public SwarmController {
 public:
  BrokenController(double hover, int bad_tick, int bad_agent)
      : hover_(hover), bad_tick_(bad_tick), bad_agent_(bad_agent) {}
  std::string name() const override { return "broken"; }
  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats*) override {
    commands->assign(observation.agents.size(), AgentCommand{});
    for (AgentCommand& c : *commands) c.wrench = Input(hover_, 0, 0, 0);
    if (tick_++ >= bad_tick_) {
      (*commands)[static_cast<size_t>(bad_agent_)].wrench[1] =
          std::numeric_limits<double>::quiet_NaN();
    }
  }

 private:
  double hover_;
  int bad_tick_, bad_agent_, tick_ = 0;
};

TEST(RunDivergedTest, ANonFinitePlantStopsTheRunAtOnceNamingTimeAndDrone) {
  // This flew the whole 3 s and reported "collisions 0" with the starting clearance.
  try {
    RunScenario(DivergingSwap());
    FAIL() << "no RunDiverged";
  } catch (const RunDiverged& e) {
    EXPECT_LE(e.time(), 0.1);  // within the first control period
    const Scenario s = DivergingSwap();
    ASSERT_GE(e.agent(), 0);
    ASSERT_LT(e.agent(), static_cast<int>(s.agents.size()));
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("diverged at t = ", 0), 0u) << what;
    EXPECT_NE(what.find("(drone " + s.agents[static_cast<size_t>(e.agent())].name + ")"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("simulated state is not finite"), std::string::npos) << what;
  }
}

TEST(RunDivergedTest, ANonFiniteCommandStopsTheRunInsteadOfBeingFlownOrHidden) {
  Scenario s = LoadScenario("hexagon-swap");
  s.duration = 2.0;
  RunOptions options;
  options.make_controller = [&](const Scenario& sc) {
    return std::make_unique<BrokenController>(sc.vehicle.hover_thrust(), 5, 3);
  };
  try {
    RunScenario(s, options);
    FAIL() << "no RunDiverged";
  } catch (const RunDiverged& e) {
    EXPECT_NEAR(e.time(), 0.5, 1e-9);  // tick 5, before the command is applied
    EXPECT_EQ(e.agent(), 3);
    EXPECT_NE(std::string(e.what()).find("command is not finite"), std::string::npos) << e.what();
  }
  // Finite commands throughout: no false alarm.
  options.make_controller = [&](const Scenario& sc) {
    return std::make_unique<BrokenController>(sc.vehicle.hover_thrust(), 1 << 30, 0);
  };
  EXPECT_NO_THROW(RunScenario(s, options));
}

TEST(RunDivergedTest, MonteCarloCountsADivergedTrialAsFailedNeverAsSafe) {
  MonteCarloOptions options;
  options.trials = 3;
  options.threads = 1;
  const MonteCarloResult r = RunMonteCarlo(DivergingSwap(), options);
  EXPECT_EQ(r.summary.failed_trials, 3);
  EXPECT_EQ(r.summary.completed_trials, 0);
  EXPECT_EQ(r.summary.collision_trials, 0);
  for (const TrialOutcome& t : r.trials) {
    EXPECT_TRUE(t.failed);
    EXPECT_NE(t.error.find("diverged at t = "), std::string::npos) << t.error;
  }
}

TEST(RunScenarioTest, UntilArrivedStopsOnceEveryDroneHasStayedThatLong) {
  // hexagon-swap was done at about 8 s and flew its whole 30 s.
  Scenario s = LoadScenario("hexagon-swap");
  s.until_arrived_s = 1.0;
  const RunResult r = RunScenario(s);
  const RunMetrics& m = r.metrics;
  ASSERT_TRUE(m.all_reached);
  ASSERT_TRUE(m.makespan_s.has_value());
  // The last drone arrived at the makespan; the run ends at the first tick 1 s after it (the
  // others arrived earlier and stayed: a drone that left tolerance would restart its stay).
  EXPECT_GE(m.sim_time_s, *m.makespan_s + 1.0 - 1e-9);
  EXPECT_LE(m.sim_time_s, *m.makespan_s + 1.0 + s.controller.dt + 1e-9);
  EXPECT_LT(m.sim_time_s, s.duration);
  EXPECT_EQ(m.controller_ticks, static_cast<int>(std::lround(m.sim_time_s / s.controller.dt)));
  // Without it, the same flight to the end: the same arrivals.
  s.until_arrived_s.reset();
  const RunResult full = RunScenario(s);
  EXPECT_DOUBLE_EQ(full.metrics.sim_time_s, s.duration);
  EXPECT_EQ(full.metrics.makespan_s, m.makespan_s);
}

TEST(RunScenarioTest, AStopRequestEndsTheRunAfterTheCurrentTick) {
  const Scenario s = LoadScenario("hexagon-swap");
  RunOptions options;
  int polls = 0;
  options.stop_requested = [&] { return ++polls >= 12; };
  const RunResult r = RunScenario(s, options);
  EXPECT_TRUE(r.metrics.interrupted);
  EXPECT_EQ(r.metrics.controller_ticks, 12);
  EXPECT_NEAR(r.metrics.sim_time_s, 12 * s.controller.dt, 1e-9);
  EXPECT_EQ(r.ticks.size(), 12u);
  EXPECT_FALSE(RunScenario(s, RunOptions::MetricsOnly()).metrics.interrupted);
}

TEST(RunScenarioTest, AStoppedStudyLeavesItsUnfinishedTrialsOutOfTheSummary) {
  Scenario s = LoadScenario("hexagon-swap");
  s.duration = 2.0;
  MonteCarloOptions options;
  options.trials = 4;
  options.threads = 1;
  std::atomic<int> polls{0};
  // Trials 0 and 1 fly to their end (21 polls each: one before, 20 ticks); trial 2 is cut
  // short; trial 3 never starts.
  options.stop_requested = [&] { return ++polls > 50; };
  const MonteCarloResult r = RunMonteCarlo(s, options);
  EXPECT_TRUE(r.interrupted);
  ASSERT_EQ(r.trials.size(), 4u);
  EXPECT_FALSE(r.trials[0].interrupted);
  EXPECT_FALSE(r.trials[1].interrupted);
  EXPECT_TRUE(r.trials[2].interrupted);
  EXPECT_TRUE(r.trials[3].interrupted);
  EXPECT_EQ(r.summary.trials, 2);
  EXPECT_EQ(r.summary.completed_trials, 2);
  EXPECT_EQ(r.summary.interrupted_trials, 2);
}

TEST(RunScenarioTest, TickCountsOutsideTheLimitsAreRefusedNotOverflowed) {
  Scenario s = LoadScenario("single-hover");
  s.duration = 1e12;  // 1e13 ticks: int overflow before
  EXPECT_THROW(RunScenario(s), std::invalid_argument);
  s.duration = 1e-300;  // 0 ticks
  EXPECT_THROW(RunScenario(s), std::invalid_argument);
}

TEST(SampleStatsTest, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  const SampleStats s = SampleStats::Of(v);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_DOUBLE_EQ(s.p50, 50);
  EXPECT_DOUBLE_EQ(s.p95, 95);
  EXPECT_DOUBLE_EQ(s.p99, 99);
  EXPECT_DOUBLE_EQ(s.max, 100);
  EXPECT_NEAR(s.std, 29.011491975882016, 1e-12);
  EXPECT_EQ(SampleStats::Of({}).count, 0);
}

// Closed loop on the nonlinear plant (rotor lag, saturation) with the tracking MPC.
TEST(RunnerTest, SingleHoverTakesOffAndHolds) {
  const Scenario s = LoadScenario("single-hover");
  const RunResult r = RunScenario(s);
  const RunMetrics& m = r.metrics;
  EXPECT_TRUE(m.all_reached);
  ASSERT_TRUE(m.makespan_s.has_value());
  EXPECT_LT(*m.makespan_s, 8.0);
  EXPECT_EQ(m.solver_failures, 0);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_LT(m.agent_outcomes[0].final_distance, 0.05);
  // Holds: after arrival the drone stays within tolerance, overshoots little and comes to rest.
  double max_z = 0;
  for (const TrajectorySample& t : r.trajectory) {
    max_z = std::max(max_z, t.truth[kZ]);
    if (t.time > *m.makespan_s) {
      EXPECT_LT((t.truth.head<3>() - s.agents[0].goal).norm(), s.goal_tolerance);
    }
    if (t.time > *m.makespan_s + 3.0) {
      EXPECT_LT(t.truth.segment<3>(kVx).norm(), 0.05);
    }
  }
  EXPECT_LT(max_z - s.agents[0].goal.z(), 0.1);
}

TEST(RunnerTest, PointToPointReachesGoalWithinLimits) {
  const Scenario s = LoadScenario("point-to-point");
  const RunResult r = RunScenario(s);
  const RunMetrics& m = r.metrics;
  EXPECT_TRUE(m.all_reached);
  EXPECT_EQ(m.solver_failures, 0);
  double max_tilt = 0, max_vxy = 0, max_vz = 0;
  for (const TrajectorySample& t : r.trajectory) {
    max_tilt = std::max({max_tilt, std::abs(t.truth[kRoll]), std::abs(t.truth[kPitch])});
    max_vxy = std::max({max_vxy, std::abs(t.truth[kVx]), std::abs(t.truth[kVy])});
    max_vz = std::max(max_vz, std::abs(t.truth[kVz]));
  }
  const MpcLimits& lim = s.controller.limits;
  // The plant is not the model: allow a small overshoot of the model's limits.
  EXPECT_LT(max_vxy, lim.velocity.x() * 1.1);
  EXPECT_LT(max_vz, lim.velocity.z() * 1.2);
  EXPECT_LT(max_tilt, lim.angle * 1.2);
}

TEST(RunnerTest, SameSeedSameRunDifferentSeedDifferentRun) {
  std::vector<ScenarioOverride> noisy = {{"simulation.noise.position", "0.02"}, {"duration", "3"}};
  auto final_x = [&](const char* seed) {
    auto o = noisy;
    o.push_back({"simulation.seed", seed});
    const RunResult r = RunScenario(LoadScenario("point-to-point", o));
    return r.trajectory.back().truth;
  };
  EXPECT_EQ(final_x("4"), final_x("4"));
  EXPECT_NE(final_x("4"), final_x("5"));
}

TEST(RunnerTest, ReachesGoalWithSensorNoiseWindAndDrag) {
  const Scenario s = LoadScenario(
      "point-to-point",
      {{"simulation.noise", "{position: 0.01, velocity: 0.02, attitude: 0.002, rate: 0.01}"},
       {"simulation.wind", "{mean: [0.5, 0, 0], gust_sigma: 0.3}"}});
  RunOptions options;
  options.record_trajectory = false;
  const RunResult r = RunScenario(s, options);
  EXPECT_TRUE(r.metrics.all_reached) << r.metrics.agent_outcomes[0].final_distance;
  EXPECT_EQ(r.metrics.solver_failures, 0);
  EXPECT_TRUE(r.trajectory.empty());
}

// The quick-start default: six drones, paths that never cross, no collision avoidance needed.
TEST(RunnerTest, HexagonExpandAllArriveWithoutContact) {
  RunOptions options;
  options.record_trajectory = false;
  const RunResult r = RunScenario(LoadScenario("hexagon-expand"), options);
  EXPECT_TRUE(r.metrics.all_reached);
  EXPECT_EQ(r.metrics.agents, 6);
  EXPECT_EQ(r.metrics.collisions, 0);
  EXPECT_EQ(r.metrics.solver_failures, 0);
  ASSERT_TRUE(r.metrics.min_agent_clearance_m.has_value());
  EXPECT_GT(*r.metrics.min_agent_clearance_m, 0.5);  // starts are 1.5 m apart, minus 2 × 0.32
  EXPECT_EQ(r.metrics.solve_time_ms.count, 6 * r.metrics.controller_ticks);
}

// The second preset flies with the same controller defaults: a 27 g nano-quadrotor, whose
// rotors the default input limits would saturate if the MPC used them.
TEST(RunnerTest, CrazyflieFliesPointToPointWithoutSaturating) {
  RunOptions options;
  options.record_trajectory = false;
  const RunResult r = RunScenario(
      LoadScenario("point-to-point",
                   {{"vehicle", "crazyflie"}, {"agents.0.goal", "[2, 1, 1.5]"}, {"duration", "6"}}),
      options);
  EXPECT_TRUE(r.metrics.all_reached) << r.metrics.agent_outcomes[0].final_distance;
  EXPECT_EQ(r.metrics.solver_failures, 0);
  EXPECT_EQ(r.metrics.saturated_commands, 0);
}

}  // namespace
}  // namespace swarmpc
