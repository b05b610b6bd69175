// Risk-aware ORCA-MPC (docs/risk.md): error buffers, tightening of the neighbour and moving-
// obstacle rows, the four risk types on exact predictions, and plan messages lost or delayed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/nlp/qp_solvers.h"
#include "swarmpc/risk/risk_measures.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

State Moving(const Vec3& p, const Vec3& v) {
  State x = State::Zero();
  x.segment<3>(kX) = p;
  x.segment<3>(kVx) = v;
  return x;
}

constexpr RiskType kAllTypes[] = {RiskType::kDeterministic, RiskType::kChance, RiskType::kCvar,
                                  RiskType::kDrCvar};

/// Drone 0 is controlled; drone 1 is a phantom we move ourselves along a straight line (plus
/// `jitter` on its broadcast position, a deterministic zig-zag), crossing drone 0's path.
/// Returns drone 0's commands over `steps` steps and its largest risk margin.
std::vector<Input> FlyPastPhantom(RiskType type, double jitter, int steps, double* max_margin,
                                  double theta = 0.01) {
  const Scenario s = LoadScenario("head-on");
  OrcaMpcOptions options = OrcaMpcOptionsFor(s);
  options.risk.type = type;
  options.risk.theta = theta;
  WorldSpec world;
  OrcaMpc mpc(s.vehicle, world, 2, options);
  const double dt = options.tracking.dt;
  std::vector<Input> commands;
  *max_margin = 0.0;
  // Drone 0 flies its own closed loop on the linear model (x⁺ = A x + B u, exact).
  const TrackingMpcOptions& t = options.tracking;
  const DiscreteLinearModel model = HoverModel(s.vehicle, t.dt, t.discretization);
  State x0 = Moving({0, 0, 3}, {0, 0, 0});
  for (int k = 0; k < steps; ++k) {
    const double zig = (k % 2 == 0 ? 1.0 : -1.0) * jitter;
    const State x1 = Moving(Vec3(3.0, -4.0 + 0.8 * k * dt + zig, 3.0), Vec3(0, 0.8, 0));
    const OrcaMpcResult r = mpc.Step({x0, x1}, {Vec3(6, 0, 3), Vec3(3, 10, 3)}, k * dt);
    EXPECT_EQ(r.failures, 0);
    commands.push_back(r.wrenches[0]);
    *max_margin = std::max(*max_margin, mpc.last_max_margin(0));
    x0 = model.A * x0 + model.B * (r.wrenches[0] - model.u_eq);
  }
  return commands;
}

