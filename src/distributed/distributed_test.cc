// The distributed mode over real DDS on loopback: the simulator and the agents as threads of
// this process (each its own participant), against the in-process run; faults; bad messages.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "swarmpc/dds/bus.h"
#include "swarmpc/distributed/node.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/scenario_parser.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc::distributed {
namespace {

/// A DDS domain of its own for each test of each process (ctest runs tests in parallel).
int TestDomain(int k) { return 1 + static_cast<int>((getpid() * 7 + k) % 200); }

NodeOptions Loopback(int k) {
  unsetenv("CYCLONEDDS_URI");
  NodeOptions o;
  o.dds.domain = TestDomain(k);
  o.dds.xml = dds::DdsConfig::LoopbackXml();
  o.startup_timeout_s = 60.0;
  o.peer_timeout_s = 1.0;
  o.sim_timeout_s = 20.0;
  return o;
}

/// Flies `scenario` with the simulator and one agent per drone as threads; `during` runs on
/// its own thread while they fly (may be empty).
SimResult FlyDistributed(const Scenario& scenario, const NodeOptions& options,
                         std::vector<AgentResult>* agents = nullptr,
                         const std::function<void()>& during = {}) {
  std::vector<AgentResult> results(scenario.agents.size());
  std::vector<std::thread> threads;
  for (size_t i = 0; i < scenario.agents.size(); ++i) {
    threads.emplace_back(
        [&, i] { results[i] = RunAgent(scenario, scenario.agents[i].name, options); });
  }
  std::thread extra;
  if (during) extra = std::thread(during);
  SimResult sim = RunSim(scenario, options);
  for (std::thread& t : threads) t.join();
  if (extra.joinable()) extra.join();
  if (agents != nullptr) *agents = results;
  return sim;
}

/// Largest difference between the two runs' true and measured states and commands.
double MaxDifference(const RunResult& a, const RunResult& b) {
  EXPECT_EQ(a.trajectory.size(), b.trajectory.size());
  double worst = 0.0;
  for (size_t k = 0; k < a.trajectory.size() && k < b.trajectory.size(); ++k) {
    const TrajectorySample& x = a.trajectory[k];
    const TrajectorySample& y = b.trajectory[k];
    EXPECT_EQ(x.agent, y.agent);
    worst = std::max({worst, (x.truth - y.truth).cwiseAbs().maxCoeff(),
                      (x.measured - y.measured).cwiseAbs().maxCoeff(),
                      (x.command - y.command).cwiseAbs().maxCoeff()});
  }
  return worst;
}

TEST(DistributedTest, LockStepFliesTheInProcessTrajectoryOfHexagonSwap) {
  const Scenario s = LoadScenario("hexagon-swap");
  const RunResult local = RunScenario(s);
  std::vector<AgentResult> agents;
  const SimResult remote = FlyDistributed(s, Loopback(1), &agents);
  const double diff = MaxDifference(local, remote.run);
  std::printf(
      "hexagon-swap: max |distributed − in-process| = %.3g; latency p50 %.2f ms p95 %.2f "
      "ms; %ld + %ld messages\n",
      diff, remote.stats.latency_ms.p50, remote.stats.latency_ms.p95, remote.stats.messages_sent,
      remote.stats.agent_messages_sent);
  EXPECT_LE(diff, 1e-9);
  EXPECT_TRUE(remote.run.metrics.all_reached);
  EXPECT_EQ(remote.run.metrics.collisions, 0);
  EXPECT_EQ(remote.run.metrics.makespan_s, local.metrics.makespan_s);
  EXPECT_EQ(remote.stats.failsafe_ticks, 0);
  EXPECT_TRUE(remote.stats.silent.empty());
  EXPECT_EQ(remote.stats.rejected_messages, 0);
  EXPECT_EQ(remote.stats.commands, 6L * remote.run.metrics.controller_ticks);
  for (const AgentResult& a : agents) {
    EXPECT_TRUE(a.sim_finished);
    EXPECT_EQ(a.ticks, remote.run.metrics.controller_ticks);
  }
}

TEST(DistributedTest, LockStepMatchesWithNoiseSharedPlansLossDelayAndMovingObstacles) {
  // crossing-noisy: realistic estimates, observation noise, shared plans over a link that loses
  // 20 % and delays 0.1 s (the scenario's own link model, the same in both); uncooperative:
  // random-walking moving obstacles, risk-aware rows on learnt errors.
  for (const char* name : {"crossing-noisy", "uncooperative"}) {
    SCOPED_TRACE(name);
    Scenario s = LoadScenario(name);
    s.duration = 6.0;
    if (std::string(name) == "crossing-noisy") s.controller.risk.type = RiskType::kDrCvar;
    const RunResult local = RunScenario(s);
    const SimResult remote =
        FlyDistributed(s, Loopback(std::string(name) == "uncooperative" ? 3 : 2));
    const double diff = MaxDifference(local, remote.run);
    std::printf("%s: max |distributed − in-process| = %.3g\n", name, diff);
    EXPECT_LE(diff, 1e-9);
    ASSERT_EQ(local.moving_obstacles.size(), remote.run.moving_obstacles.size());
    EXPECT_EQ(remote.run.metrics.collisions, local.metrics.collisions);
  }
}

TEST(DistributedTest, LockStepFliesOrcaAndObcaRiskAsInProcess) {
  // The other per-drone controller types: pure ORCA (no plans) on the whole swap, and the
  // polyhedral risk NLP (IPOPT in each agent, plans shared, chance constraints on learnt errors)
  // on two of its drones for the first ticks: its solves take 0.1-2 s each.
  struct Case {
    const char* type;
    size_t drones;
    double duration;
    int domain;
  };
#if defined(__SANITIZE_ADDRESS__)
  const double nlp_seconds = 0.5;  // IPOPT under the sanitizer is ~6x slower
#else
  const double nlp_seconds = 1.0;
#endif
  for (const Case& c : {Case{"orca", 6, 0.0, 6}, Case{"obca-risk", 2, nlp_seconds, 7}}) {
    SCOPED_TRACE(c.type);
    Scenario s = LoadScenario("hexagon-swap");
    s.agents.resize(c.drones);
    s.controller.type = c.type;
    s.controller.orca.share_plans = true;
    s.controller.risk.type = RiskType::kChance;
    if (c.duration > 0) s.duration = c.duration;
    const RunResult local = RunScenario(s);
    NodeOptions options = Loopback(c.domain);
    // The agent threads share this process's one IPOPT lock (separate processes do not): a
    // tick takes the sum of their solves, so the lock-step timeout must be generous.
    if (std::string(c.type) == "obca-risk") options.peer_timeout_s = 30.0;
    std::vector<AgentResult> agents;
    const SimResult remote = FlyDistributed(s, options, &agents);
    const double diff = MaxDifference(local, remote.run);
    std::printf("%s: max |distributed − in-process| = %.3g over %d ticks\n", c.type, diff,
                remote.run.metrics.controller_ticks);
    EXPECT_LE(diff, 1e-9);
    EXPECT_GT(remote.run.metrics.controller_ticks, 0);
    EXPECT_EQ(remote.run.metrics.reached, local.metrics.reached);
    EXPECT_EQ(remote.run.metrics.collisions, 0);
    EXPECT_EQ(remote.stats.failsafe_ticks, 0);
    EXPECT_TRUE(remote.stats.silent.empty());
    for (const AgentResult& a : agents) EXPECT_EQ(a.ticks, remote.run.metrics.controller_ticks);
  }
}

TEST(DistributedTest, BadMessagesAreRejectedCountedAndNeverFlown) {
  // A rogue participant publishes malformed and foreign messages on the drones' topics during
  // the flight: every one is dropped and counted, and the flight is the in-process one.
  Scenario s = LoadScenario("hexagon-swap");
  s.duration = 4.0;
  const RunResult local = RunScenario(s);
  const NodeOptions options = Loopback(4);
  std::atomic<int> sent{0};
  auto rogue = [&] {
    dds::Participant p(options.dds);
    dds::Writer<dds::CommandMsg> cmd(p, CommandTopic("d1"));
    dds::Writer<dds::PlanMsg> plan(p, PlanTopic("d2"));
    dds::Writer<dds::DroneStateMsg> state(p, StateTopic("d3"));
    dds::Writer<dds::DroneStateMsg> estimate(p, EstimateTopic("d4"));
    for (int k = 0; k < 40; ++k) {
      const dds::TimeStamp stamp = dds::TimeStamp::FromSeconds(0.1 * k);
      Input u = Input::Zero();
      u[1] = std::numeric_limits<double>::quiet_NaN();
      sent += cmd.Write({"d1", stamp, u});  // NaN torque
      sent += plan.Write({"d2", stamp, 0.1, {Vec3::Zero(), Vec3::Zero()}, {Vec3::Zero()}});
      sent += state.Write({"d4", stamp, State::Zero()});  // d4 on d3's topic
      State x = State::Zero();
      x[kZ] = std::numeric_limits<double>::infinity();
      sent += estimate.Write({"d4", stamp, x});  // non-finite estimate
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
  };
  std::vector<AgentResult> agents;
  const SimResult remote = FlyDistributed(s, options, &agents, rogue);
  long rejected_by_agents = 0;
  for (const AgentResult& a : agents) rejected_by_agents += a.rejected;
  std::printf("rogue messages written %d; rejected: sim + agents %ld (agents alone %ld)\n",
              sent.load(), remote.stats.rejected_messages, rejected_by_agents);
  EXPECT_GT(sent.load(), 0);
  EXPECT_GT(remote.stats.rejected_messages, 0);
  EXPECT_GT(rejected_by_agents, 0);
  EXPECT_LE(MaxDifference(local, remote.run), 1e-9);
}

TEST(DistributedTest, InjectedLossAndDelayStillFlySafely) {
  // 20 % of all messages between agents lost, the rest 100 ms late: hexagon-swap still
  // arrives without a collision.
  const Scenario s = LoadScenario("hexagon-swap");
  NodeOptions options = Loopback(5);
  options.faults.loss = 0.2;
  options.faults.delay_s = 0.1;
  std::vector<AgentResult> agents;
  const SimResult remote = FlyDistributed(s, options, &agents);
  long dropped = 0;
  for (const AgentResult& a : agents) dropped += a.dropped_by_faults;
  const RunMetrics& m = remote.run.metrics;
  std::printf(
      "loss 0.2 delay 0.1: reached %d/6, collisions %d, min clearance %.3f m, makespan "
      "%.2f s, dropped %ld\n",
      m.reached, m.collisions, m.min_agent_clearance_m.value_or(-1), m.makespan_s.value_or(-1),
      dropped);
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_TRUE(m.all_reached);
  EXPECT_TRUE(remote.stats.silent.empty());
}

}  // namespace
}  // namespace swarmpc::distributed
