#include "swarmpc/control/decentralized_mpc.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "detour_yield.h"
#include "orca_common.h"
#include "plan_link.h"
#include "swarm_commands.h"
#include "swarmpc/common/thread_pool.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/path_follower.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/geometry/world.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;

/// What drone i perceives of drone j: the broadcast state, plus its sensing noise.
PerceivedMotion Seen(const Perception* perception, const std::vector<State>& measured, int i,
                     int j) {
  if (perception != nullptr) return perception->Agent(i, j);
  return {Position(measured[static_cast<size_t>(j)]), Velocity(measured[static_cast<size_t>(j)])};
}

State AsState(const PerceivedMotion& s) {
  State x = State::Zero();
  x.segment<3>(kX) = s.position;
  x.segment<3>(kVx) = s.velocity;
  return x;
}

}  // namespace

// --- per-drone and shared state ---------------------------------------------------------------

struct DecentralizedMpc::Shared {
  explicit Shared(int threads) : pool(threads) {}
  ThreadPool pool;
  NeighborIndex index;
  std::vector<Vec3> positions;  // the index's input, reused
  std::vector<Polytope> obstacles;
  std::vector<MovingObstacleSpec> moving;  // shapes only: their motion is perceived
  // Broadcast plans x_0..x_N (kept for the link delay); drone i stages only its own.
  internal::PlanRing plans;
};

namespace {

internal::DetourYield::Options DetourOptions(const DroneSensing& sensing) {
  internal::DetourYield::Options o;
  o.planner = sensing.detour_planner;
  o.keep_out_radius = sensing.detour_radius;
  o.z_scale = sensing.detour_z_scale;
  o.sight_clearance = sensing.sight_clearance;
  return o;
}

}  // namespace

struct DecentralizedMpc::Drone {
  explicit Drone(const DroneSensing& sensing)
      : follower(sensing.planner, sensing.sight_clearance, 4.0, sensing.plan_latency_s),
        detour(DetourOptions(sensing)) {}
  std::unique_ptr<DroneProblemData> data;
  internal::PlanMemory plan;  // the last flown plan
  PathFollower follower;
  internal::StallYield stall_yield;
  internal::DetourYield detour;
  std::vector<internal::YieldNeighbor> yield_neighbors;  // scratch
  internal::PlanInbox received;                          // plans from neighbours (share_plans)
  internal::ErrorRecords tracked;  // prediction errors per neighbour / moving obstacle
  // Scratch, reused every step.
  std::vector<int> ids;  // the chosen neighbours
  std::vector<std::tuple<double, int, int>> threat_scratch;
  std::vector<std::pair<double, int>> near_obstacles, near_moving;
  // Predictions x_0..x_N of each chosen neighbour and sensed moving obstacle.
  std::vector<std::vector<Vec3>> nb_pos, nb_vel, mv_pos;
  std::vector<TrackedNeighbor> neighbors;
  std::vector<TrackedMovingObstacle> moving;
};

DecentralizedMpc::DecentralizedMpc(std::shared_ptr<const DroneProblem> problem,
                                   const WorldSpec& world, int num_agents, int threads)
    : num_agents_(num_agents), problem_(std::move(problem)) {
  if (num_agents < 1) throw std::invalid_argument("decentralized MPC: needs at least one agent");
  if (!problem_) throw std::invalid_argument("decentralized MPC: no problem");
  if (threads < 0) throw std::invalid_argument("decentralized MPC: threads must be >= 0");
  const DroneSensing& sensing = problem_->sensing();
  shared_ = std::make_unique<Shared>(problem_->parallel() ? threads : 1);
  Shared& sh = *shared_;
  sh.obstacles = world.ObstacleShapes();
  sh.moving = world.moving_obstacles;
  const int n_h = problem_->tracking_options().horizon;
  sh.plans.Reset(num_agents, n_h);  // grows to the link delay + 1 on the first step that knows it
  const std::vector<Vec3> plan(static_cast<size_t>(n_h) + 1, Vec3::Zero());
  const size_t k_max = static_cast<size_t>(sensing.max_neighbors);
  const size_t moving_max =
      static_cast<size_t>(std::min<int>(sensing.max_moving, static_cast<int>(sh.moving.size())));
  for (int i = 0; i < num_agents; ++i) {
    auto d = std::make_unique<Drone>(sensing);
    d->data = problem_->CreateData();
    d->plan.Reset(n_h);
    d->ids.reserve(3 * k_max + 1);
    d->nb_pos.assign(k_max, plan);
    d->nb_vel = d->nb_pos;
    d->mv_pos.assign(moving_max, plan);
    d->neighbors.reserve(k_max);
    d->yield_neighbors.reserve(3 * k_max + 1);
    d->moving.reserve(moving_max);
    drones_.push_back(std::move(d));
  }
}