/// The QP formulation keeps CVaR's auxiliaries out of the QP: with the row's normal fixed (as
/// every row of the ORCA-MPC QP is), the Rockafellar–Uryasev epigraph with t and s_n (and, for
/// DR-CVaR, λ_θ) as extra QP variables has the same optimum as the row tightened by the closed
/// form δ = ρ(nᵀw). Both QPs, solved by IPOPT, must fly the same plan.
TEST(OrcaRiskTest, ClosedFormTighteningEqualsTheEpigraphQpWithAuxiliaries) {
  const Scenario scenario = LoadScenario("hexagon-swap");
  TrackingMpcOptions to = TrackingMpcOptionsFor(scenario);
  to.horizon = 10;
  const TrackingMpc tracking(scenario.vehicle, to);
  OcpQp base = tracking.qp();
  const int n_h = base.horizon();
  base.x0 = Moving(Vec3(0, 0, 3), Vec3(1, 0, 0));
  const Vec3 target(4, 0, 3);
  for (int k = 1; k <= n_h; ++k) {
    OcpQpStage& st = base.stages[static_cast<size_t>(k)];
    st.q = -st.Q.leftCols<3>() * target;
  }
  // A moving wall n·p ≥ b_l across the way, and S error samples of its position per stage.
  const Vec3 n = Vec3(-1, 0.3, 0).normalized();
  const int samples = 10;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 0.1);
  std::vector<double> b(static_cast<size_t>(n_h));
  std::vector<std::vector<Vec3>> w(static_cast<size_t>(n_h));
  for (int k = 1; k < n_h; ++k) {
    b[static_cast<size_t>(k)] = n.dot(Vec3(0.5 + 0.05 * k, 0, 3));
    for (int m = 0; m < samples; ++m) {
      w[static_cast<size_t>(k)].push_back(Vec3(normal(rng), normal(rng), normal(rng)) - 0.05 * n);
    }
  }
  for (RiskType type : {RiskType::kCvar, RiskType::kDrCvar}) {
    SCOPED_TRACE(std::string(RiskTypeName(type)));
    RiskSpec spec;
    spec.type = type;
    spec.alpha = 0.2;  // αS = 2: the tail is the two worst samples
    spec.theta = 0.01;
    spec.max_margin = 10.0;
    const bool dr = type == RiskType::kDrCvar;
    OcpQp tight = base, epi = base;
    for (int k = 1; k < n_h; ++k) {
      const size_t ks = static_cast<size_t>(k);
      // Tightened: one hard row n·p ≥ b + δ.
      OcpQpStage& t = tight.stages[ks];
      const double delta = RiskMargin(spec, w[ks], n);
      ASSERT_GT(delta, 0.0);
      t.C = Eigen::MatrixXd::Zero(1, kNx);
      t.C.row(0).head<3>() = n.transpose();
      t.D = Eigen::MatrixXd::Zero(1, t.nu());
      t.d_lo = Eigen::VectorXd::Constant(1, b[ks] + delta);
      t.d_hi = Eigen::VectorXd::Constant(1, std::numeric_limits<double>::infinity());
      // Epigraph: inputs [u (4), t, s_1..s_S, (λ_θ)], rows n·p + t + s_n ≥ b + n·w_n and
      // −αt − (1/S)Σ s_n − θ λ_θ ≥ 0, s ≥ 0, λ_θ ≥ ‖n‖ = 1 (the Lipschitz constant).
      OcpQpStage& e = epi.stages[ks];
      const int nu0 = e.nu(), aux = 1 + samples + (dr ? 1 : 0), nu = nu0 + aux;
      const auto grow = [&](Eigen::MatrixXd* m, int rows, int cols) {
        Eigen::MatrixXd g = Eigen::MatrixXd::Zero(rows, cols);
        g.topLeftCorner(m->rows(), m->cols()) = *m;
        *m = g;
      };
      grow(&e.B, e.B.rows(), nu);
      grow(&e.R, nu, nu);
      for (int a = nu0; a < nu; ++a) e.R(a, a) = 1e-9;  // strictly convex, negligible
      grow(&e.S, nu, kNx);
      Eigen::VectorXd r = Eigen::VectorXd::Zero(nu);
      r.head(nu0) = e.r;
      e.r = r;
      Eigen::VectorXd lo = Eigen::VectorXd::Zero(nu), hi = lo;
      lo.head(nu0) = e.u_lo;
      hi.head(nu0) = e.u_hi;
      lo[nu0] = -std::numeric_limits<double>::infinity();
      hi.tail(aux).setConstant(std::numeric_limits<double>::infinity());
      if (dr) lo[nu - 1] = 1.0;
      e.u_lo = lo;
      e.u_hi = hi;
      const int ng = samples + 1;
      e.C = Eigen::MatrixXd::Zero(ng, kNx);
      e.D = Eigen::MatrixXd::Zero(ng, nu);
      e.d_lo.resize(ng);
      e.d_hi = Eigen::VectorXd::Constant(ng, std::numeric_limits<double>::infinity());
      for (int m = 0; m < samples; ++m) {
        e.C.row(m).head<3>() = n.transpose();
        e.D(m, nu0) = 1.0;
        e.D(m, nu0 + 1 + m) = 1.0;
        e.d_lo[m] = b[ks] + n.dot(w[ks][static_cast<size_t>(m)]);
      }
      e.D(samples, nu0) = -spec.alpha;
      for (int m = 0; m < samples; ++m) e.D(samples, nu0 + 1 + m) = -1.0 / samples;
      if (dr) e.D(samples, nu - 1) = -spec.theta;
      e.d_lo[samples] = 0.0;
      e.d_soft_l2.resize(0);
      e.d_soft_l1.resize(0);
      t.d_soft_l2.resize(0);
      t.d_soft_l1.resize(0);
    }
    std::string error;
    ASSERT_TRUE(tight.IsValid(&error)) << error;
    ASSERT_TRUE(epi.IsValid(&error)) << error;
    QpSolverOptions qo;
    qo.warm_start = false;
    OcpQpSolution tight_ipopt, tight_riccati, epi_ipopt;
    ASSERT_TRUE(MakeQpSolver("ipopt")->Solve(tight, qo, &tight_ipopt).ok());
    ASSERT_TRUE(MakeQpSolver("riccati")->Solve(tight, qo, &tight_riccati).ok());
    ASSERT_TRUE(MakeQpSolver("ipopt")->Solve(epi, qo, &epi_ipopt).ok());
    double active = -1e9;
    for (int k = 1; k <= n_h; ++k) {
      const size_t ks = static_cast<size_t>(k);
      EXPECT_LT((tight_ipopt.x[ks] - epi_ipopt.x[ks]).norm(), 1e-5) << "stage " << k;
      EXPECT_LT((tight_riccati.x[ks] - epi_ipopt.x[ks]).norm(), 1e-5) << "stage " << k;
      if (k < n_h) {
        active = std::max(active, tight.stages[ks].d_lo[0] - n.dot(tight_ipopt.x[ks].head<3>()));
      }
    }
    EXPECT_GT(active, -1e-6);  // the tightened wall really constrains the plan
  }
}

