#include "swarmpc/control/orca_mpc.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "control/orca_common.h"
#include "control/plan_link.h"
#include "control/swarm_commands.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/agent_pool.h"
#include "swarmpc/control/path_follower.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/nlp/qp_solvers.h"
#include "swarmpc/planning/path_planner.h"
#include "swarmpc/risk/prediction_errors.h"
#include "swarmpc/risk/risk_measures.h"
#include "swarmpc/sim/moving_obstacles.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

// --- options ------------------------------------------------------------------------------------

bool OrcaMpcOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!tracking.IsValid(error)) return false;
  const OrcaSpec& o = orca;
  if (!(o.tau > 0) || !(o.tau_min > 0) || o.tau_min > o.tau) {
    return fail("need 0 < tau_min <= tau");
  }
  if (!(o.agent_margin >= 0) || !(o.obstacle_margin >= 0)) return fail("margins must be >= 0");
  if (!(o.z_scale >= 1.0)) return fail("z_scale must be >= 1");
  if (!(o.sensing_radius > 0)) return fail("sensing_radius must be > 0");
  if (o.max_neighbors < 1 || o.max_obstacles < 0) {
    return fail("max_neighbors must be >= 1 and max_obstacles >= 0");
  }
  if (!(o.slack_l2 >= 0) || !(o.slack_l1 >= 0) || o.slack_l2 + o.slack_l1 <= 0) {
    return fail("ORCA penalties must be >= 0 and not both 0");
  }
  if (!(o.right_hand_bias >= 0 && o.right_hand_bias < 0.5)) {
    return fail("right_hand_bias must be in [0, 0.5)");
  }
  if (!(o.planner_resolution > 0)) return fail("planner_resolution must be > 0");
  if (threads < 0) return fail("threads must be >= 0");
  if (!(risk.alpha > 0 && risk.alpha < 1)) return fail("risk alpha must be in (0, 1)");
  if (!(risk.theta >= 0) || !(risk.max_margin >= 0)) {
    return fail("risk theta and max_margin must be >= 0");
  }
  if (risk.samples < 1) return fail("risk samples must be >= 1");
  return true;
}

OrcaMpcOptions OrcaMpcOptions::FromScenario(const Scenario& scenario) {
  OrcaMpcOptions o;
  o.tracking = TrackingMpcOptions::FromScenario(scenario);
  o.orca = scenario.controller.orca;
  o.risk = scenario.controller.risk;
  o.threads = scenario.controller.threads;
  return o;
}

std::shared_ptr<const PathPlanner> OrcaMpcOptions::MakePathPlanner(const WorldSpec& world) const {
  if (world.obstacles.empty()) return nullptr;
  PathPlannerOptions po;
  po.resolution = orca.planner_resolution;
  po.clearance = ObstacleDistance() + 0.05;  // a little more than d_min
  return std::make_shared<PathPlanner>(world.bounds_min, world.bounds_max, world.ObstacleShapes(),
                                       po);
}

OrcaPairShape OrcaMpcOptions::PairShape() const {
  OrcaPairShape shape;
  shape.combined_radius = 2.0 * tracking.body_radius + orca.agent_margin;
  shape.z_scale = orca.z_scale;
  return shape;
}

// --- per-drone and shared state ---------------------------------------------------------------

struct OrcaMpc::Shared {
  Shared(const VehicleParams& vehicle, const OrcaMpcOptions& options)
      : tracking(vehicle, options.tracking), pool(options.threads) {}
  TrackingMpc tracking;  // the model, the base QP (cost, limits) and the LQR brake
  AgentPool pool;
  NeighborIndex index;
  std::vector<Polytope> obstacles;
  std::vector<MovingObstacleSpec> moving;  // shapes only: their motion is perceived
  std::shared_ptr<const PathPlanner> planner;
  // Broadcast plans x_0..x_N (kept for the link delay); drone i stages only its own.
  internal::PlanRing plans;
};