DecentralizedMpc::~DecentralizedMpc() = default;

const DroneProblemData& DecentralizedMpc::data(int agent) const {
  return *drones_[static_cast<size_t>(agent)]->data;
}

// --- one drone -----------------------------------------------------------------------------------

struct DecentralizedMpc::Inputs {
  const std::vector<State>& measured;
  const std::vector<Vec3>& goals;
  double time;
  const Perception* perception;
  const PlanSource& plans;
  long tick;

  /// What drone i perceives of drone j.
  PerceivedMotion Seen(int i, int j) const { return swarmpc::Seen(perception, measured, i, j); }
};

void DecentralizedMpc::SenseNeighbors(int i, const Inputs& in) {
  const Perception* perception = in.perception;
  const long tick = in.tick;
  const DroneSensing& sn = problem_->sensing();
  const TrackingMpcOptions& to = problem_->tracking_options();
  Drone& d = *drones_[static_cast<size_t>(i)];
  const State& x0 = in.measured[static_cast<size_t>(i)];
  const Vec3 p0 = Position(x0), v0 = Velocity(x0);
  const int k_max = sn.max_neighbors;
  // The 3K nearest by their broadcast positions within the sensing radius, of which the K that
  // come closest as this drone perceives them. O(log n + K log K).
  shared_->index.Nearest(p0, 3 * k_max, sn.sensing_radius, i, &d.ids);
  internal::MostThreateningFirst(
      p0, v0, sn.approach_time_s, k_max, [&](int j) { return AsState(in.Seen(i, j)); }, &d.ids,
      &d.threat_scratch);
  if (sn.neighbors_by_index) std::sort(d.ids.begin(), d.ids.end());

  // Each neighbour's predictions x_0..x_N: from its last plan message that arrived (sent at
  // tick s, it is `tick − s` steps old), else constant velocity from what this drone perceives.
  // O(K N).
  const long newest_sent = tick - 1 - (perception != nullptr ? perception->delay_ticks() : 0);
  d.neighbors.clear();
  for (size_t r = 0; r < d.ids.size(); ++r) {
    const int j = d.ids[r];
    const PerceivedMotion s = in.Seen(i, j);
    // Plans are held for 3K neighbours at most (bounded memory per drone).
    const internal::ReceivedPlan* plan =
        sn.share_plans ? d.received.Update(i, j, tick, newest_sent, to.horizon, 3 * k_max, in.plans,
                                           perception)
                       : nullptr;
    internal::PredictNeighbor(s, plan, tick, to.horizon, to.dt, &d.nb_pos[r], &d.nb_vel[r]);
    PredictionErrorTracker* errors = nullptr;
    if (sn.error_samples > 0) {
      errors = d.tracked.For(j, tick, to.horizon, sn.error_samples);
      errors->Update(tick, s.position, std::span<const Vec3>(d.nb_pos[r]).subspan(1));
    }
    const double silent = perception != nullptr ? perception->silent_margin(j) : 0.0;
    const long age = plan != nullptr ? tick - plan->sent : -1;
    const bool late = plan != nullptr && plan->sent < newest_sent;
    d.neighbors.push_back({j, d.nb_pos[r], d.nb_vel[r], errors, silent, age, late});
  }
}

