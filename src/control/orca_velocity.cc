#include "swarmpc/control/orca_velocity.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "orca_common.h"
#include "swarm_commands.h"
#include "swarmpc/common/check.h"
#include "swarmpc/common/log.h"
#include "swarmpc/common/thread_pool.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/path_follower.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/orca/orca.h"
#include "swarmpc/planning/path_planner.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;

/// The per-drone arithmetic of `orca`, shared by the swarm controller (every drone, in
/// parallel) and the distributed mode's one drone per process.
class OrcaVelocityCore {
 public:
  OrcaVelocityCore(const ControllerSetup& setup, const OrcaMpcOptions& options)
      : options_(options), tracking_(setup.vehicle, options.tracking) {
    obstacles_ = setup.world.ObstacleShapes();
    const std::shared_ptr<const PathPlanner> planner = options.MakePathPlanner(setup.world);
    const size_t n = static_cast<size_t>(setup.num_agents);
    agents_.reserve(n);
    for (size_t i = 0; i < n; ++i) agents_.emplace_back(planner, options.SightClearance());
    max_speed_ = options.tracking.limits.velocity.minCoeff();
  }
  size_t num_agents() const { return agents_.size(); }

  /// Indexes the drones' positions for the neighbour queries. False when a state is missing or
  /// non-finite: no drone can act on that, each then holds hover thrust (`Hold`). O(n log n).
  bool Prepare(const SwarmObservation& observation) {
    const size_t n = agents_.size();
    bool finite = observation.agents.size() == n;
    for (size_t i = 0; finite && i < n; ++i) finite = observation.agents[i].state.allFinite();
    if (!finite) return false;
    positions_.resize(n);
    for (size_t i = 0; i < n; ++i) positions_[i] = Position(observation.agents[i].state);
    index_.Build(positions_);
    return true;
  }

  /// Hover thrust, counted as a fallback.
  AgentCommand Hold() const {
    AgentCommand c;
    c.wrench = tracking_.model().u_eq;
    c.fallback = true;
    return c;
  }

  /// Drone i's command after a successful `Prepare`. Reads only drone i's own scratch, so
  /// different drones may step in parallel. Never throws.
  AgentCommand Step(int i, const SwarmObservation& observation) {
    try {
      return StepAgent(i, observation);
    } catch (const std::exception& e) {  // allocation failure or a bug: brake this drone
      Log(LogLevel::kError, std::string("orca: drone step failed, braking: ") + e.what());
      AgentCommand c;
      c.wrench = tracking_.FallbackWrench(observation.agents[static_cast<size_t>(i)].state);
      if (!c.wrench.allFinite()) c.wrench = tracking_.model().u_eq;
      c.fallback = true;
      return c;
    }
  }

 private:
  struct Agent {
    Agent(std::shared_ptr<const PathPlanner> planner, double clearance)
        : follower(std::move(planner), clearance) {}
    PathFollower follower;
    internal::StallYield stall_yield;
    std::vector<int> neighbors;
    std::vector<std::tuple<double, int, int>> threat_scratch;
    std::vector<std::pair<double, int>> near;
    std::vector<OrcaPlane> planes;
  };

