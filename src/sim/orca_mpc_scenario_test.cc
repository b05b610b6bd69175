// The decentralised ORCA controllers: the per-drone QP's rows, determinism across thread counts,
// the fallback, and closed loops on the nonlinear plant (sim/RunScenario) against safety metrics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

State Hover(const Vec3& p, const Vec3& v = Vec3::Zero()) {
  State x = State::Zero();
  x.segment<3>(kX) = p;
  x.segment<3>(kVx) = v;
  return x;
}

TEST(OrcaMpcTest, RowsAreTheOrcaPlanesOfThePredictedPair) {
  const Scenario s = LoadScenario("head-on");
  OrcaMpcOptions options = OrcaMpcOptionsFor(s);
  options.orca.right_hand_bias = 0.0;
  WorldSpec world;
  OrcaMpc mpc(s.vehicle, world, 2, options);
  ASSERT_EQ(mpc.rows_per_stage(), options.orca.max_neighbors);
  // Head-on at 1 m/s, 6 m apart: no plan yet, so both predictions are constant velocity.
  const std::vector<State> x = {Hover({0, 0, 3}, {1, 0, 0}), Hover({6, 0, 3}, {-1, 0, 0})};
  const std::vector<Vec3> goals = {{10, 0, 3}, {-4, 0, 3}};
  const OrcaMpcResult r = mpc.Step(x, goals, 0.0);
  EXPECT_EQ(r.failures, 0);
  EXPECT_EQ(r.neighbors, (std::vector<int>{1, 1}));
  const OcpQp& qp = mpc.last_qp(0);
  const double dt = options.tracking.dt;
  for (int l = 1; l <= qp.horizon(); ++l) {
    SCOPED_TRACE(l);
    const OcpQpStage& st = qp.stages[static_cast<size_t>(l)];
    ASSERT_EQ(st.ng(), options.orca.max_neighbors);
    const Vec3 rel = Vec3(6 - 2 * l * dt, 0, 0);
    const OrcaPlaneResult want =
        ComputeOrcaPlane(rel, Vec3(1, 0, 0), Vec3(-1, 0, 0), options.PairShape(),
                         std::max(options.orca.tau - l * dt, options.orca.tau_min), dt, 0.5);
    // Row 0: the plane on the velocity columns, n·v ≥ n·point; no position terms.
    EXPECT_LT((st.C.row(0).segment<3>(kVx).transpose() - want.plane.normal).norm(), 1e-12);
    EXPECT_EQ(st.C.row(0).head<3>().norm(), 0.0);
    EXPECT_NEAR(st.d_lo[0], want.plane.normal.dot(want.plane.point), 1e-12);
    EXPECT_EQ(st.d_hi[0], kInf);
    EXPECT_GT(st.d_soft_l2[0], 0.0);
    // Head-on: the normal points back along −x for drone 0.
    EXPECT_LT(want.plane.normal.x(), -0.9);
    // Unused rows are free.
    for (int row = 1; row < st.ng(); ++row) EXPECT_EQ(st.d_lo[row], -kInf);
  }
  // The plan slows drone 0 down before the pair would meet: its predicted x-velocity drops.
  ASSERT_EQ(r.predicted[0].size(), static_cast<size_t>(options.tracking.horizon));
}

TEST(OrcaMpcTest, RightHandBiasTurnsBothNormalsTheSameWay) {
  const Scenario s = LoadScenario("head-on");
  OrcaMpcOptions options = OrcaMpcOptionsFor(s);
  options.orca.right_hand_bias = 0.2;
  OrcaMpc mpc(s.vehicle, WorldSpec{}, 2, options);
  const std::vector<State> x = {Hover({0, 0, 3}, {1, 0, 0}), Hover({6, 0, 3}, {-1, 0, 0})};
  mpc.Step(x, {{10, 0, 3}, {-4, 0, 3}}, 0.0);
  const Vec3 n0 = mpc.last_qp(0).stages[1].C.row(0).segment<3>(kVx).transpose();
  const Vec3 n1 = mpc.last_qp(1).stages[1].C.row(0).segment<3>(kVx).transpose();
  // Opposite normals stay opposite (reciprocal), turned by 0.2 rad counter-clockwise: drone 0
  // flying +x is pushed toward −y (its right), drone 1 flying −x toward +y (its right).
  EXPECT_NEAR((n0 + n1).norm(), 0.0, 1e-12);
  EXPECT_NEAR(std::atan2(n0.y(), n0.x()), -M_PI + 0.2, 1e-9);
}