struct OrcaMpc::Agent {
  Agent(std::shared_ptr<const PathPlanner> planner, double sight_clearance)
      : follower(std::move(planner), sight_clearance) {}
  OcpQp qp;
  std::unique_ptr<QpSolver> solver;
  OcpQpSolution solution;
  bool have_warm = false;
  internal::PlanMemory plan;  // the last accepted plan
  PathFollower follower;
  internal::StallYield stall_yield;
  // Scratch, reused every step.
  std::vector<int> neighbors;
  std::vector<std::tuple<double, int, int>> threat_scratch;
  std::vector<std::pair<double, int>> near_obstacles, near_moving;
  std::vector<Vec3> own_pos, own_vel;
  // Predictions x_0..x_N of each constraining neighbour (row r) and moving obstacle.
  std::vector<std::vector<Vec3>> nb_pos, nb_vel, mv_pos;
  std::vector<PredictionErrorTracker*> nb_errors, mv_errors;  // null: no risk samples
  internal::PlanInbox received;                               // plans from neighbours (share_plans)
  // Risk: error buffers per neighbour / moving obstacle (stable addresses: nb_errors points in).
  internal::ErrorRecords tracked;
  double max_margin = 0.0;  // the largest tightening of the last QP [m]
};

OrcaMpc::OrcaMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
                 const OrcaMpcOptions& options)
    : num_agents_(num_agents), options_(options) {
  std::string error;
  if (num_agents < 1) throw std::invalid_argument("orca-mpc: needs at least one agent");
  if (!options.IsValid(&error)) throw std::invalid_argument("orca-mpc: " + error);
  shared_ = std::make_unique<Shared>(vehicle, options_);
  Shared& sh = *shared_;
  sh.obstacles = world.ObstacleShapes();
  sh.moving = world.moving_obstacles;
  sh.planner = options_.MakePathPlanner(world);
  const int n_h = options_.tracking.horizon;
  const int ng = rows_per_stage();
  const std::vector<Vec3> plan(static_cast<size_t>(n_h) + 1, Vec3::Zero());
  sh.plans.Reset(num_agents, n_h);  // grows to the link delay + 1 on the first step that knows it
  const int k_max = options_.orca.max_neighbors;
  for (int i = 0; i < num_agents; ++i) {
    auto agent = std::make_unique<Agent>(sh.planner, options_.SightClearance());
    agent->qp = sh.tracking.qp();
    for (int k = 1; k <= n_h; ++k) {
      OcpQpStage& st = agent->qp.stages[static_cast<size_t>(k)];
      st.C = Eigen::MatrixXd::Zero(ng, kNx);
      st.D = Eigen::MatrixXd::Zero(ng, st.nu());
      st.d_lo = Eigen::VectorXd::Constant(ng, -kInf);
      st.d_hi = Eigen::VectorXd::Constant(ng, kInf);
      st.d_soft_l2 = Eigen::VectorXd::Constant(ng, options_.orca.slack_l2);
      st.d_soft_l1 = Eigen::VectorXd::Constant(ng, options_.orca.slack_l1);
    }
    agent->solver = MakeQpSolver(options_.tracking.solver);
    if (!agent->solver) {
      throw std::invalid_argument("orca-mpc: unknown QP solver '" + options_.tracking.solver + "'");
    }
    agent->plan.Reset(n_h);
    agent->own_pos.resize(static_cast<size_t>(n_h) + 1);
    agent->own_vel.resize(static_cast<size_t>(n_h) + 1);
    agent->neighbors.reserve(static_cast<size_t>(3 * k_max) + 1);
    agent->nb_pos.assign(static_cast<size_t>(k_max), plan);
    agent->nb_vel = agent->nb_pos;
    agent->nb_errors.assign(static_cast<size_t>(k_max), nullptr);
    agent->mv_pos.assign(static_cast<size_t>(moving_obstacle_rows()), plan);
    agent->mv_errors.assign(static_cast<size_t>(moving_obstacle_rows()), nullptr);
    agents_.push_back(std::move(agent));
  }
}

OrcaMpc::~OrcaMpc() = default;

int OrcaMpc::static_obstacle_rows() const {
  return std::min<int>(options_.orca.max_obstacles, static_cast<int>(shared_->obstacles.size()));
}

int OrcaMpc::moving_obstacle_rows() const {
  return std::min<int>(options_.orca.max_obstacles, static_cast<int>(shared_->moving.size()));
}

int OrcaMpc::rows_per_stage() const {
  return options_.orca.max_neighbors + static_obstacle_rows() + moving_obstacle_rows();
}

const OcpQp& OrcaMpc::last_qp(int agent) const { return agents_[static_cast<size_t>(agent)]->qp; }

double OrcaMpc::last_max_margin(int agent) const {
  return agents_[static_cast<size_t>(agent)]->max_margin;
}

