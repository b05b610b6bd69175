#include "swarmpc/sim/monte_carlo.h"

#include <gtest/gtest.h>

#include <mutex>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/sim/disturbances.h"

namespace swarmpc {
namespace {

// Reference values: the closed form in Python (math only), printed to 12 digits:
//   p = k/n; d = 1 + z²/n; c = (p + z²/2n)/d; h = z/d √(p(1-p)/n + z²/4n²); (c − h, c + h).
TEST(WilsonIntervalTest, MatchesReferenceValues) {
  struct Case {
    int k, n;
    double low, high;
  };
  for (const Case& c :
       {Case{0, 200, 0.0, 0.018845326377}, Case{10, 100, 0.055229137061, 0.174365661505},
        Case{1, 10, 0.017876213095, 0.404150026795}, Case{5, 10, 0.236593090513, 0.763406909487},
        Case{90, 100, 0.825634338495, 0.944770862939}, Case{3, 3, 0.438502968245, 1.0},
        Case{0, 8, 0.0, 0.324407564884}}) {
    const auto [low, high] = WilsonInterval(c.k, c.n);
    EXPECT_NEAR(low, c.low, 1e-11) << c.k << "/" << c.n;
    EXPECT_NEAR(high, c.high, 1e-11) << c.k << "/" << c.n;
  }
}

TEST(WilsonIntervalTest, IsSymmetricUnderSwappingSuccessesAndFailures) {
  for (int n : {1, 2, 7, 50, 1000}) {
    for (int k = 0; k <= n; k += std::max(1, n / 10)) {
      const auto [low, high] = WilsonInterval(k, n);
      const auto [mirror_low, mirror_high] = WilsonInterval(n - k, n);
      EXPECT_NEAR(low, 1.0 - mirror_high, 1e-14) << k << "/" << n;
      EXPECT_NEAR(high, 1.0 - mirror_low, 1e-14) << k << "/" << n;
      EXPECT_LE(low, static_cast<double>(k) / n);
      EXPECT_GE(high, static_cast<double>(k) / n);
    }
  }
}

TEST(WilsonIntervalTest, EdgesAreExactAndBadInputThrows) {
  EXPECT_EQ(WilsonInterval(0, 20).first, 0.0);
  EXPECT_EQ(WilsonInterval(20, 20).second, 1.0);
  EXPECT_NEAR(WilsonInterval(20, 20).first, 1.0 - 0.161125158, 1e-9);  // = 1 − high(0, 20)
  EXPECT_EQ(WilsonInterval(0, 0), std::make_pair(0.0, 1.0));
  // A wider z gives a wider interval.
  EXPECT_LT(WilsonInterval(5, 10, 2.5758293035489).first, WilsonInterval(5, 10).first);
  EXPECT_THROW(WilsonInterval(3, 2), std::invalid_argument);
  EXPECT_THROW(WilsonInterval(-1, 2), std::invalid_argument);
  EXPECT_THROW(WilsonInterval(1, 2, 0.0), std::invalid_argument);
}

TEST(MonteCarloOptionsTest, RejectsOutOfRangeTrialsAndThreads) {
  std::string error;
  MonteCarloOptions o;
  EXPECT_TRUE(o.IsValid(&error));
  o.trials = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("trials"), std::string::npos) << error;
  o.trials = 4;
  o.threads = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("threads"), std::string::npos) << error;
  EXPECT_THROW(RunMonteCarlo(LoadScenario("single-hover"), o), std::invalid_argument);
}

/// single-hover with a second drone 2 m away (so there is a clearance to measure), 3 s.
Scenario TwoHoverers() {
  Scenario s = LoadScenario("single-hover");
  s.duration = 3.0;
  AgentSpec second = s.agents[0];
  second.name = "d2";
  second.start += Vec3(2, 0, 0);
  second.goal += Vec3(2, 0, 0);
  s.agents.push_back(second);
  return s;
}

// `trials` trials of `s` on two threads (base seed 1).
MonteCarloResult RunTrials(const Scenario& s, int trials) {
  MonteCarloOptions o;
  o.trials = trials;
  o.threads = 2;
  return RunMonteCarlo(s, o);
}