TEST(OrcaRiskTest, ExactPredictionsGiveTheDeterministicSolutionForEveryType) {
  // The phantom moves at exactly constant velocity: every prediction error is zero, so every
  // risk type must fly exactly the deterministic commands, rows active or not.
  double margin = 0.0;
  const std::vector<Input> want = FlyPastPhantom(RiskType::kDeterministic, 0.0, 60, &margin);
  EXPECT_EQ(margin, 0.0);
  for (RiskType type : kAllTypes) {
    SCOPED_TRACE(std::string(RiskTypeName(type)));
    // DR-CVaR keeps the Wasserstein ball's worst case θ/α even on exact samples: with θ = 0 it
    // is the CVaR.
    const std::vector<Input> got = FlyPastPhantom(type, 0.0, 60, &margin, 0.0);
    // Errors are rounding (1e-16), not exact zeros.
    EXPECT_LT(margin, 1e-12);
    ASSERT_EQ(got.size(), want.size());
    for (size_t k = 0; k < got.size(); ++k) {
      EXPECT_LT((got[k] - want[k]).norm(), 1e-9) << "step " << k;
    }
  }
  // With θ > 0 the exact samples still get the ball's worst case: δ = θ/α.
  FlyPastPhantom(RiskType::kDrCvar, 0.0, 60, &margin, 0.004);
  EXPECT_NEAR(margin, 0.004 / 0.05, 1e-12);
}

TEST(OrcaRiskTest, NoisyNeighbourTightensTheRowsInOrder) {
  // A zig-zag of ±5 cm on the phantom's broadcast position: errors of ±5 or ±10 cm along y.
  double deterministic = 0, chance = 0, cvar = 0, dr_cvar = 0;
  FlyPastPhantom(RiskType::kDeterministic, 0.05, 40, &deterministic);
  FlyPastPhantom(RiskType::kChance, 0.05, 40, &chance);
  FlyPastPhantom(RiskType::kCvar, 0.05, 40, &cvar);
  FlyPastPhantom(RiskType::kDrCvar, 0.05, 40, &dr_cvar);
  EXPECT_EQ(deterministic, 0.0);
  EXPECT_GT(chance, 0.01);
  EXPECT_GT(cvar, 0.01);
  EXPECT_LE(cvar, 0.1 + 1e-9);  // a sample-average CVaR never exceeds the largest error (10 cm)
  // DR-CVaR adds θ/α = 0.01 / 0.05 = 0.2 m to the CVaR of the same samples.
  EXPECT_NEAR(dr_cvar, cvar + 0.2, 0.02);
}