// --- one drone -----------------------------------------------------------------------------------

void OrcaMpc::StepAgent(int i, long tick, const std::vector<State>& measured,
                        const std::vector<Vec3>& goals, double time, const Perception* perception,
                        const PlanSource& plans, OrcaMpcResult* result) {
  const Clock::time_point start = Clock::now();
  const size_t is = static_cast<size_t>(i);
  Agent& a = *agents_[is];
  Shared& sh = *shared_;
  const OrcaSpec& orca = options_.orca;
  const RiskSpec& risk = options_.risk;
  const bool risky = risk.type != RiskType::kDeterministic;
  const int n_h = options_.tracking.horizon;
  const double dt = options_.tracking.dt;
  const State& x0 = measured[is];
  const Vec3 p0 = Position(x0), v0 = Velocity(x0);
  // What this drone perceives of drone j: the broadcast state, plus its sensing noise.
  auto seen_agent = [&](int j) -> PerceivedMotion {
    if (perception != nullptr) return perception->Agent(i, j);
    return {Position(measured[static_cast<size_t>(j)]), Velocity(measured[static_cast<size_t>(j)])};
  };

  // Own predictions for l = 0..N: the previous plan shifted by one step (made one step ago, its
  // state l + 1 is the prediction for step l now), else constant velocity.
  a.own_pos[0] = p0;
  a.own_vel[0] = v0;
  for (int l = 1; l <= n_h; ++l) {
    const size_t ls = static_cast<size_t>(l);
    if (a.plan.valid) {
      const Eigen::VectorXd& x = a.plan.x[static_cast<size_t>(std::min(l + 1, n_h))];
      a.own_vel[ls] = x.segment<3>(kVx);
      a.own_pos[ls] = x.head<3>() + (l + 1 > n_h ? Vec3(dt * a.own_vel[ls]) : Vec3::Zero());
    } else {
      a.own_pos[ls] = p0 + (l * dt) * v0;
      a.own_vel[ls] = v0;
    }
  }

  // Neighbours a drone could sense within the sensing radius: the 3K nearest by their broadcast
  // positions, of which the K closest at predicted closest approach as this drone perceives
  // them. O(log N + K log K).
  sh.index.Nearest(p0, 3 * orca.max_neighbors, orca.sensing_radius, i, &a.neighbors);
  internal::MostThreateningFirst(
      p0, v0, orca.tau, orca.max_neighbors,
      [&](int j) {
        const PerceivedMotion s = seen_agent(j);
        State x = State::Zero();
        x.segment<3>(kX) = s.position;
        x.segment<3>(kVx) = s.velocity;
        return x;
      },
      &a.neighbors, &a.threat_scratch);
  result->neighbors[is] = static_cast<int>(a.neighbors.size());

  // Each neighbour's predictions x_0..x_N: from its last plan message that arrived (sent at
  // tick s, it is `tick − s` steps old: its state l + age is the prediction for step l),
  // else constant velocity from what this drone perceives. O(K N).
  const long newest_sent = tick - 1 - (perception != nullptr ? perception->delay_ticks() : 0);
  for (size_t r = 0; r < a.neighbors.size(); ++r) {
    const int j = a.neighbors[r];
    const PerceivedMotion s = seen_agent(j);
    std::vector<Vec3>& pos = a.nb_pos[r];
    std::vector<Vec3>& vel = a.nb_vel[r];
    // Plans are held for 3K neighbours at most (bounded memory per drone).
    const internal::ReceivedPlan* plan =
        orca.share_plans ? a.received.Update(i, j, tick, newest_sent, n_h, 3 * orca.max_neighbors,
                                             plans, perception)
                         : nullptr;
    internal::PredictNeighbor(s, plan, tick, n_h, dt, &pos, &vel);
    a.nb_errors[r] = nullptr;
    if (risky) {
      PredictionErrorTracker* errors = a.tracked.For(j, tick, n_h, risk.samples);
      errors->Update(tick, s.position, std::span<const Vec3>(pos).subspan(1));
      a.nb_errors[r] = errors;
    }
  }

  // Polytopes within reach of the horizon, nearest first. O(M) distance queries.
  const double d_min = options_.ObstacleDistance();
  const int obstacle_rows = static_obstacle_rows();
  const double reach = options_.tracking.limits.velocity.norm() * n_h * dt + d_min + 1.0;
  internal::NearObstacles(sh.obstacles, p0, reach, obstacle_rows, &a.near_obstacles);

  // Moving obstacles this drone senses, nearest first, predicted by constant velocity from what
  // it perceives. O(M_moving N).
  const int moving_rows = moving_obstacle_rows();
  a.near_moving.clear();
  if (moving_rows > 0 && perception != nullptr &&
      perception->num_moving_obstacles() == static_cast<int>(sh.moving.size())) {
    for (int m = 0; m < static_cast<int>(sh.moving.size()); ++m) {
      const PerceivedMotion s = perception->MovingObstacle(i, m);
      const double dist =
          MovingObstacleField::SignedDistance(sh.moving[static_cast<size_t>(m)], s.position, p0);
      if (dist < orca.sensing_radius) a.near_moving.emplace_back(dist, m);
    }
    std::sort(a.near_moving.begin(), a.near_moving.end());
    if (static_cast<int>(a.near_moving.size()) > moving_rows) {
      a.near_moving.resize(static_cast<size_t>(moving_rows));
    }
    for (size_t k = 0; k < a.near_moving.size(); ++k) {
      const int m = a.near_moving[k].second;
      const PerceivedMotion s = perception->MovingObstacle(i, m);
      std::vector<Vec3>& pos = a.mv_pos[k];
      for (int l = 0; l <= n_h; ++l)
        pos[static_cast<size_t>(l)] = s.position + (l * dt) * s.velocity;
      a.mv_errors[k] = nullptr;
      if (risky) {
        PredictionErrorTracker* errors = a.tracked.For(num_agents_ + m, tick, n_h, risk.samples);
        errors->Update(tick, s.position, std::span<const Vec3>(pos).subspan(1));
        a.mv_errors[k] = errors;
      }
    }
  }

  // Cost: track hover at the target (2.9); q_k = −Q_k x_ref with only positions non-zero.
  auto seen_state = [&](int j) {
    const PerceivedMotion s = seen_agent(j);
    State x = State::Zero();
    x.segment<3>(kX) = s.position;
    x.segment<3>(kVx) = s.velocity;
    return x;
  };
  const Vec3 target = a.stall_yield.Adjust(i, p0, goals[is], a.follower.Target(p0, goals[is], time),
                                           time, a.neighbors, seen_state);
  OcpQp& qp = a.qp;
  qp.x0 = x0;
  const OrcaPairShape shape = options_.PairShape();
  const double cos_b = std::cos(orca.right_hand_bias), sin_b = std::sin(orca.right_hand_bias);
  a.max_margin = 0.0;
  // The risk tightening δ = ρ(nᵀw) of one row (docs/risk.md): w are the thing's prediction
  // errors at look-ahead l, n the row's unit normal pointing from the thing to this drone.
  auto margin = [&](const PredictionErrorTracker* errors, int l, const Vec3& n) {
    if (errors == nullptr) return 0.0;
    const double delta = RiskMargin(risk, errors->Samples(l), n);
    a.max_margin = std::max(a.max_margin, delta);
    return delta;
  };
  for (int l = 1; l <= n_h; ++l) {
    const size_t ls = static_cast<size_t>(l);
    OcpQpStage& st = qp.stages[ls];
    st.q.noalias() = -st.Q.leftCols<3>() * target;
    // ORCA rows on the predicted velocity v_l (problem (4.1)); O(K) per stage. A risk margin δ
    // grows the pair's collision set by δ along the line of sight.
    const double tau_l = std::max(orca.tau - l * dt, orca.tau_min);
    for (int r = 0; r < orca.max_neighbors; ++r) {
      if (r >= static_cast<int>(a.neighbors.size())) {
        st.C.row(r).setZero();
        st.d_lo[r] = -kInf;
        continue;
      }
      const size_t rs = static_cast<size_t>(r);
      const Vec3& pj = a.nb_pos[rs][ls];
      const Vec3& vj = a.nb_vel[rs][ls];
      OrcaPairShape pair = shape;
      if (a.nb_errors[rs] != nullptr) {
        const Vec3 away = a.own_pos[ls] - pj;
        const double dist = away.norm();
        if (dist > 1e-9) pair.combined_radius += margin(a.nb_errors[rs], l, away / dist);
      }
      // A silent neighbour (distributed mode) no longer reciprocates: this drone takes the whole
      // avoidance, around a radius grown by its uncertainty.
      const double silent =
          perception != nullptr ? perception->silent_margin(a.neighbors[rs]) : 0.0;
      pair.combined_radius += silent;
      const OrcaPlaneResult orca_plane = ComputeOrcaPlane(
          pj - a.own_pos[ls], a.own_vel[ls], vj, pair, tau_l, dt, silent > 0.0 ? 1.0 : 0.5);
      const Vec3 n = internal::TurnAboutVertical(orca_plane.plane.normal, cos_b, sin_b);
      st.C.row(r).setZero();
      st.C.row(r).segment<3>(kVx) = n.transpose();
      st.d_lo[r] = n.dot(orca_plane.plane.point);
    }
    // Separating planes of nearby polytopes on the predicted position p_l: n·p ≥ n·c + d_min.
    for (int m = 0; m < obstacle_rows; ++m) {
      const int r = orca.max_neighbors + m;
      if (m >= static_cast<int>(a.near_obstacles.size())) {
        st.C.row(r).setZero();
        st.d_lo[r] = -kInf;
        continue;
      }
      const Polytope& poly =
          sh.obstacles[static_cast<size_t>(a.near_obstacles[static_cast<size_t>(m)].second)];
      Vec3 n;
      double offset;
      internal::SeparatingPlane(poly, a.own_pos[ls], &n, &offset);
      st.C.row(r).setZero();
      st.C.row(r).head<3>() = n.transpose();
      st.d_lo[r] = offset + d_min;
    }
    // Moving obstacles at their predicted position c_l: the separating plane of the sphere or
    // polytope moved to c_l, n·p ≥ n·(closest point) + d_min + δ. Non-cooperative: the drone
    // takes the whole avoidance on itself.
    for (int k = 0; k < moving_rows; ++k) {
      const int r = orca.max_neighbors + obstacle_rows + k;
      st.C.row(r).setZero();
      if (k >= static_cast<int>(a.near_moving.size())) {
        st.d_lo[r] = -kInf;
        continue;
      }
      const size_t ks = static_cast<size_t>(k);
      const MovingObstacleSpec& spec = sh.moving[static_cast<size_t>(a.near_moving[ks].second)];
      const Vec3& c = a.mv_pos[ks][ls];
      Vec3 n;
      double offset;
      if (spec.shape == MovingObstacleSpec::Shape::kSphere) {
        const Vec3 away = a.own_pos[ls] - c;
        n = away.norm() > 1e-9 ? Vec3(away.normalized()) : Vec3::UnitX();
        offset = n.dot(c) + spec.radius;
      } else {
        internal::SeparatingPlane(spec.body, a.own_pos[ls] - c, &n, &offset);
        offset += n.dot(c);
      }
      st.C.row(r).head<3>() = n.transpose();
      st.d_lo[r] = offset + d_min + margin(a.mv_errors[ks], l, n);
    }
  }

  // Solve, warm-started from the shifted previous solution.
  QpSolverOptions qo = options_.tracking.solver_options;
  qo.warm_start = a.have_warm;
  if (a.have_warm) ShiftOcpQpSolution(x0, &a.solution);
  QpSummary summary = a.solver->Solve(qp, qo, &a.solution);
  if (!summary.ok() && qo.warm_start) {
    qo.warm_start = false;  // a stale warm start can stall an interior point: retry cold
    summary = a.solver->Solve(qp, qo, &a.solution);
  }
  const bool good = summary.ok() && a.solution.u.size() == static_cast<size_t>(n_h) &&
                    a.solution.x.size() == static_cast<size_t>(n_h) + 1 &&
                    a.solution.u[0].allFinite();
  a.have_warm = good;
  // The solution, or the fallback: the shifted last plan, then the brake.
  if (internal::FlyAndStage(i, good, a.solution.x, a.solution.u, sh.tracking,
                            options_.tracking.limits.input, x0, &a.plan, &a.have_warm, &sh.plans,
                            &result->wrenches[is], &result->predicted[is])) {
    result->fallback[is] = 1;
  }
  result->solve_times_s[is] = SecondsSince(start);
}

