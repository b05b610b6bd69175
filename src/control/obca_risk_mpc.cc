#include "swarmpc/control/obca_risk_mpc.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>

#include "orca_common.h"
#include "plan_link.h"
#include "swarm_commands.h"
#include "swarmpc/common/log.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/path_follower.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/risk/prediction_errors.h"
#include "swarmpc/geometry/world.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;

}  // namespace

// --- options ------------------------------------------------------------------------------------

bool ObcaRiskMpcOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return false;
  };
  if (!tracking.IsValid(error)) return false;
  if (!(sensing_radius > 0)) return fail("sensing_radius must be > 0");
  if (max_neighbors < 1) return fail("max_neighbors must be >= 1");
  if (!(obstacle_margin >= 0) || !(agent_margin >= 0)) return fail("margins must be >= 0");
  if (prism.sides < 3 || !(prism.radius > 0) || !(prism.half_height > 0)) {
    return fail("downwash prism needs >= 3 sides and positive sizes");
  }
  if (!(collision_l2 >= 0) || !(collision_l1 >= 0)) return fail("collision penalties must be >= 0");
  if (!(chance_epsilon > 0) || !std::isfinite(chance_epsilon)) {
    return fail("chance_epsilon must be finite and > 0");
  }
  if (!(planner_resolution > 0)) return fail("planner_resolution must be > 0");
  if (!(risk.alpha > 0 && risk.alpha < 1)) return fail("risk alpha must be in (0, 1)");
  if (!(risk.theta >= 0) || !std::isfinite(risk.theta) || !(risk.max_margin >= 0)) {
    return fail("risk theta and max_margin must be finite and >= 0");
  }
  if (risk.samples < 1) return fail("risk samples must be >= 1");
  std::string ipopt_error;
  if (!ipopt.IsValid(&ipopt_error)) return fail("ipopt: " + ipopt_error);
  return true;
}

std::shared_ptr<const PathPlanner> ObcaRiskMpcOptions::MakePathPlanner(
    const WorldSpec& world) const {
  if (world.obstacles.empty()) return nullptr;
  PathPlannerOptions po;
  po.resolution = planner_resolution;
  po.clearance = ObstacleDistance() + 0.05;  // a little more than d_min
  return std::make_shared<PathPlanner>(world.bounds_min, world.bounds_max, world.ObstacleShapes(),
                                       po);
}

// --- per-drone and shared state ---------------------------------------------------------------

struct ObcaRiskMpc::Shared {
  Shared(const VehicleParams& vehicle, const ObcaRiskMpcOptions& options)
      : tracking(vehicle, options.tracking) {}
  TrackingMpc tracking;  // the model, the base QP (cost, limits) and the LQR brake
  NeighborIndex index;
  std::vector<Polytope> obstacles;
  std::vector<std::shared_ptr<const Polytope>> obstacle_shapes;  // for the keep-outs
  std::vector<MovingObstacleSpec> moving;                        // shapes only
  std::vector<std::shared_ptr<const Polytope>> moving_shapes;    // bodies about their centre
  std::shared_ptr<const Polytope> prism;                         // at the origin
  std::shared_ptr<const PathPlanner> planner;
  // Broadcast plans x_0..x_N (kept for the link delay); drone i stages only its own.
  internal::PlanRing plans;
};

namespace {

/// Keep-out identities, for deciding whether last step's primal-dual solution fits: a
/// neighbour j is j, moving obstacle m is n + m, static obstacle s is −1 − s.
int StaticId(int s) { return -1 - s; }

}  // namespace

struct ObcaRiskMpc::Agent {
  Agent(std::shared_ptr<const PathPlanner> planner, double sight_clearance)
      : follower(std::move(planner), sight_clearance) {}
  RiskObcaProblem problem;
  RiskObcaIpoptSolver solver;
  RiskObcaSolution solution;
  std::vector<int> ids, last_ids;  // keep-out identities of this and the last solved NLP
  bool have_warm = false;          // the solver holds last step's solution of `last_ids`
  internal::PlanMemory plan;       // the last accepted plan
  PathFollower follower;
  internal::StallYield stall_yield;
  // Scratch, reused every step.
  std::vector<int> neighbors;
  std::vector<std::tuple<double, int, int>> threat_scratch;
  std::vector<std::pair<double, int>> near_obstacles, near_moving;
  std::vector<Vec3> pos;         // predictions x_0..x_N of the thing being added
  internal::PlanInbox received;  // plans from neighbours (share_plans)
  internal::ErrorRecords tracked;
};