/// One drone crossing the path of one sphere that moves at constant velocity (no deviation,
/// a path long enough never to turn), with perfect sensing: all prediction errors are zero.
Scenario CrossingSphere() {
  Scenario s = LoadScenario("uncooperative");
  s.agents.resize(1);
  s.agents[0].start = Vec3(0, -4, 3);
  s.agents[0].goal = Vec3(0, 4, 3);
  s.world.bounds_min = Vec3(-30, -8, 0);
  s.world.bounds_max = Vec3(30, 8, 8);
  s.world.moving_obstacles.resize(1);
  MovingObstacleSpec& o = s.world.moving_obstacles[0];
  o.path = {Vec3(-3.5, 0, 3), Vec3(25, 0, 3)};
  o.speed = 1.0;
  o.deviation = MovingObstacleSpec::Deviation::kNone;
  s.simulation.noise = SensorNoiseSpec();
  s.simulation.observation_noise = ObservationNoiseSpec();
  s.duration = 12.0;
  return s;
}

TEST(OrcaRiskTest, MovingSphereIsAvoidedAndExactMotionGivesOneTrajectory) {
  Scenario s = CrossingSphere();
  s.controller.risk.theta = 0.0;
  std::vector<RunResult> runs;
  for (RiskType type : kAllTypes) {
    s.controller.risk.type = type;
    runs.push_back(RunScenario(s));
    const RunMetrics& m = runs.back().metrics;
    EXPECT_EQ(m.collisions, 0) << RiskTypeName(type);
    EXPECT_TRUE(m.all_reached) << RiskTypeName(type);
    ASSERT_TRUE(m.min_obstacle_clearance_m.has_value());
    EXPECT_GT(*m.min_obstacle_clearance_m, 0.0);
  }
  // The sphere crosses x = 0 at t = 3.5 s, when a drone flying straight would be there: the
  // drone detours. Exact predictions: every type flies the deterministic trajectory (up to the
  // rounding of the error samples; DR-CVaR with θ = 0).
  for (size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].trajectory.size(), runs[0].trajectory.size());
    for (size_t k = 0; k < runs[0].trajectory.size(); ++k) {
      ASSERT_LT((runs[r].trajectory[k].truth - runs[0].trajectory[k].truth).norm(), 1e-6)
          << "sample " << k << " of " << RiskTypeName(kAllTypes[r]) << ": "
          << runs[r].trajectory[k].truth.transpose() << " vs "
          << runs[0].trajectory[k].truth.transpose();
    }
  }
}

TEST(OrcaRiskTest, LearntMarginsKeepMoreClearanceFromAWanderingSphere) {
  Scenario s = CrossingSphere();
  MovingObstacleSpec& o = s.world.moving_obstacles[0];
  o.deviation = MovingObstacleSpec::Deviation::kOrnsteinUhlenbeck;
  o.sigma = 0.4;
  o.time_constant = 1.0;
  s.simulation.observation_noise.position = 0.05;
  double det_sum = 0, dr_sum = 0;
  const int seeds = 6;
  for (int seed = 1; seed <= seeds; ++seed) {
    s.simulation.seed = static_cast<std::uint64_t>(seed);
    s.controller.risk.type = RiskType::kDeterministic;
    const RunMetrics det = RunScenario(s, RunOptions::MetricsOnly()).metrics;
    s.controller.risk.type = RiskType::kDrCvar;
    const RunMetrics dr = RunScenario(s, RunOptions::MetricsOnly()).metrics;
    ASSERT_TRUE(det.min_obstacle_clearance_m && dr.min_obstacle_clearance_m);
    std::printf("seed %d: clearance deterministic %.3f m, dr-cvar %.3f m\n", seed,
                *det.min_obstacle_clearance_m, *dr.min_obstacle_clearance_m);
    det_sum += *det.min_obstacle_clearance_m;
    dr_sum += *dr.min_obstacle_clearance_m;
    EXPECT_EQ(dr.collisions, 0) << "seed " << seed;
  }
  // Same seeds, same obstacle motion: the learnt margins add clearance on average.
  EXPECT_GT(dr_sum / seeds, det_sum / seeds + 0.05);
}