  AgentCommand StepAgent(int i, const SwarmObservation& observation) {
    const size_t is = static_cast<size_t>(i);
    Agent& a = agents_[is];
    const OrcaSpec& orca = options_.orca;
    const State& x = observation.agents[is].state;
    const Vec3 p = Position(x), v = Velocity(x);
    const auto state_of = [&](int j) -> const State& {
      return observation.agents[static_cast<size_t>(j)].state;
    };
    index_.Nearest(p, 3 * orca.max_neighbors, orca.sensing_radius, i, &a.neighbors);
    internal::MostThreateningFirst(p, v, orca.tau, orca.max_neighbors, state_of, &a.neighbors,
                                   &a.threat_scratch);
    const Vec3& goal = observation.agents[is].goal;
    const Vec3 target =
        a.stall_yield.Adjust(i, p, goal, a.follower.Target(p, goal, observation.time),
                             observation.time, a.neighbors, state_of);
    const Vec3 to_target = target - p;
    const double dist = to_target.norm();
    const Vec3 preferred =
        dist > 1e-9 ? Vec3(to_target * (std::min(max_speed_, dist / kOrcaArrivalTime) / dist))
                    : Vec3::Zero();

    a.planes.clear();
    const OrcaPairShape shape = options_.PairShape();
    const double c = std::cos(orca.right_hand_bias), s = std::sin(orca.right_hand_bias);
    for (int j : a.neighbors) {
      const State& xj = observation.agents[static_cast<size_t>(j)].state;
      OrcaPlane plane = ComputeOrcaPlane(Position(xj) - p, v, Velocity(xj), shape, orca.tau,
                                         options_.tracking.dt, 0.5)
                            .plane;
      plane.normal = internal::TurnAboutVertical(plane.normal, c, s);
      a.planes.push_back(plane);
    }
    const double d_min = options_.ObstacleDistance();
    internal::NearObstacles(obstacles_, p, max_speed_ * orca.tau + d_min + 1.0, orca.max_obstacles,
                            &a.near);
    for (const auto& [d, m] : a.near) {
      OrcaPlane plane;
      double offset;
      internal::SeparatingPlane(obstacles_[static_cast<size_t>(m)], p, &plane.normal, &offset);
      // n·p − offset is the distance (lower bound); n·v ≥ (d_min − that)/τ.
      plane.point = plane.normal * ((d_min - (plane.normal.dot(p) - offset)) / orca.tau);
      a.planes.push_back(plane);
    }
    const OrcaVelocityResult r = SolveOrcaVelocity(a.planes, preferred, max_speed_);

    // Velocity tracker: hover LQR about (measured position, new velocity, level, no rates).
    State error = x;
    error.segment<3>(kX).setZero();
    error.segment<3>(kVx) -= r.velocity;
    const Input& u_max = options_.tracking.limits.input;
    Input du = -tracking_.fallback_gain() * error;
    du = du.cwiseMax(-u_max).cwiseMin(u_max);
    AgentCommand command;
    command.wrench = tracking_.model().u_eq + du;
    command.fallback = !command.wrench.allFinite();
    if (command.fallback) command.wrench = tracking_.FallbackWrench(x);
    if (!command.wrench.allFinite()) command.wrench = tracking_.model().u_eq;
    // The "plan": where the new velocity would take the drone over the ORCA horizon.
    const int steps = std::max(1, static_cast<int>(std::lround(orca.tau / options_.tracking.dt)));
    for (int k = 1; k <= steps; ++k) {
      command.predicted_positions.push_back(p + (k * options_.tracking.dt) * r.velocity);
    }
    return command;
  }

  OrcaMpcOptions options_;
  TrackingMpc tracking_;  // the model, the LQR gain and the brake
  NeighborIndex index_;
  std::vector<Polytope> obstacles_;
  std::vector<Agent> agents_;
  std::vector<Vec3> positions_;
  double max_speed_ = 1.0;
};

class OrcaVelocityController final : public SwarmController {
 public:
  OrcaVelocityController(const ControllerSetup& setup, const OrcaMpcOptions& options)
      : core_(setup, options), pool_(options.threads) {}
  std::string name() const override { return "orca"; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const Clock::time_point start = Clock::now();
    const size_t n = core_.num_agents();
    commands->resize(n);
    stats->solve_times_s.assign(n, 0.0);
    stats->solver_failures = 0;
    if (!core_.Prepare(observation)) {
      commands->assign(n, core_.Hold());
    } else {
      pool_.ForEach(static_cast<int>(n), [&](int i) {
        const Clock::time_point t0 = Clock::now();
        (*commands)[static_cast<size_t>(i)] = core_.Step(i, observation);
        stats->solve_times_s[static_cast<size_t>(i)] = SecondsSince(t0);
      });
    }
    for (const AgentCommand& c : *commands) stats->solver_failures += c.fallback ? 1 : 0;
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  OrcaVelocityCore core_;
  ThreadPool pool_;
};

/// One drone of `orca` in the distributed mode: the others' states are their broadcasts as
/// this drone received them; ORCA shares no plans.
class OrcaVelocityDroneController final : public DroneController {
 public:
  OrcaVelocityDroneController(const ControllerSetup& setup, const OrcaMpcOptions& options,
                              int agent)
      : agent_(agent), core_(setup, options) {}
  std::string name() const override { return "orca"; }

  void Compute(long /*tick*/, const SwarmObservation& observation, const PlanSource& /*plans*/,
               AgentCommand* command, ControlStepStats* stats, std::vector<Vec3>* plan_pos,
               std::vector<Vec3>* plan_vel) override {
    const Clock::time_point start = Clock::now();
    *command = core_.Prepare(observation) ? core_.Step(agent_, observation) : core_.Hold();
    internal::SetDroneStepStats(*command, SecondsSince(start), stats, plan_pos, plan_vel);
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  int agent_;
  OrcaVelocityCore core_;
};

}  // namespace

std::unique_ptr<SwarmController> MakeOrcaVelocityController(const ControllerSetup& setup,
                                                            const OrcaMpcOptions& options) {
  RequireValid(options, "controller 'orca'");
  return std::make_unique<OrcaVelocityController>(setup, options);
}

std::unique_ptr<DroneController> MakeOrcaVelocityDroneController(
    const ControllerSetup& setup, const OrcaMpcOptions& drone_options, int agent) {
  OrcaMpcOptions options = drone_options;
  options.threads = 1;  // one drone per process
  RequireValid(options, "controller 'orca'");
  return std::make_unique<OrcaVelocityDroneController>(setup, options, agent);
}

}  // namespace swarmpc