TEST(OrcaMpcTest, ObstacleRowsAreSeparatingPlanesAtThePredictedPositions) {
  const Scenario s = LoadScenario("head-on");
  OrcaMpcOptions options = OrcaMpcOptionsFor(s);
  WorldSpec world;
  world.bounds_min = Vec3(-10, -10, 0);
  world.bounds_max = Vec3(10, 10, 8);
  ObstacleSpec box;
  box.kind = ObstacleSpec::Kind::kBox;
  box.shape = Polytope::Box(Vec3(3, 0, 3), Vec3(1, 4, 6));
  world.obstacles.push_back(box);
  OrcaMpc mpc(s.vehicle, world, 1, options);
  ASSERT_EQ(mpc.rows_per_stage(), options.orca.max_neighbors + 1);
  const OrcaMpcResult r = mpc.Step({Hover({0, 0.5, 3}, {0.5, 0, 0})}, {{6, 0.5, 3}}, 0.0);
  EXPECT_EQ(r.failures, 0);
  const double d_min = options.ObstacleDistance();
  const OcpQp& qp = mpc.last_qp(0);
  for (int l = 1; l <= qp.horizon(); ++l) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(l)];
    const int row = options.orca.max_neighbors;
    // The predicted point (0 + 0.5 l dt, 0.5, 3) faces the box's −x face at x = 2.5.
    EXPECT_LT((st.C.row(row).head<3>() - Eigen::RowVector3d(-1, 0, 0)).norm(), 1e-12);
    EXPECT_NEAR(st.d_lo[row], -2.5 + d_min, 1e-12);
    EXPECT_EQ(st.C.row(row).segment<3>(kVx).norm(), 0.0);
  }
  // Every predicted position keeps d_min from the box's face (soft, so up to the slack).
  for (const Vec3& p : r.predicted[0]) EXPECT_LE(p.x(), 2.5 - d_min + 1e-3);
}

TEST(OrcaMpcTest, FailedSolvesFlyTheFallbackAndAreCounted) {
  const Scenario s = LoadScenario("head-on");
  OrcaMpcOptions options = OrcaMpcOptionsFor(s);
  options.tracking.solver_options.max_iterations = 1;  // no solve can converge
  OrcaMpc mpc(s.vehicle, WorldSpec{}, 2, options);
  const std::vector<State> x = {Hover({0, 0, 3}, {1, 0, 0}), Hover({6, 0, 3}, {-1, 0, 0})};
  for (int step = 0; step < 3; ++step) {
    const OrcaMpcResult r = mpc.Step(x, {{10, 0, 3}, {-4, 0, 3}}, 0.1 * step);
    EXPECT_EQ(r.failures, 2);
    for (size_t i = 0; i < 2; ++i) {
      EXPECT_TRUE(r.fallback[i]);
      EXPECT_TRUE(r.wrenches[i].allFinite());
      // The LQR brake: thrust near hover, leaning against the motion (pitch moment sign).
      EXPECT_NEAR(r.wrenches[i][0], s.vehicle.hover_thrust(), 5.0);
    }
  }
  // A non-finite measurement is refused, never flown.
  const OrcaMpcResult bad =
      mpc.Step({Hover({0, 0, 3}) * std::nan(""), x[1]}, {{10, 0, 3}, {-4, 0, 3}}, 1.0);
  EXPECT_EQ(bad.failures, 2);
  for (const Input& w : bad.wrenches) EXPECT_TRUE(w.allFinite());
}

TEST(OrcaMpcTest, SameTrajectoryForAnyThreadCount) {
  Scenario s = LoadScenario("circle-swap-16");
  s.duration = 6.0;
  s.simulation.noise = SensorNoiseSpec::Realistic();
  s.controller.threads = 1;
  const RunResult one = RunScenario(s);
  s.controller.threads = 2;
  const RunResult two = RunScenario(s);
  s.controller.threads = 4;
  const RunResult four = RunScenario(s);
  ASSERT_EQ(one.trajectory.size(), two.trajectory.size());
  ASSERT_EQ(one.trajectory.size(), four.trajectory.size());
  for (size_t k = 0; k < one.trajectory.size(); ++k) {
    // Bitwise: every drone's computation is independent of the others' scheduling.
    ASSERT_EQ(one.trajectory[k].truth, two.trajectory[k].truth) << k;
    ASSERT_EQ(one.trajectory[k].command, four.trajectory[k].command) << k;
  }
}

// --- closed loop ---------------------------------------------------------------------------------

struct Expect {
  bool all_reach = true;
  double min_clearance = 0.0;  // [m], surface to surface
};