ObcaRiskMpc::ObcaRiskMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
                         const ObcaRiskMpcOptions& options)
    : num_agents_(num_agents), options_(options) {
  std::string error;
  if (num_agents < 1) throw std::invalid_argument("obca-risk: needs at least one agent");
  if (!options.IsValid(&error)) throw std::invalid_argument("obca-risk: " + error);
  shared_ = std::make_unique<Shared>(vehicle, options_);
  Shared& sh = *shared_;
  sh.obstacles = world.ObstacleShapes();
  for (const Polytope& p : sh.obstacles) {
    sh.obstacle_shapes.push_back(std::make_shared<const Polytope>(p));
  }
  sh.moving = world.moving_obstacles;
  for (const MovingObstacleSpec& m : sh.moving) {
    // A sphere of radius r as its bounding cube (side 2r): conservative, never less safe.
    sh.moving_shapes.push_back(std::make_shared<const Polytope>(
        m.shape == MovingObstacleSpec::Shape::kSphere
            ? Polytope::Box(Vec3::Zero(), Vec3::Constant(2.0 * m.radius))
            : m.body));
  }
  sh.prism = std::make_shared<const Polytope>(options_.prism.At(Vec3::Zero()));
  sh.planner = options_.MakePathPlanner(world);
  const int n_h = options_.tracking.horizon;
  sh.plans.Reset(num_agents, n_h);  // grows to the link delay + 1 on the first step that knows it
  const double sight = options_.tracking.body_radius + 0.5 * options_.obstacle_margin;
  for (int i = 0; i < num_agents; ++i) {
    auto agent = std::make_unique<Agent>(sh.planner, sight);
    agent->problem.qp = sh.tracking.qp();
    agent->problem.risk = options_.risk;
    agent->problem.chance_epsilon = options_.chance_epsilon;
    agent->plan.Reset(n_h);
    agent->pos.resize(static_cast<size_t>(n_h) + 1);
    agents_.push_back(std::move(agent));
  }
}

ObcaRiskMpc::~ObcaRiskMpc() = default;

const RiskObcaProblem& ObcaRiskMpc::last_problem(int agent) const {
  return agents_[static_cast<size_t>(agent)]->problem;
}

// --- one drone -----------------------------------------------------------------------------------