// --- the swarm ---------------------------------------------------------------------------------

OrcaMpcResult OrcaMpc::EmptyResult() const {
  const size_t na = static_cast<size_t>(num_agents_);
  OrcaMpcResult result;
  result.wrenches.assign(na, shared_->tracking.model().u_eq);
  result.fallback.assign(na, 0);
  result.predicted.assign(na, {});
  result.solve_times_s.assign(na, 0.0);
  result.neighbors.assign(na, 0);
  return result;
}

void OrcaMpc::Brake(int i, const State& measured, OrcaMpcResult* result) {
  const size_t is = static_cast<size_t>(i);
  Agent& a = *agents_[is];
  result->fallback[is] = 1;
  internal::BrakeAfterThrow(i, shared_->tracking, measured, &a.plan, &a.have_warm, &shared_->plans,
                            &result->wrenches[is], &result->predicted[is]);
}

OrcaMpcResult OrcaMpc::Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                            double time, const Perception* perception) {
  const size_t na = static_cast<size_t>(num_agents_);
  Shared& sh = *shared_;
  OrcaMpcResult result = EmptyResult();
  if (perception != nullptr && perception->num_agents() != num_agents_) perception = nullptr;
  if (!internal::AllFinite(measured, goals, na)) {
    // Not a state a drone can act on: hold hover thrust, count every drone.
    result.fallback.assign(na, 1);
    result.failures = num_agents_;
    ++tick_;
    return result;
  }
  // Plan messages stay in flight for the link delay: keep that many ticks of broadcasts.
  sh.plans.SetDelay(perception != nullptr ? perception->delay_ticks() : 0);
  std::vector<Vec3> positions(na);
  for (size_t i = 0; i < na; ++i) positions[i] = Position(measured[i]);
  sh.index.Build(positions);
  sh.pool.ForEach(num_agents_, [&](int i) {
    try {
      StepAgent(i, tick_, measured, goals, time, perception, sh.plans, &result);
    } catch (...) {  // only allocation failure can get here: brake this drone
      Brake(i, measured[static_cast<size_t>(i)], &result);
    }
  });
  sh.plans.Commit(tick_);
  for (size_t i = 0; i < na; ++i) result.failures += result.fallback[i];
  ++tick_;
  return result;
}