void DecentralizedMpc::SenseObstacles(int i, const Inputs& in) {
  const Perception* perception = in.perception;
  const DroneSensing& sn = problem_->sensing();
  const TrackingMpcOptions& to = problem_->tracking_options();
  const Shared& sh = *shared_;
  Drone& d = *drones_[static_cast<size_t>(i)];
  const int n_h = to.horizon;
  const double dt = to.dt;
  const Vec3 p0 = Position(in.measured[static_cast<size_t>(i)]);

  // Static polytopes within reach of the horizon. O(M) distance queries.
  const double reach = to.limits.velocity.norm() * n_h * dt + sn.obstacle_distance + 1.0;
  const int limit = std::min<int>(sn.max_obstacles, static_cast<int>(sh.obstacles.size()));
  internal::NearObstacles(sh.obstacles, p0, reach, limit, &d.near_obstacles);
  if (sn.obstacles_by_index) {
    std::sort(d.near_obstacles.begin(), d.near_obstacles.end(),
              [](const auto& x, const auto& y) { return x.second < y.second; });
  }

  // Moving obstacles this drone senses, predicted by constant velocity from what it perceives.
  // O(M_moving N).
  d.near_moving.clear();
  d.moving.clear();
  const int rows = std::min<int>(sn.max_moving, static_cast<int>(sh.moving.size()));
  if (rows <= 0 || perception == nullptr ||
      perception->num_moving_obstacles() != static_cast<int>(sh.moving.size())) {
    return;
  }
  for (int m = 0; m < static_cast<int>(sh.moving.size()); ++m) {
    const PerceivedMotion s = perception->MovingObstacle(i, m);
    const double dist = SignedDistance(sh.moving[static_cast<size_t>(m)], s.position, p0);
    const bool sensed = dist < sn.sensing_radius || (sn.moving_by_index && !std::isfinite(dist));
    if (sensed) d.near_moving.emplace_back(dist, m);
  }
  if (!sn.moving_by_index) std::sort(d.near_moving.begin(), d.near_moving.end());
  if (static_cast<int>(d.near_moving.size()) > rows) {
    d.near_moving.resize(static_cast<size_t>(rows));
  }
  for (size_t k = 0; k < d.near_moving.size(); ++k) {
    const int m = d.near_moving[k].second;
    const PerceivedMotion s = perception->MovingObstacle(i, m);
    std::vector<Vec3>& pos = d.mv_pos[k];
    for (int l = 0; l <= n_h; ++l) pos[static_cast<size_t>(l)] = s.position + (l * dt) * s.velocity;
    PredictionErrorTracker* errors = nullptr;
    if (sn.error_samples > 0) {
      errors = d.tracked.For(num_agents_ + m, in.tick, n_h, sn.error_samples);
      errors->Update(in.tick, s.position, std::span<const Vec3>(pos).subspan(1));
    }
    d.moving.push_back({m, pos, errors});
  }
}

void DecentralizedMpc::Fly(int i, const DroneSolution& solution, const State& x0,
                           DecentralizedMpcResult* result) {
  const size_t is = static_cast<size_t>(i);
  Drone& d = *drones_[is];
  const TrackingMpc& tracking = problem_->tracking();
  Input& wrench = result->wrenches[is];
  const bool flown =
      d.plan.Fly(solution.ok, solution.x, solution.u, tracking,
                 problem_->tracking_options().limits.input, x0, &wrench, &result->predicted[is]);
  shared_->plans.Stage(i, flown, d.plan.x);
  if (!solution.ok) result->fallback[is] = 1;
  if (wrench.allFinite()) return;
  // Never expected: hover thrust, the plan and warm start dropped, nothing broadcast.
  d.plan.valid = false;
  d.data->have_warm = false;
  wrench = tracking.model().u_eq;
  shared_->plans.Withdraw(i);
  result->fallback[is] = 1;
}

void DecentralizedMpc::Brake(int i, const State& x0, DecentralizedMpcResult* result) {
  const size_t is = static_cast<size_t>(i);
  Drone& d = *drones_[is];
  const TrackingMpc& tracking = problem_->tracking();
  d.plan.valid = false;
  d.data->have_warm = false;
  shared_->plans.Withdraw(i);
  result->fallback[is] = 1;
  result->wrenches[is] = tracking.FallbackWrench(x0);
  if (!result->wrenches[is].allFinite()) result->wrenches[is] = tracking.model().u_eq;
  result->predicted[is].clear();
}