TEST(MonteCarloTest, TrialsUseDerivedSeedsAndDoNotDependOnThreads) {
  Scenario s = TwoHoverers();
  s.simulation.noise = SensorNoiseSpec::Realistic();
  MonteCarloOptions o;
  o.trials = 4;
  o.base_seed = 17;
  o.threads = 1;
  std::vector<int> progress;
  o.progress = [&](int done, int total) {
    EXPECT_EQ(total, 4);
    progress.push_back(done);
  };
  const MonteCarloResult one = RunMonteCarlo(s, o);
  EXPECT_EQ(progress, (std::vector<int>{1, 2, 3, 4}));
  o.threads = 2;
  std::mutex mutex;
  int calls = 0;
  o.progress = [&](int, int) {
    std::lock_guard<std::mutex> lock(mutex);
    ++calls;
  };
  const MonteCarloResult two = RunMonteCarlo(s, o);
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(one.threads, 1);
  EXPECT_EQ(two.threads, 2);

  ASSERT_EQ(one.trials.size(), 4u);
  ASSERT_EQ(two.trials.size(), 4u);
  std::set<double> clearances;
  for (int k = 0; k < 4; ++k) {
    const TrialOutcome& a = one.trials[k];
    const TrialOutcome& b = two.trials[k];
    EXPECT_EQ(a.trial, k);
    EXPECT_EQ(a.seed, DeriveSeed(17, k));
    EXPECT_EQ(a.metrics.seed, a.seed);
    EXPECT_FALSE(a.failed) << a.error;
    EXPECT_EQ(b.trial, k);
    EXPECT_EQ(b.seed, a.seed);
    EXPECT_EQ(b.metrics.collisions, a.metrics.collisions);
    EXPECT_EQ(b.metrics.all_reached, a.metrics.all_reached);
    EXPECT_EQ(b.metrics.makespan_s, a.metrics.makespan_s);
    EXPECT_EQ(b.metrics.min_agent_clearance_m, a.metrics.min_agent_clearance_m);
    EXPECT_EQ(b.metrics.solver_failures, a.metrics.solver_failures);
    EXPECT_EQ(b.metrics.solve_time_ms.count, a.metrics.solve_time_ms.count);
    ASSERT_TRUE(a.metrics.min_agent_clearance_m.has_value());
    clearances.insert(*a.metrics.min_agent_clearance_m);
    EXPECT_NEAR(a.metrics.sim_time_s, 3.0, 1e-9);
    EXPECT_GT(a.metrics.solve_time_ms.count, 0);
  }
  EXPECT_EQ(clearances.size(), 4u) << "sensor noise: every seed flies differently";

  const MonteCarloSummary& m = one.summary;
  EXPECT_EQ(m.trials, 4);
  EXPECT_EQ(m.completed_trials, 4);
  EXPECT_EQ(m.failed_trials, 0);
  EXPECT_EQ(m.collision_trials, 0);
  EXPECT_EQ(m.collision_probability, 0.0);
  EXPECT_EQ(m.ci95_low, 0.0);
  EXPECT_NEAR(m.ci95_high, 0.489890836455, 1e-11);  // Wilson(0, 4)
  EXPECT_EQ(m.min_clearance_m.count, 4);
  EXPECT_EQ(m.min_clearance_m.min, *clearances.begin());
  EXPECT_GT(m.min_clearance_m.min, 1.0);  // 2 m apart, hovering
  EXPECT_EQ(m.solve_time_p50_ms.count, 4);
  EXPECT_EQ(m.solves, 4 * one.trials[0].metrics.solve_time_ms.count);
  EXPECT_EQ(two.summary.min_clearance_m.p50, m.min_clearance_m.p50);
  EXPECT_EQ(two.summary.all_reached_trials, m.all_reached_trials);
}

TEST(MonteCarloTest, WithoutNoiseEveryTrialFliesTheSameAndControllerThreadsAreOne) {
  Scenario s = TwoHoverers();
  s.controller.threads = 8;  // forced to 1 inside: trials are the parallel unit
  const MonteCarloResult r = RunTrials(s, 3);
  ASSERT_EQ(r.trials.size(), 3u);
  for (const TrialOutcome& t : r.trials) {
    EXPECT_FALSE(t.failed) << t.error;
    EXPECT_EQ(t.metrics.min_agent_clearance_m, r.trials[0].metrics.min_agent_clearance_m);
  }
  EXPECT_EQ(r.summary.min_clearance_m.min, r.summary.min_clearance_m.p50);
}