OrcaMpcResult OrcaMpc::StepDrone(int agent, long tick, const std::vector<State>& measured,
                                 const std::vector<Vec3>& goals, double time,
                                 const Perception* perception, const PlanSource& plans,
                                 PlanView* broadcast, bool* broadcast_ok) {
  const size_t na = static_cast<size_t>(num_agents_);
  const size_t is = static_cast<size_t>(agent);
  Shared& sh = *shared_;
  OrcaMpcResult result = EmptyResult();
  *broadcast_ok = false;
  if (agent < 0 || agent >= num_agents_) return result;
  if (perception != nullptr && perception->num_agents() != num_agents_) perception = nullptr;
  if (!internal::AllFinite(measured, goals, na)) {
    result.fallback[is] = 1;
    result.failures = 1;
    return result;
  }
  std::vector<Vec3> positions(na);
  for (size_t i = 0; i < na; ++i) positions[i] = Position(measured[i]);
  sh.index.Build(positions);
  try {
    StepAgent(agent, tick, measured, goals, time, perception, plans, &result);
  } catch (...) {  // only allocation failure can get here: brake
    Brake(agent, measured[is], &result);
  }
  *broadcast_ok = sh.plans.Staged(agent, broadcast);
  result.failures = result.fallback[is];
  tick_ = tick + 1;
  return result;
}

// --- controllers ---------------------------------------------------------------------------------

std::unique_ptr<DroneController> MakeOrcaMpcDroneController(const Scenario& scenario, int agent) {
  OrcaMpcOptions options = OrcaMpcOptions::FromScenario(scenario);
  options.threads = 1;  // one drone per process
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("controller 'orca-mpc': " + error);
  }
  return std::make_unique<internal::PerDroneDroneController<OrcaMpc, OrcaMpcOptions>>(
      "orca-mpc", scenario, options, agent);
}

std::unique_ptr<SwarmController> MakeOrcaMpcController(const Scenario& scenario) {
  const OrcaMpcOptions options = OrcaMpcOptions::FromScenario(scenario);
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("controller 'orca-mpc': " + error);
  }
  return std::make_unique<internal::PerDroneSwarmController<OrcaMpc, OrcaMpcOptions>>(
      "orca-mpc", scenario, options);
}

}  // namespace swarmpc