void ObcaRiskMpc::StepAgent(int i, long tick, const std::vector<State>& measured,
                            const std::vector<Vec3>& goals, double time,
                            const Perception* perception, const PlanSource& plans,
                            ObcaRiskMpcResult* result) {
  const Clock::time_point start = Clock::now();
  const size_t is = static_cast<size_t>(i);
  Agent& a = *agents_[is];
  Shared& sh = *shared_;
  const RiskSpec& risk = options_.risk;
  const bool risky = risk.type != RiskType::kDeterministic;
  const int n_h = options_.tracking.horizon;
  const size_t nh = static_cast<size_t>(n_h);
  const double dt = options_.tracking.dt;
  const State& x0 = measured[is];
  const Vec3 p0 = Position(x0), v0 = Velocity(x0);
  auto seen_agent = [&](int j) -> PerceivedMotion {
    if (perception != nullptr) return perception->Agent(i, j);
    return {Position(measured[static_cast<size_t>(j)]), Velocity(measured[static_cast<size_t>(j)])};
  };
  auto seen_state = [&](int j) {
    const PerceivedMotion s = seen_agent(j);
    State x = State::Zero();
    x.segment<3>(kX) = s.position;
    x.segment<3>(kVx) = s.velocity;
    return x;
  };
  RiskObcaProblem& problem = a.problem;
  std::vector<RiskKeepOut>& keep_outs = problem.keep_outs;
  size_t count = 0;  // keep-outs filled so far (entries beyond are reused storage)
  a.ids.clear();
  // The next keep-out: reuses the entry's storage. `errors` (may be null) gives its samples.
  auto add = [&](int id, const std::shared_ptr<const Polytope>& shape, double d_min,
                 const PredictionErrorTracker* errors) -> RiskKeepOut& {
    if (keep_outs.size() <= count) keep_outs.emplace_back();
    RiskKeepOut& k = keep_outs[count++];
    k.shape = shape;
    k.d_min = d_min;
    k.slack_l2 = options_.collision_l2;
    k.slack_l1 = options_.collision_l1;
    k.centers.resize(nh);
    if (errors == nullptr) {
      k.samples.clear();
    } else {
      k.samples.resize(nh);
      for (int l = 1; l <= n_h; ++l) {
        const std::span<const Vec3> w = errors->Samples(l);
        k.samples[static_cast<size_t>(l - 1)].assign(w.begin(), w.end());
      }
    }
    a.ids.push_back(id);
    return k;
  };

  // (1) Neighbours: the 3K nearest within the sensing radius (k-d tree), of which the K that
  // come closest within the horizon. O(log n + K log K).
  const int k_max = options_.max_neighbors;
  sh.index.Nearest(p0, 3 * k_max, options_.sensing_radius, i, &a.neighbors);
  internal::MostThreateningFirst(p0, v0, n_h * dt, k_max, seen_state, &a.neighbors,
                                 &a.threat_scratch);
  // Ascending ids keep the keep-out order (and so the warm start) stable while the set is.
  std::sort(a.neighbors.begin(), a.neighbors.end());
  result->neighbors[is] = static_cast<int>(a.neighbors.size());

  // Each neighbour's predictions x_0..x_N: its last plan message that arrived (sent at tick s,
  // `tick − s` steps old: its state l + age is the prediction for step l), else constant
  // velocity from what this drone perceives (as orca_mpc.cc). O(K N).
  const long newest_sent = tick - 1 - (perception != nullptr ? perception->delay_ticks() : 0);
  std::vector<Vec3>& pos = a.pos;
  for (const int j : a.neighbors) {
    const PerceivedMotion s = seen_agent(j);
    // Plans are held for 3K neighbours at most (bounded memory per drone).
    const internal::ReceivedPlan* plan =
        options_.share_plans
            ? a.received.Update(i, j, tick, newest_sent, n_h, 3 * k_max, plans, perception)
            : nullptr;
    internal::PredictNeighbor(s, plan, tick, n_h, dt, &pos, nullptr);
    PredictionErrorTracker* errors = nullptr;
    if (risky) {
      errors = a.tracked.For(j, tick, n_h, risk.samples);
      errors->Update(tick, s.position, std::span<const Vec3>(pos).subspan(1));
    }
    RiskKeepOut& k = add(j, sh.prism, options_.agent_margin, errors);
    for (size_t l = 0; l < nh; ++l) k.centers[l] = pos[l + 1];
  }

  // (2) Moving obstacles this drone senses, by index, at constant-velocity predictions from
  // what it perceives. O(M N).
  const double d_obstacle = options_.ObstacleDistance();
  if (perception != nullptr &&
      perception->num_moving_obstacles() == static_cast<int>(sh.moving.size())) {
    for (int m = 0; m < static_cast<int>(sh.moving.size()); ++m) {
      const PerceivedMotion s = perception->MovingObstacle(i, m);
      const double dist =
          SignedDistance(sh.moving[static_cast<size_t>(m)], s.position, p0);
      if (!(dist < options_.sensing_radius) && std::isfinite(dist)) continue;
      for (int l = 0; l <= n_h; ++l)
        pos[static_cast<size_t>(l)] = s.position + (l * dt) * s.velocity;
      PredictionErrorTracker* errors = nullptr;
      if (risky) {
        errors = a.tracked.For(num_agents_ + m, tick, n_h, risk.samples);
        errors->Update(tick, s.position, std::span<const Vec3>(pos).subspan(1));
      }
      RiskKeepOut& k =
          add(num_agents_ + m, sh.moving_shapes[static_cast<size_t>(m)], d_obstacle, errors);
      for (size_t l = 0; l < nh; ++l) k.centers[l] = pos[l + 1];
    }
  }

  // (3) Static obstacles within reach of the horizon, by index: deterministic rows.
  const double reach = options_.tracking.limits.velocity.norm() * n_h * dt + d_obstacle + 1.0;
  internal::NearObstacles(sh.obstacles, p0, reach, static_cast<int>(sh.obstacles.size()),
                          &a.near_obstacles);
  std::sort(a.near_obstacles.begin(), a.near_obstacles.end(),
            [](const auto& x, const auto& y) { return x.second < y.second; });
  for (const auto& [dist, s] : a.near_obstacles) {
    RiskKeepOut& k =
        add(StaticId(s), sh.obstacle_shapes[static_cast<size_t>(s)], d_obstacle, nullptr);
    std::fill(k.centers.begin(), k.centers.end(), Vec3::Zero());
  }
  keep_outs.resize(count);
  result->keep_outs[is] = static_cast<int>(count);
  // A neighbour or moving obstacle perceived as non-finite: no NLP can be built around it, so
  // the drone takes the fallback (its last plan avoided that thing).
  bool perceived = true;
  for (const RiskKeepOut& k : keep_outs) {
    for (const Vec3& c : k.centers) perceived = perceived && c.allFinite();
  }

  // Cost (2.9): track hover at the target; q_l = −Q_l x_ref with only positions non-zero.
  const Vec3 target = a.stall_yield.Adjust(i, p0, goals[is], a.follower.Target(p0, goals[is], time),
                                           time, a.neighbors, seen_state);
  OcpQp& qp = problem.qp;
  qp.x0 = x0;
  for (int l = 1; l <= n_h; ++l) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(l)];
    st.q.noalias() = -st.Q.leftCols<3>() * target;
  }

  // Solve from the previous plan shifted by one step, λ from the exact duals at its positions.
  // With `ipopt.warm_start`, the stored primal-dual solution (shifted one stage) is used
  // instead when the keep-outs are the same things as last step (the solver also checks the
  // sizes).
  RiskObcaSolution& sol = a.solution;
  auto set_guess = [&] {
    sol.groups.clear();
    sol.x.assign(nh + 1, x0);
    sol.u.assign(nh, Eigen::VectorXd::Zero(kNu));
    if (!a.plan.valid) return;
    for (size_t k = 1; k <= nh; ++k) sol.x[k] = a.plan.x[std::min(k + 1, nh)];
    for (size_t k = 0; k < nh; ++k) sol.u[k] = a.plan.u[std::min(k + 1, nh - 1)];
  };
  if (a.have_warm && a.ids == a.last_ids) {
    a.solver.ShiftWarmStart();
  } else {
    a.solver.ResetWarmStart();
  }
  set_guess();
  RiskObcaIpoptOptions io = options_.ipopt;
  RiskObcaSummary summary;
  if (perceived) {
    summary = a.solver.Solve(problem, io, &sol);
  } else {
    summary.status = NlpStatus::kNumericalError;
    summary.message = "a neighbour or moving obstacle is perceived as non-finite";
  }
  if (perceived && !summary.ok() && summary.warm_started &&
      summary.status != NlpStatus::kTimeBudgetExceeded) {
    // A stale warm start can stall an interior point: retry once cold, within the budget.
    double left = io.time_budget_s;
    if (io.time_budget_s > 0) left -= summary.solve_time_s;
    if (io.time_budget_s <= 0 || left > 0) {
      io.time_budget_s = left;
      a.solver.ResetWarmStart();
      set_guess();
      summary = a.solver.Solve(problem, io, &sol);
    }
  }
  const bool good =
      summary.ok() && sol.u.size() == nh && sol.x.size() == nh + 1 && sol.u[0].allFinite();
  a.have_warm = good;
  a.last_ids = a.ids;
  if (!good && LogEnabled(LogLevel::kDebug)) {
    Log(LogLevel::kDebug, "obca-risk: drone " + std::to_string(i) + ": " + summary.BriefReport());
  }
  result->summaries[is] = std::move(summary);

  // The solution, or the fallback: the shifted last plan, then the brake.
  if (internal::FlyAndStage(i, good, sol.x, sol.u, sh.tracking, options_.tracking.limits.input, x0,
                            &a.plan, &a.have_warm, &sh.plans, &result->wrenches[is],
                            &result->predicted[is])) {
    result->fallback[is] = 1;
  }
  result->solve_times_s[is] = SecondsSince(start);
}