void DecentralizedMpc::StepOne(int i, const Inputs& in, DecentralizedMpcResult* result) {
  const size_t is = static_cast<size_t>(i);
  const State& x0 = in.measured[is];
  try {
    const Clock::time_point start = Clock::now();
    Drone& d = *drones_[is];
    SenseNeighbors(i, in);
    result->neighbors[is] = static_cast<int>(d.ids.size());
    SenseObstacles(i, in);
    DroneSituation s;
    s.self = i;
    s.num_agents = num_agents_;
    s.tick = in.tick;
    s.time = in.time;
    s.x0 = x0;
    const Vec3 p0 = Position(x0);
    const Vec3& goal = in.goals[is];
    const Vec3 target = d.follower.Target(p0, goal, in.time);
    if (problem_->sensing().detour) {
      d.yield_neighbors.clear();
      for (int j : d.ids) {
        const PerceivedMotion m = in.Seen(i, j);
        d.yield_neighbors.push_back({j, m.position, m.velocity, in.goals[static_cast<size_t>(j)]});
      }
      s.target = d.detour.Adjust(i, p0, goal, target, in.time, d.yield_neighbors);
    } else {
      s.target = d.stall_yield.Adjust(i, p0, goal, target, in.time, d.ids,
                                      [&](int j) { return AsState(in.Seen(i, j)); });
    }
    s.neighbors = d.neighbors;
    s.moving = d.moving;
    s.obstacles = d.near_obstacles;
    s.have_plan = d.plan.valid;
    s.plan_x = d.plan.x;
    s.plan_u = d.plan.u;
    Fly(i, problem_->Solve(s, d.data.get()), x0, result);
    result->solve_times_s[is] = SecondsSince(start);
  } catch (...) {  // allocation failure or an InternalError (a bug): brake this drone, counted
    Brake(i, x0, result);
  }
}

// --- the swarm ---------------------------------------------------------------------------------

void DecentralizedMpc::Reset(DecentralizedMpcResult* result) const {
  const size_t na = static_cast<size_t>(num_agents_);
  result->wrenches.assign(na, problem_->tracking().model().u_eq);
  result->fallback.assign(na, 0);
  result->predicted.resize(na);
  for (std::vector<Vec3>& p : result->predicted) p.clear();
  result->solve_times_s.assign(na, 0.0);
  result->neighbors.assign(na, 0);
  result->failures = 0;
}

bool DecentralizedMpc::Prepare(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                               const Perception** perception) {
  const size_t na = static_cast<size_t>(num_agents_);
  if (*perception != nullptr && (*perception)->num_agents() != num_agents_) *perception = nullptr;
  if (!internal::AllFinite(measured, goals, na)) return false;
  Shared& sh = *shared_;
  sh.positions.resize(na);
  for (size_t i = 0; i < na; ++i) sh.positions[i] = Position(measured[i]);
  sh.index.Build(sh.positions);
  return true;
}

void DecentralizedMpc::Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                            double time, const Perception* perception,
                            DecentralizedMpcResult* result) {
  Shared& sh = *shared_;
  Reset(result);
  if (!Prepare(measured, goals, &perception)) {
    // Not a state a drone can act on: hold hover thrust, count every drone.
    result->fallback.assign(static_cast<size_t>(num_agents_), 1);
    result->failures = num_agents_;
    ++tick_;
    return;
  }
  // Plan messages stay in flight for the link delay: keep that many ticks of broadcasts.
  sh.plans.SetDelay(perception != nullptr ? perception->delay_ticks() : 0);
  const Inputs in{measured, goals, time, perception, sh.plans, tick_};
  // Two pointers: the task fits std::function's inline storage (no allocation).
  const struct {
    const Inputs& in;
    DecentralizedMpcResult* result;
  } task{in, result};
  sh.pool.ForEach(num_agents_, [this, &task](int i) { StepOne(i, task.in, task.result); });
  sh.plans.Commit(tick_);
  for (const char f : result->fallback) result->failures += f;
  ++tick_;
}

DecentralizedMpcResult DecentralizedMpc::Step(const std::vector<State>& measured,
                                              const std::vector<Vec3>& goals, double time,
                                              const Perception* perception) {
  DecentralizedMpcResult result;
  Step(measured, goals, time, perception, &result);
  return result;
}

