#include "swarmpc/control/orca_mpc.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "control/orca_common.h"
#include "control/swarm_commands.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/agent_pool.h"
#include "swarmpc/control/path_follower.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/planning/path_planner.h"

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
  return true;
}

OrcaMpcOptions OrcaMpcOptions::FromScenario(const Scenario& scenario) {
  OrcaMpcOptions o;
  o.tracking = TrackingMpcOptions::FromScenario(scenario);
  o.orca = scenario.controller.orca;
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
  std::shared_ptr<const PathPlanner> planner;
  // Broadcast plans x_0..x_N (positions, velocities) of the previous step, and the ones being
  // made now: drone i writes only next_*[i], reads only plan_*[j].
  std::vector<std::vector<Vec3>> plan_pos, plan_vel, next_pos, next_vel;
  std::vector<char> plan_ok, next_ok;
};

struct OrcaMpc::Agent {
  Agent(std::shared_ptr<const PathPlanner> planner, double sight_clearance)
      : follower(std::move(planner), sight_clearance) {}
  OcpQp qp;
  std::unique_ptr<QpSolver> solver;
  OcpQpSolution solution;
  bool have_warm = false;
  std::vector<Eigen::VectorXd> plan_x, plan_u;  // the last accepted plan
  bool plan_valid = false;
  int consecutive_fallbacks = 0;
  PathFollower follower;
  internal::StallYield stall_yield;
  // Scratch, reused every step.
  std::vector<int> neighbors;
  std::vector<std::tuple<double, int, int>> threat_scratch;
  std::vector<std::pair<double, int>> near_obstacles;
  std::vector<Vec3> own_pos, own_vel;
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
  sh.planner = options_.MakePathPlanner(world);
  const int n_h = options_.tracking.horizon;
  const int ng = rows_per_stage();
  const size_t na = static_cast<size_t>(num_agents);
  sh.plan_pos.assign(na, std::vector<Vec3>(static_cast<size_t>(n_h) + 1, Vec3::Zero()));
  sh.plan_vel = sh.next_pos = sh.next_vel = sh.plan_pos;
  sh.plan_ok.assign(na, 0);
  sh.next_ok.assign(na, 0);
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
    agent->plan_x.assign(static_cast<size_t>(n_h) + 1, State::Zero());
    agent->plan_u.assign(static_cast<size_t>(n_h), Input::Zero());
    agent->own_pos.resize(static_cast<size_t>(n_h) + 1);
    agent->own_vel.resize(static_cast<size_t>(n_h) + 1);
    agent->neighbors.reserve(static_cast<size_t>(options_.orca.max_neighbors) + 1);
    agents_.push_back(std::move(agent));
  }
}

OrcaMpc::~OrcaMpc() = default;

int OrcaMpc::rows_per_stage() const {
  const int obstacle_rows =
      std::min<int>(options_.orca.max_obstacles, static_cast<int>(shared_->obstacles.size()));
  return options_.orca.max_neighbors + obstacle_rows;
}

const OcpQp& OrcaMpc::last_qp(int agent) const { return agents_[static_cast<size_t>(agent)]->qp; }

// --- one drone -----------------------------------------------------------------------------------