// --- the swarm ---------------------------------------------------------------------------------

ObcaRiskMpcResult ObcaRiskMpc::EmptyResult() const {
  const size_t na = static_cast<size_t>(num_agents_);
  ObcaRiskMpcResult result;
  result.wrenches.assign(na, shared_->tracking.model().u_eq);
  result.fallback.assign(na, 0);
  result.predicted.assign(na, {});
  result.solve_times_s.assign(na, 0.0);
  result.neighbors.assign(na, 0);
  result.keep_outs.assign(na, 0);
  result.summaries.assign(na, {});
  return result;
}

void ObcaRiskMpc::Brake(int i, const State& measured, ObcaRiskMpcResult* result) {
  const size_t is = static_cast<size_t>(i);
  Agent& a = *agents_[is];
  result->fallback[is] = 1;
  internal::BrakeAfterThrow(i, shared_->tracking, measured, &a.plan, &a.have_warm, &shared_->plans,
                            &result->wrenches[is], &result->predicted[is]);
}

ObcaRiskMpcResult ObcaRiskMpc::Step(const std::vector<State>& measured,
                                    const std::vector<Vec3>& goals, double time,
                                    const Perception* perception) {
  const size_t na = static_cast<size_t>(num_agents_);
  Shared& sh = *shared_;
  ObcaRiskMpcResult result = EmptyResult();
  if (perception != nullptr && perception->num_agents() != num_agents_) perception = nullptr;
  if (!internal::AllFinite(measured, goals, na)) {
    // not a state a drone can act on: hold hover thrust, count every drone
    result.fallback.assign(na, 1);
    result.failures = num_agents_;
    ++tick_;
    return result;
  }
  sh.plans.SetDelay(perception != nullptr ? perception->delay_ticks() : 0);
  std::vector<Vec3> positions(na);
  for (size_t i = 0; i < na; ++i) positions[i] = Position(measured[i]);
  sh.index.Build(positions);
  // One drone after another: IPOPT solves are serialised process-wide anyway.
  for (int i = 0; i < num_agents_; ++i) {
    try {
      StepAgent(i, tick_, measured, goals, time, perception, sh.plans, &result);
    } catch (...) {  // only allocation failure can get here: brake this drone
      Brake(i, measured[static_cast<size_t>(i)], &result);
    }
  }
  sh.plans.Commit(tick_);
  for (size_t i = 0; i < na; ++i) result.failures += result.fallback[i];
  ++tick_;
  return result;
}