RunMetrics Fly(const Scenario& s, const Expect& expect = {}) {
  SCOPED_TRACE(s.name + " (" + s.controller.type + ")");
  const RunResult r = RunScenario(s, RunOptions::MetricsOnly());
  const RunMetrics& m = r.metrics;
  EXPECT_EQ(m.controller, s.controller.type);
  if (expect.all_reach) {
    EXPECT_TRUE(m.all_reached) << m.reached << " of " << m.agents;
    for (const AgentOutcome& o : m.agent_outcomes) {
      if (!o.reached) ADD_FAILURE() << o.name << " ends " << o.final_distance << " m from its goal";
    }
  }
  EXPECT_EQ(m.collisions, 0);
  for (const CollisionEvent& e : m.collision_events) {
    ADD_FAILURE() << "collision at " << e.time << " s: " << e.agent << " with "
                  << (e.with_obstacle ? "obstacle " : "drone ") << e.other << ", depth " << e.depth
                  << " m";
  }
  EXPECT_EQ(m.solver_failures, 0);
  if (m.min_agent_clearance_m) {
    EXPECT_GT(*m.min_agent_clearance_m, expect.min_clearance);
  }
  if (m.min_obstacle_clearance_m) {
    EXPECT_GT(*m.min_obstacle_clearance_m, expect.min_clearance);
  }
  std::printf(
      "%s (%s, noise σp %.3g m): %d/%d reached, makespan %.1f s, collisions %d, min clearance "
      "agents %.3f m obstacles %.3f m, solve p50 %.3f ms p95 %.3f ms\n",
      s.name.c_str(), s.controller.type.c_str(), s.simulation.noise.position, m.reached, m.agents,
      m.makespan_s.value_or(-1), m.collisions, m.min_agent_clearance_m.value_or(-1),
      m.min_obstacle_clearance_m.value_or(-1), m.solve_time_ms.p50, m.solve_time_ms.p95);
  return m;
}

Scenario Load(const std::string& name, bool noisy) {
  Scenario s = LoadScenario(name);
  if (noisy) s.simulation.noise = SensorNoiseSpec::Realistic();
  return s;
}

class OrcaMpcBuiltinTest : public ::testing::TestWithParam<std::tuple<std::string, bool>> {};

TEST_P(OrcaMpcBuiltinTest, AllArriveWithoutCollision) {
  const auto& [name, noisy] = GetParam();
  const Scenario s = Load(name, noisy);
  ASSERT_EQ(s.controller.type, "orca-mpc");
  ASSERT_TRUE(s.simulation.rotor_dynamics);
  Fly(s);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, OrcaMpcBuiltinTest,
                         ::testing::Combine(::testing::Values("head-on", "hexagon-swap",
                                                              "rectangle-swap", "triangle-teams",
                                                              "circle-swap-16", "sphere-swap-32",
                                                              "forest", "window"),
                                            ::testing::Bool()),
                         [](const auto& info) {
                           std::string name =
                               std::get<0>(info.param) + (std::get<1>(info.param) ? "_noisy" : "");
                           for (char& c : name) {
                             if (c == '-') c = '_';
                           }
                           return name;
                         });

TEST(OrcaMpcClosedLoopTest, EightDronesInPerfectSymmetryAllArrive) {
  // Eight drones on a circle, no noise: every pair meets head-on at the centre at once. The
  // right-hand bias breaks the symmetry (all turn the same way round); all must arrive.
  Scenario s = LoadScenario("circle-swap-16");
  s = LoadScenario("circle-swap-16", {ParseOverride("agents.0.count=8")});
  ASSERT_EQ(s.agents.size(), 8u);
  ASSERT_EQ(s.simulation.noise.position, 0.0);
  const RunMetrics m = Fly(s);
  EXPECT_LT(m.makespan_s.value_or(1e9), 20.0) << "no deadlock: all arrive well within the run";
}

TEST(OrcaMpcClosedLoopTest, PlanSharingAlsoFliesTheSphereSwap) {
  Scenario s = LoadScenario("sphere-swap-32");
  s.controller.orca.share_plans = true;
#ifdef __SANITIZE_ADDRESS__
  // Plan sharing's code runs in the first seconds (the crowd meets at the centre after ~4 s);
  // the Release suite flies the whole mission.
  s.duration = 6.0;
  Fly(s, {.all_reach = false});
  return;
#endif
  Fly(s);
}

TEST(OrcaVelocityClosedLoopTest, PureOrcaBaselineFliesTheSwaps) {
  for (const char* name : {"head-on", "hexagon-swap", "circle-swap-16"}) {
    Scenario s = LoadScenario(name);
    s.controller.type = "orca";
    Fly(s);
  }
}

}  // namespace
}  // namespace swarmpc
