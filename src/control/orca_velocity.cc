#include "swarmpc/control/orca_velocity.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "control/orca_common.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/agent_pool.h"
#include "swarmpc/control/path_follower.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/neighbor_index.h"
#include "swarmpc/orca/orca.h"
#include "swarmpc/planning/path_planner.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;

class OrcaVelocityController final : public SwarmController {
 public:
  OrcaVelocityController(const Scenario& scenario, const OrcaMpcOptions& options)
      : options_(options), tracking_(scenario.vehicle, options.tracking), pool_(options.threads) {
    obstacles_ = scenario.world.ObstacleShapes();
    const std::shared_ptr<const PathPlanner> planner = options.MakePathPlanner(scenario.world);
    const size_t n = scenario.agents.size();
    agents_.reserve(n);
    for (size_t i = 0; i < n; ++i) agents_.emplace_back(planner, options.SightClearance());
    max_speed_ = options.tracking.limits.velocity.minCoeff();
  }
  std::string name() const override { return "orca"; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const Clock::time_point start = Clock::now();
    const size_t n = agents_.size();
    commands->resize(n);
    stats->solve_times_s.assign(n, 0.0);
    stats->solver_failures = 0;
    bool finite = observation.agents.size() == n;
    for (size_t i = 0; finite && i < n; ++i) finite = observation.agents[i].state.allFinite();
    if (!finite) {
      for (AgentCommand& c : *commands) {
        c.wrench = tracking_.model().u_eq;
        c.fallback = true;
        c.predicted_positions.clear();
      }
      stats->solver_failures = static_cast<int>(n);
      stats->wall_time_s = SecondsSince(start);
      return;
    }
    positions_.resize(n);
    for (size_t i = 0; i < n; ++i) positions_[i] = Position(observation.agents[i].state);
    index_.Build(positions_);
    pool_.ForEach(static_cast<int>(n), [&](int i) {
      const Clock::time_point t0 = Clock::now();
      AgentCommand& command = (*commands)[static_cast<size_t>(i)];
      try {
        command = StepAgent(i, observation);
      } catch (...) {  // only allocation failure can get here: brake this drone
        command.wrench = tracking_.FallbackWrench(observation.agents[static_cast<size_t>(i)].state);
        command.fallback = true;
        command.predicted_positions.clear();
      }
      stats->solve_times_s[static_cast<size_t>(i)] = SecondsSince(t0);
    });
    for (const AgentCommand& c : *commands) stats->solver_failures += c.fallback ? 1 : 0;
    stats->wall_time_s = SecondsSince(start);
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
  AgentPool pool_;
  NeighborIndex index_;
  std::vector<Polytope> obstacles_;
  std::vector<Agent> agents_;
  std::vector<Vec3> positions_;
  double max_speed_ = 1.0;
};

}  // namespace

std::unique_ptr<SwarmController> MakeOrcaVelocityController(const Scenario& scenario) {
  const OrcaMpcOptions options = OrcaMpcOptions::FromScenario(scenario);
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("controller 'orca': " + error);
  return std::make_unique<OrcaVelocityController>(scenario, options);
}

}  // namespace swarmpc