ObcaRiskMpcResult ObcaRiskMpc::StepDrone(int agent, long tick, const std::vector<State>& measured,
                                         const std::vector<Vec3>& goals, double time,
                                         const Perception* perception, const PlanSource& plans,
                                         PlanView* broadcast, bool* broadcast_ok) {
  const size_t na = static_cast<size_t>(num_agents_);
  const size_t is = static_cast<size_t>(agent);
  Shared& sh = *shared_;
  ObcaRiskMpcResult result = EmptyResult();
  *broadcast_ok = false;
  if (agent < 0 || agent >= num_agents_) return result;
  if (perception != nullptr && perception->num_agents() != num_agents_) perception = nullptr;
  if (!internal::AllFinite(measured, goals, na)) {  // as `Step`: hold hover thrust, counted
    result.fallback[is] = 1;
    result.failures = 1;
    tick_ = tick + 1;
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

// --- swarm controller --------------------------------------------------------------------------

std::unique_ptr<SwarmController> MakeObcaRiskMpcController(const ControllerSetup& setup,
                                                           const ObcaRiskMpcOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("controller 'obca-risk': " + error);
  }
  return std::make_unique<internal::PerDroneSwarmController<ObcaRiskMpc, ObcaRiskMpcOptions>>(
      "obca-risk", setup, options);
}

std::unique_ptr<DroneController> MakeObcaRiskMpcDroneController(
    const ControllerSetup& setup, const ObcaRiskMpcOptions& options, int agent) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("controller 'obca-risk': " + error);
  }
  return std::make_unique<internal::PerDroneDroneController<ObcaRiskMpc, ObcaRiskMpcOptions>>(
      "obca-risk", setup, options, agent);
}

}  // namespace swarmpc