void OrcaMpc::StepAgent(int i, const std::vector<State>& measured, const std::vector<Vec3>& goals,
                        double time, OrcaMpcResult* result) {
  const Clock::time_point start = Clock::now();
  const size_t is = static_cast<size_t>(i);
  Agent& a = *agents_[is];
  Shared& sh = *shared_;
  const OrcaSpec& orca = options_.orca;
  const int n_h = options_.tracking.horizon;
  const double dt = options_.tracking.dt;
  const State& x0 = measured[is];
  const Vec3 p0 = Position(x0), v0 = Velocity(x0);

  // Own predictions for l = 0..N: the previous plan shifted by one step (made one step ago, its
  // state l + 1 is the prediction for step l now), else constant velocity.
  a.own_pos[0] = p0;
  a.own_vel[0] = v0;
  for (int l = 1; l <= n_h; ++l) {
    const size_t ls = static_cast<size_t>(l);
    if (a.plan_valid) {
      const Eigen::VectorXd& x = a.plan_x[static_cast<size_t>(std::min(l + 1, n_h))];
      a.own_vel[ls] = x.segment<3>(kVx);
      a.own_pos[ls] = x.head<3>() + (l + 1 > n_h ? Vec3(dt * a.own_vel[ls]) : Vec3::Zero());
    } else {
      a.own_pos[ls] = p0 + (l * dt) * v0;
      a.own_vel[ls] = v0;
    }
  }

  // Neighbours a drone could sense within the sensing radius: the 3K nearest, of which the K
  // closest at predicted closest approach. O(log N + K log K).
  sh.index.Nearest(p0, 3 * orca.max_neighbors, orca.sensing_radius, i, &a.neighbors);
  internal::MostThreateningFirst(
      p0, v0, orca.tau, orca.max_neighbors, [&](int j) -> const State& { return measured[j]; },
      &a.neighbors, &a.threat_scratch);
  result->neighbors[is] = static_cast<int>(a.neighbors.size());

  // Polytopes within reach of the horizon, nearest first. O(M) distance queries.
  const double d_min = options_.ObstacleDistance();
  const int obstacle_rows = rows_per_stage() - orca.max_neighbors;
  const double reach = options_.tracking.limits.velocity.norm() * n_h * dt + d_min + 1.0;
  internal::NearObstacles(sh.obstacles, p0, reach, obstacle_rows, &a.near_obstacles);

  // Cost: track hover at the target (2.9); q_k = −Q_k x_ref with only positions non-zero.
  const Vec3 target =
      a.stall_yield.Adjust(i, p0, goals[is], a.follower.Target(p0, goals[is], time), time,
                           a.neighbors, [&](int j) -> const State& { return measured[j]; });
  OcpQp& qp = a.qp;
  qp.x0 = x0;
  const OrcaPairShape shape = options_.PairShape();
  const double cos_b = std::cos(orca.right_hand_bias), sin_b = std::sin(orca.right_hand_bias);
  for (int l = 1; l <= n_h; ++l) {
    const size_t ls = static_cast<size_t>(l);
    OcpQpStage& st = qp.stages[ls];
    st.q.noalias() = -st.Q.leftCols<3>() * target;
    // ORCA rows on the predicted velocity v_l (problem (4.1)); O(K) per stage.
    const double tau_l = std::max(orca.tau - l * dt, orca.tau_min);
    for (int r = 0; r < orca.max_neighbors; ++r) {
      if (r >= static_cast<int>(a.neighbors.size())) {
        st.C.row(r).setZero();
        st.d_lo[r] = -kInf;
        continue;
      }
      const size_t j = static_cast<size_t>(a.neighbors[static_cast<size_t>(r)]);
      Vec3 pj, vj;
      if (orca.share_plans && sh.plan_ok[j]) {
        const size_t idx = static_cast<size_t>(std::min(l + 1, n_h));
        vj = sh.plan_vel[j][idx];
        pj = sh.plan_pos[j][idx] + (l + 1 > n_h ? Vec3(dt * vj) : Vec3::Zero());
      } else {
        vj = Velocity(measured[j]);
        pj = Position(measured[j]) + (l * dt) * vj;
      }
      const OrcaPlaneResult orca_plane =
          ComputeOrcaPlane(pj - a.own_pos[ls], a.own_vel[ls], vj, shape, tau_l, dt, 0.5);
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
  const TrackingMpc& tracking = sh.tracking;
  const Input& u_max = options_.tracking.limits.input;
  auto broadcast = [&](bool ok) {
    sh.next_ok[is] = ok;
    if (!ok) return;
    for (int k = 0; k <= n_h; ++k) {
      sh.next_pos[is][static_cast<size_t>(k)] = a.plan_x[static_cast<size_t>(k)].head<3>();
      sh.next_vel[is][static_cast<size_t>(k)] = a.plan_x[static_cast<size_t>(k)].segment<3>(kVx);
    }
  };
  std::vector<Vec3>& predicted = result->predicted[is];
  predicted.clear();
  if (good) {
    a.have_warm = true;
    a.plan_x = a.solution.x;
    a.plan_u = a.solution.u;
    a.plan_valid = true;
    a.consecutive_fallbacks = 0;
    result->wrenches[is] =
        tracking.model().u_eq + Input(a.solution.u[0]).cwiseMax(-u_max).cwiseMin(u_max);
    for (int k = 1; k <= n_h; ++k) predicted.push_back(a.plan_x[static_cast<size_t>(k)].head<3>());
    broadcast(true);
  } else {
    a.have_warm = false;
    result->fallback[is] = 1;
    ++a.consecutive_fallbacks;
    if (a.plan_valid && a.consecutive_fallbacks < n_h) {
      // Fly the previous plan shifted by one step: what the neighbours were told to expect.
      for (int k = 0; k < n_h; ++k) {
        a.plan_x[static_cast<size_t>(k)] = a.plan_x[static_cast<size_t>(k) + 1];
        if (k + 1 < n_h) a.plan_u[static_cast<size_t>(k)] = a.plan_u[static_cast<size_t>(k) + 1];
      }
      a.plan_u[static_cast<size_t>(n_h) - 1].setZero();
      result->wrenches[is] =
          tracking.model().u_eq + Input(a.plan_u[0]).cwiseMax(-u_max).cwiseMin(u_max);
      for (int k = 1; k <= n_h; ++k) {
        predicted.push_back(a.plan_x[static_cast<size_t>(k)].head<3>());
      }
      broadcast(true);
    } else {
      a.plan_valid = false;
      result->wrenches[is] = tracking.FallbackWrench(x0);
      broadcast(false);
    }
  }
  if (!result->wrenches[is].allFinite()) {
    a.plan_valid = false;
    a.have_warm = false;
    result->fallback[is] = 1;
    result->wrenches[is] = tracking.model().u_eq;
    sh.next_ok[is] = 0;
  }
  result->solve_times_s[is] = SecondsSince(start);
}

// --- the swarm
// -------------------------------------------------------------------------------------

OrcaMpcResult OrcaMpc::Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                            double time) {
  const size_t na = static_cast<size_t>(num_agents_);
  Shared& sh = *shared_;
  OrcaMpcResult result;
  result.wrenches.assign(na, sh.tracking.model().u_eq);
  result.fallback.assign(na, 0);
  result.predicted.assign(na, {});
  result.solve_times_s.assign(na, 0.0);
  result.neighbors.assign(na, 0);
  bool finite = measured.size() == na && goals.size() == na;
  for (size_t i = 0; finite && i < na; ++i) {
    finite = measured[i].allFinite() && goals[i].allFinite();
  }
  if (!finite) {  // not a state a drone can act on: hold hover thrust, count every drone
    result.fallback.assign(na, 1);
    result.failures = num_agents_;
    return result;
  }
  std::vector<Vec3> positions(na);
  for (size_t i = 0; i < na; ++i) positions[i] = Position(measured[i]);
  sh.index.Build(positions);
  sh.pool.ForEach(num_agents_, [&](int i) {
    try {
      StepAgent(i, measured, goals, time, &result);
    } catch (...) {  // only allocation failure can get here: brake this drone
      const size_t is = static_cast<size_t>(i);
      agents_[is]->plan_valid = false;
      agents_[is]->have_warm = false;
      sh.next_ok[is] = 0;
      result.fallback[is] = 1;
      result.wrenches[is] = sh.tracking.FallbackWrench(measured[is]);
      result.predicted[is].clear();
    }
  });
  std::swap(sh.plan_pos, sh.next_pos);
  std::swap(sh.plan_vel, sh.next_vel);
  std::swap(sh.plan_ok, sh.next_ok);
  for (size_t i = 0; i < na; ++i) result.failures += result.fallback[i];
  return result;
}

// --- swarm controller
// ------------------------------------------------------------------------------

namespace {

class OrcaMpcSwarmController final : public SwarmController {
 public:
  OrcaMpcSwarmController(const Scenario& scenario, const OrcaMpcOptions& options)
      : mpc_(scenario.vehicle, scenario.world, static_cast<int>(scenario.agents.size()), options) {}
  std::string name() const override { return "orca-mpc"; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const Clock::time_point start = Clock::now();
    const size_t n = static_cast<size_t>(mpc_.num_agents());
    commands->resize(n);
    measured_.resize(n);
    goals_.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const bool have = i < observation.agents.size();
      measured_[i] = have ? observation.agents[i].state : State::Constant(kInf);
      goals_[i] = have ? observation.agents[i].goal : Vec3::Zero();
    }
    OrcaMpcResult r = mpc_.Step(measured_, goals_, observation.time);
    internal::MoveToCommands(&r, commands, stats);
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  OrcaMpc mpc_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
};

}  // namespace

std::unique_ptr<SwarmController> MakeOrcaMpcController(const Scenario& scenario) {
  const OrcaMpcOptions options = OrcaMpcOptions::FromScenario(scenario);
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("controller 'orca-mpc': " + error);
  }
  return std::make_unique<OrcaMpcSwarmController>(scenario, options);
}

}  // namespace swarmpc