DecentralizedMpcResult DecentralizedMpc::StepDrone(int agent, long tick,
                                                   const std::vector<State>& measured,
                                                   const std::vector<Vec3>& goals, double time,
                                                   const Perception* perception,
                                                   const PlanSource& plans, PlanView* broadcast,
                                                   bool* broadcast_ok) {
  const size_t is = static_cast<size_t>(agent);
  DecentralizedMpcResult result;
  Reset(&result);
  *broadcast_ok = false;
  if (agent < 0 || agent >= num_agents_) return result;
  tick_ = tick + 1;
  if (!Prepare(measured, goals, &perception)) {  // as `Step`: hold hover thrust, counted
    result.fallback[is] = 1;
    result.failures = 1;
    return result;
  }
  StepOne(agent, Inputs{measured, goals, time, perception, plans, tick}, &result);
  *broadcast_ok = shared_->plans.Staged(agent, broadcast);
  result.failures = result.fallback[is];
  return result;
}

// --- as controllers ------------------------------------------------------------------------------

namespace {

/// A decentralised MPC as a `SwarmController`.
class DecentralizedSwarmController final : public SwarmController {
 public:
  DecentralizedSwarmController(std::string name, std::unique_ptr<DecentralizedMpc> mpc)
      : name_(std::move(name)), mpc_(std::move(mpc)) {}
  std::string name() const override { return name_; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const Clock::time_point start = Clock::now();
    const size_t n = static_cast<size_t>(mpc_->num_agents());
    commands->resize(n);
    internal::MeasuredAndGoals(observation, n, &measured_, &goals_);
    mpc_->Step(measured_, goals_, observation.time, &observation.perception, &result_);
    internal::MoveToCommands(&result_, commands, stats);
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  std::string name_;
  std::unique_ptr<DecentralizedMpc> mpc_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
  DecentralizedMpcResult result_;
};

/// Drone `agent` of a decentralised MPC as a `DroneController` for the distributed mode.
class DecentralizedDroneController final : public DroneController {
 public:
  DecentralizedDroneController(std::string name, std::unique_ptr<DecentralizedMpc> mpc, int agent)
      : name_(std::move(name)), agent_(agent), mpc_(std::move(mpc)) {}
  std::string name() const override { return name_; }

  void Compute(long tick, const SwarmObservation& observation, const PlanSource& plans,
               AgentCommand* command, ControlStepStats* stats, std::vector<Vec3>* plan_pos,
               std::vector<Vec3>* plan_vel) override {
    const Clock::time_point start = Clock::now();
    const size_t is = static_cast<size_t>(agent_);
    internal::MeasuredAndGoals(observation, static_cast<size_t>(mpc_->num_agents()), &measured_,
                               &goals_);
    PlanView plan;
    bool plan_ok = false;
    DecentralizedMpcResult r = mpc_->StepDrone(agent_, tick, measured_, goals_, observation.time,
                                               &observation.perception, plans, &plan, &plan_ok);
    command->wrench = r.wrenches[is];
    command->fallback = r.fallback[is] != 0;
    command->predicted_positions = std::move(r.predicted[is]);
    stats->solve_times_s.assign(1, r.solve_times_s[is]);
    stats->solver_failures = r.failures;
    plan_pos->clear();
    plan_vel->clear();
    if (plan_ok) {
      plan_pos->assign(plan.pos.begin(), plan.pos.end());
      plan_vel->assign(plan.vel.begin(), plan.vel.end());
    }
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  std::string name_;
  int agent_;
  std::unique_ptr<DecentralizedMpc> mpc_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
};

}  // namespace

std::unique_ptr<SwarmController> MakeDecentralizedSwarmController(
    std::string name, std::unique_ptr<DecentralizedMpc> mpc) {
  return std::make_unique<DecentralizedSwarmController>(std::move(name), std::move(mpc));
}

std::unique_ptr<DroneController> MakeDecentralizedDroneController(
    std::string name, std::unique_ptr<DecentralizedMpc> mpc, int agent) {
  return std::make_unique<DecentralizedDroneController>(std::move(name), std::move(mpc), agent);
}

}  // namespace swarmpc