TEST(OrcaRiskTest, LostAndDelayedPlansFallBackToOlderPlansAndConstantVelocity) {
  Scenario s = LoadScenario("hexagon-swap");
  s.controller.orca.share_plans = true;
  s.simulation.communication.loss = 0.5;
  s.simulation.communication.delay = 0.2;
  s.simulation.noise = SensorNoiseSpec::Realistic();
  const RunMetrics m = RunScenario(s, RunOptions::MetricsOnly()).metrics;
  EXPECT_EQ(m.collisions, 0);
  EXPECT_TRUE(m.all_reached);
  EXPECT_EQ(m.solver_failures, 0);
}

TEST(PerceptionTest, NoiseIsAPureFunctionOfObserverThingAndTick) {
  ObservationNoiseSpec noise;
  noise.position = 0.1;
  noise.velocity = 0.2;
  noise.bias = Vec3(0.01, 0, 0);
  CommunicationSpec link;
  link.loss = 0.2;
  link.delay = 0.1;
  Perception a(noise, link, 0.1, 7), b(noise, link, 0.1, 7), c(noise, link, 0.1, 8);
  EXPECT_EQ(a.delay_ticks(), 1);
  const std::vector<PerceivedMotion> agents = {{Vec3(0, 0, 3), Vec3::Zero()},
                                               {Vec3(2, 0, 3), Vec3(1, 0, 0)}};
  const std::vector<PerceivedMotion> movers = {{Vec3(5, 5, 3), Vec3(0, 1, 0)}};
  // Statistics over many ticks: mean = truth + bias, σ as configured, independent observers.
  double sum = 0, sum_sq = 0, cross = 0, vel_sq = 0;
  int delivered = 0;
  const int ticks = 20000;
  for (long t = 0; t < ticks; ++t) {
    a.BeginTick(t, agents, movers);
    b.BeginTick(t, agents, movers);
    c.BeginTick(t, agents, movers);
    const PerceivedMotion s01 = a.Agent(0, 1);
    EXPECT_EQ(s01.position, b.Agent(0, 1).position);  // same seed: same draws, any order
    EXPECT_NE(s01.position, c.Agent(0, 1).position);
    const double e = s01.position.x() - 2.0;
    sum += e;
    sum_sq += (e - 0.01) * (e - 0.01);
    cross += (e - 0.01) * (a.Agent(1, 0).position.x() - 0.01);  // another observer
    vel_sq += std::pow(a.MovingObstacle(0, 0).velocity.y() - 1.0, 2);
    delivered += a.Delivered(1, 0, t) ? 1 : 0;
  }
  EXPECT_NEAR(sum / ticks, 0.01, 4 * 0.1 / std::sqrt(ticks));
  EXPECT_NEAR(std::sqrt(sum_sq / ticks), 0.1, 0.003);
  EXPECT_NEAR(cross / ticks, 0.0, 4 * 0.01 / std::sqrt(ticks));
  EXPECT_NEAR(std::sqrt(vel_sq / ticks), 0.2, 0.006);
  EXPECT_NEAR(static_cast<double>(delivered) / ticks, 0.8, 0.012);
  // No noise configured: the broadcast state exactly.
  Perception exact(ObservationNoiseSpec(), CommunicationSpec(), 0.1, 1);
  exact.BeginTick(0, agents, movers);
  EXPECT_EQ(exact.Agent(0, 1).position, agents[1].position);
  EXPECT_EQ(exact.MovingObstacle(1, 0).velocity, movers[0].velocity);
  EXPECT_TRUE(exact.Delivered(0, 1, 0));
  EXPECT_EQ(exact.delay_ticks(), 0);
}

}  // namespace
}  // namespace swarmpc
