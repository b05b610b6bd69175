// ORCA-MPC among static polytopes other than the built-ins': a concave pocket, an off-centre
// window, and random pillar fields (the controller must not be tuned to one map).
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <string>

#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/scenario_parser.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

constexpr char kDecentralized[] = R"(
controller:
  type: orca-mpc
  weights: {Q: [3, 3, 3, 5, 5, 5, 5, 5, 5, 2, 2, 2], R: [5, 15, 15, 15]}
  limits: {velocity: [1.75, 1.75, 1.5], angle: 1.5, rate: 1.5, input: [5, 2, 2, 2]}
)";

void ExpectSafeArrival(const Scenario& s) {
  SCOPED_TRACE(s.name);
  const RunResult r = RunScenario(s, RunOptions::MetricsOnly());
  const RunMetrics& m = r.metrics;
  EXPECT_TRUE(m.all_reached) << m.reached << " of " << m.agents;
  for (const AgentOutcome& o : m.agent_outcomes) {
    if (!o.reached) ADD_FAILURE() << o.name << " ends " << o.final_distance << " m from its goal";
  }
  EXPECT_EQ(m.collisions, 0);
  EXPECT_EQ(m.solver_failures, 0);
  ASSERT_TRUE(m.min_obstacle_clearance_m.has_value());
  EXPECT_GT(*m.min_obstacle_clearance_m, 0.0);
  std::printf("%s: %d/%d reached, makespan %.1f s, min clearance agents %.3f obstacles %.3f m\n",
              s.name.c_str(), m.reached, m.agents, m.makespan_s.value_or(-1),
              m.min_agent_clearance_m.value_or(-1), *m.min_obstacle_clearance_m);
}

TEST(OrcaMpcObstacleTest, LeavesAConcavePocket) {
  // A U of boxes open toward −x; two drones start inside and must go round the back wall, one
  // from outside flies in against them.
  const Scenario s = ParseScenario(std::string(R"(
version: 1
name: pocket
duration: 60
vehicle: firefly
world:
  bounds: {min: [-8, -8, 0], max: [8, 8, 5]}
  obstacles:
    - box: {center: [2, 0, 2.5], size: [0.4, 5, 5]}
    - box: {center: [0, 2.3, 2.5], size: [4, 0.4, 5]}
    - box: {center: [0, -2.3, 2.5], size: [4, 0.4, 5]}
agents:
  - {name: a, start: [1, 0.8, 2], goal: [5, 0.5, 2]}
  - {name: b, start: [1, -0.8, 2.5], goal: [5, -1, 3]}
  - {name: c, start: [5, 0, 2], goal: [0.5, 0, 2.2]}
)") + kDecentralized,
                                   "pocket.yaml");
  ExpectSafeArrival(s);
}

TEST(OrcaMpcObstacleTest, PassesALowOffCentreWindowBothWays) {
  // A wall y = 1 with a 1.8 m window low and near one end; drones from both sides meet in it.
  const Scenario s = ParseScenario(std::string(R"(
version: 1
name: low-window
duration: 60
vehicle: firefly
world:
  bounds: {min: [-6, -6, 0], max: [6, 6, 6]}
  obstacles:
    - box: {center: [-1.75, 1, 3], size: [8.5, 0.4, 6]}
    - box: {center: [5.15, 1, 3], size: [1.7, 0.4, 6]}
    - box: {center: [3.4, 1, 0.3], size: [1.8, 0.4, 0.6]}
    - box: {center: [3.4, 1, 4.2], size: [1.8, 0.4, 3.6]}
agents:
  - {name: s1, start: [-4, -4, 3], goal: [-3, 4, 3]}
  - {name: s2, start: [0, -4, 4], goal: [1, 4, 1.5]}
  - {name: n1, start: [-4, 4, 2], goal: [-4, -4, 2]}
  - {name: n2, start: [2, 4, 4], goal: [0, -3.5, 4]}
)") + kDecentralized,
                                   "low-window.yaml");
  ExpectSafeArrival(s);
}

/// The forest's drones among `count` random pillars (boxes of random size and yaw) in
/// [−5, 5]², centres at least `spacing` apart.
Scenario RandomForest(unsigned seed, int count, double spacing) {
  Scenario s = LoadScenario("forest");
  s.name = "random-forest-" + std::to_string(seed);
  s.world.obstacles.clear();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-5, 5), size(0.6, 1.4), yaw(0, 3.14159);
  std::vector<Vec3> centres;
  for (int tries = 0; static_cast<int>(centres.size()) < count && tries < 10000; ++tries) {
    const Vec3 c(pos(rng), pos(rng), 3);
    bool far = true;
    for (const Vec3& o : centres) far = far && (c - o).norm() >= spacing;
    if (!far) continue;
    centres.push_back(c);
    ObstacleSpec box;
    box.kind = ObstacleSpec::Kind::kBox;
    box.shape = Polytope::Box(c, Vec3(size(rng), size(rng), 6), yaw(rng));
    s.world.obstacles.push_back(box);
  }
  return s;
}

TEST(OrcaMpcObstacleTest, CrossesRandomPillarFields) {
  for (unsigned seed : {11u, 12u, 13u}) ExpectSafeArrival(RandomForest(seed, 12, 2.6));
}

}  // namespace
}  // namespace swarmpc