// Two drones on the tracking MPC (which knows nothing of the other) swap places head-on at the
// same altitude: every trial collides.
TEST(MonteCarloTest, HeadOnTrackingCollidesInEveryTrial) {
  Scenario s = LoadScenario("single-hover");
  s.duration = 6.0;
  s.simulation.noise = SensorNoiseSpec::Realistic();
  s.controller.type = "tracking";
  s.agents.resize(2);
  s.agents[0].name = "d1";
  s.agents[0].start = Vec3(-2, 0, 1.5);
  s.agents[0].goal = Vec3(2, 0, 1.5);
  s.agents[1].name = "d2";
  s.agents[1].start = Vec3(2, 0, 1.5);
  s.agents[1].goal = Vec3(-2, 0, 1.5);
  const MonteCarloResult r = RunTrials(s, 4);
  const MonteCarloSummary& m = r.summary;
  EXPECT_EQ(m.collision_trials, 4);
  EXPECT_GE(m.collisions, 4);
  EXPECT_EQ(m.collision_probability, 1.0);
  EXPECT_NEAR(m.ci95_low, 0.510109163545, 1e-11);  // Wilson(4, 4)
  EXPECT_EQ(m.ci95_high, 1.0);
  EXPECT_LT(m.min_clearance_m.min, 0.0);  // in contact
  for (const TrialOutcome& t : r.trials) EXPECT_GT(t.metrics.collisions, 0) << t.trial;
}

TEST(MonteCarloTest, FailedTrialsAreRecordedNotThrownAndLeaveTheRates) {
  Scenario s = TwoHoverers();
  s.controller.type = "no-such-controller";  // MakeController throws in every trial
  const MonteCarloResult r = RunTrials(s, 2);
  ASSERT_EQ(r.trials.size(), 2u);
  for (const TrialOutcome& t : r.trials) {
    EXPECT_TRUE(t.failed);
    EXPECT_FALSE(t.error.empty());
  }
  EXPECT_EQ(r.summary.failed_trials, 2);
  EXPECT_EQ(r.summary.completed_trials, 0);
  EXPECT_EQ(r.summary.collision_probability, 0.0);
  // A rate over no completed trial: Wilson(0, 0) = [0, 1].
  EXPECT_EQ(std::make_pair(r.summary.ci95_low, r.summary.ci95_high), WilsonInterval(0, 0));
}

TEST(MonteCarloTest, SummaryPoolsPerTrialMetrics) {
  std::vector<TrialOutcome> trials(3);
  for (int k = 0; k < 3; ++k) {
    trials[k].trial = k;
    trials[k].metrics.solve_time_ms.count = 10;
    trials[k].metrics.solve_time_ms.p50 = 1.0 + k;
    trials[k].metrics.solve_time_ms.p95 = 2.0 + k;
    trials[k].metrics.solve_time_ms.max = 5.0 * (k + 1);
    trials[k].metrics.solver_failures = k;
  }
  trials[0].metrics.collisions = 2;
  trials[0].metrics.min_agent_clearance_m = -0.1;
  trials[1].metrics.all_reached = true;
  trials[1].metrics.makespan_s = 7.5;
  trials[1].metrics.min_agent_clearance_m = 0.8;
  trials[1].metrics.min_obstacle_clearance_m = 0.3;  // the smaller of the two counts
  trials[2].metrics.min_obstacle_clearance_m = 0.5;
  const MonteCarloSummary m = SummarizeTrials(trials);
  EXPECT_EQ(m.collision_trials, 1);
  EXPECT_EQ(m.collisions, 2);
  EXPECT_NEAR(m.collision_probability, 1.0 / 3.0, 1e-15);
  EXPECT_EQ(m.all_reached_trials, 1);
  EXPECT_EQ(m.makespan_s.count, 1);
  EXPECT_EQ(m.makespan_s.mean, 7.5);
  EXPECT_EQ(m.min_clearance_m.count, 3);
  EXPECT_EQ(m.min_clearance_m.min, -0.1);
  EXPECT_EQ(m.min_clearance_m.p5, -0.1);
  EXPECT_EQ(m.min_clearance_m.p50, 0.3);
  EXPECT_NEAR(m.min_clearance_m.mean, 0.7 / 3.0, 1e-15);
  EXPECT_EQ(m.solve_time_p50_ms.p50, 2.0);
  EXPECT_EQ(m.solve_time_p95_ms.p50, 3.0);
  EXPECT_EQ(m.solve_time_max_ms, 15.0);
  EXPECT_EQ(m.solves, 30);
  EXPECT_EQ(m.solver_failures, 3);
}

}  // namespace
}  // namespace swarmpc
