// Closed loop on the nonlinear plant (sim/RunScenario) with the centralised controller's fast
// method (SQP on the default QP backend).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "swarmpc/common/log.h"
#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

Scenario Centralized(const std::string& name) {
  return LoadScenario(name, {ParseOverride("controller.type=centralized")});
}

/// Max over control ticks of `MaxPrismPenetration` of the true positions (> 0: some drone was
/// inside another's downwash prism).
double MaxPenetration(const Scenario& s, const RunResult& r) {
  const size_t n = s.agents.size();
  const DownwashPrism prism = s.controller.centralized.prism;
  double worst = -1e9;
  std::vector<Vec3> positions(n);
  for (size_t k = 0; k + n <= r.trajectory.size(); k += n) {
    for (size_t i = 0; i < n; ++i) positions[i] = Position(r.trajectory[k + i].truth);
    worst = std::max(worst, MaxPrismPenetration(prism, positions));
  }
  return worst;
}

void ExpectSafeArrival(const std::string& name) {
  SCOPED_TRACE(name);
  const Scenario s = Centralized(name);
  SetLogSink(
      [](LogLevel, std::string_view message) {
        std::printf("  log: %.*s\n", static_cast<int>(message.size()), message.data());
      },
      LogLevel::kDebug);
  const RunResult r = RunScenario(s);
  SetLogSink(nullptr);
  const RunMetrics& m = r.metrics;
  EXPECT_EQ(m.controller, "centralized");
  EXPECT_TRUE(m.all_reached) << m.reached << " of " << m.agents;
  for (const AgentOutcome& o : m.agent_outcomes) {
    if (!o.reached) ADD_FAILURE() << o.name << " ends " << o.final_distance << " m from its goal";
  }
  if (!m.all_reached && !r.trajectory.empty()) {
    for (size_t i = 0; i < s.agents.size(); ++i) {
      const Vec3 p = Position(r.trajectory[r.trajectory.size() - s.agents.size() + i].truth);
      std::printf("  %s final (%.2f, %.2f, %.2f)\n", s.agents[i].name.c_str(), p.x(), p.y(), p.z());
    }
  }
  EXPECT_EQ(m.collisions, 0);
  EXPECT_EQ(m.solver_failures, 0);
  ASSERT_TRUE(m.min_agent_clearance_m.has_value());
  EXPECT_GT(*m.min_agent_clearance_m, 0.0);
  EXPECT_LT(MaxPenetration(s, r), 0.0) << "a drone entered another's downwash prism";
  std::printf(
      "%s: makespan %.1f s, min agent clearance %.3f m, max prism penetration %.3f m, "
      "tick p50 %.2f ms, p95 %.2f ms\n",
      name.c_str(), m.makespan_s.value_or(-1), m.min_agent_clearance_m.value_or(-1),
      MaxPenetration(s, r), m.step_wall_ms.p50, m.step_wall_ms.p95);
}

TEST(CentralizedClosedLoopTest, CubeDemoPassesBelowTheFlatFace) {
  const Scenario s = LoadScenario("cube-demo");
  ASSERT_EQ(s.controller.type, "centralized");
  const RunResult r = RunScenario(s);
  const RunMetrics& m = r.metrics;
  EXPECT_TRUE(m.all_reached);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_EQ(m.solver_failures, 0);
  ASSERT_TRUE(m.min_obstacle_clearance_m.has_value());
  EXPECT_GT(*m.min_obstacle_clearance_m, 0.0);
  // The cube spans [3, 7]^3; the straight line from (0, 0, 0) to (10, 10, 10) runs through its
  // centre. With |v_xy| <= 1.5 m/s per axis and |v_z| <= 0.5 m/s the drone reaches the cube's
  // footprint low and passes under the flat bottom face (thesis fig. 3.3): every sample over
  // the footprint is below z = 3 by d_min = body radius + obstacle margin,
  // and the margin also holds where it climbs out past the far edge (no corner grazing).
  const Polytope& cube = s.world.obstacles[0].shape;
  const double d_min = s.vehicle.body_radius + s.controller.centralized.obstacle_margin;
  double z_max = -1e9, best_clearance = 1e9;
  Vec3 nearest = Vec3::Zero();
  int under = 0;
  for (const TrajectorySample& t : r.trajectory) {
    const Vec3 p = Position(t.truth);
    const double d = cube.SignedDistance(p);
    if (d < best_clearance) {
      best_clearance = d;
      nearest = cube.ClosestPoint(p);
    }
    if (p.x() > 3 && p.x() < 7 && p.y() > 3 && p.y() < 7) {
      ++under;
      z_max = std::max(z_max, p.z());
    }
  }
  ASSERT_GT(under, 20) << "the path did not cross the cube's footprint";
  EXPECT_LT(z_max, 3.0 - d_min + 0.03);
  EXPECT_GT(best_clearance, d_min - 0.03);
  EXPECT_NEAR(nearest.z(), 3.0, 1e-6);  // the nearest approach is to the bottom face's rim
  std::printf(
      "cube-demo: %d samples over the footprint, max z there %.3f, min centre distance "
      "%.3f m at (%.2f, %.2f, %.2f), makespan %.1f s, tick p50 %.2f ms\n",
      under, z_max, best_clearance, nearest.x(), nearest.y(), nearest.z(),
      m.makespan_s.value_or(-1), m.step_wall_ms.p50);
}

TEST(CentralizedClosedLoopTest, HexagonSwap) { ExpectSafeArrival("hexagon-swap"); }
TEST(CentralizedClosedLoopTest, RectangleSwap) { ExpectSafeArrival("rectangle-swap"); }
TEST(CentralizedClosedLoopTest, HeadOn) { ExpectSafeArrival("head-on"); }
TEST(CentralizedClosedLoopTest, TriangleTeams) { ExpectSafeArrival("triangle-teams"); }

TEST(CentralizedClosedLoopTest, ObstacleFieldOfBoxesAndAHull) {
  const Scenario s = LoadScenario("obstacle-field");
  ASSERT_EQ(s.agents.size(), 4u);
  ASSERT_GE(s.world.obstacles.size(), 4u);
  EXPECT_TRUE(
      std::any_of(s.world.obstacles.begin(), s.world.obstacles.end(),
                  [](const ObstacleSpec& o) { return o.kind == ObstacleSpec::Kind::kHull; }));
  ExpectSafeArrival("obstacle-field");
}

}  // namespace
}  // namespace swarmpc
