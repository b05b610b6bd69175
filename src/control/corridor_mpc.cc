#include "swarmpc/control/corridor_mpc.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "swarmpc/common/check.h"
#include "swarmpc/control/corridor_qp_problem.h"

namespace swarmpc {

CorridorSpec CorridorSpecForVehicle(const CorridorSpec& spec, const VehicleParams& vehicle) {
  CorridorSpec out = spec;
  const double r = vehicle.body_radius;
  const double allowance = 0.25 * r + 0.06;  // r_s − r [m]
  if (out.agent_margin < 0) out.agent_margin = 2.0 * allowance;
  if (out.obstacle_margin < 0) out.obstacle_margin = allowance;
  if (out.z_scale == 0.0) out.z_scale = 2.0;
  return out;
}

bool CorridorMpcOptions::IsValid(std::string* error) const {
  if (!tracking.IsValid(error)) return false;
  const CorridorSpec& c = corridor;
  if (!(c.agent_margin >= 0) || !(c.obstacle_margin >= 0))
    return Invalid(error, "margins must be >= 0");
  if (!(c.z_scale >= 1.0)) return Invalid(error, "z_scale must be >= 1");
  if (!(c.sensing_radius > 0)) return Invalid(error, "sensing_radius must be > 0");
  if (c.max_neighbors < 1 || c.max_obstacles < 0) {
    return Invalid(error, "max_neighbors must be >= 1 and max_obstacles >= 0");
  }
  if (!(c.penalty > 0) || !std::isfinite(c.penalty)) return Invalid(error, "penalty must be > 0");
  if (!(c.right_hand_bias >= 0 && c.right_hand_bias < 0.5)) {
    return Invalid(error, "right_hand_bias must be in [0, 0.5)");
  }
  if (!(c.planner_resolution > 0)) return Invalid(error, "planner_resolution must be > 0");
  if (threads < 0) return Invalid(error, "threads must be >= 0");
  return risk.IsValid(error);
}

namespace {

PathPlannerOptions PlannerOptions(const CorridorMpcOptions& o, double resolution) {
  PathPlannerOptions po;
  po.resolution = resolution;
  po.clearance = o.ObstacleDistance() + 0.5 * o.MaxStep() + 0.05;  // a little more than the rows
  return po;
}

}  // namespace

std::shared_ptr<const PathPlanner> CorridorMpcOptions::MakePathPlanner(
    const WorldSpec& world) const {
  if (world.obstacles.empty()) return nullptr;
  return std::make_shared<PathPlanner>(world.bounds_min, world.bounds_max, world.ObstacleShapes(),
                                       PlannerOptions(*this, corridor.planner_resolution));
}

std::shared_ptr<const PathPlanner> CorridorMpcOptions::MakeDetourPlanner(
    const WorldSpec& world, const std::shared_ptr<const PathPlanner>& path_planner) const {
  // Coarser in a big world, so that the grid stays within kDetourCells (a 40 m cube at 0.25 m
  // would be 4 million cells): the detours then only find wider gaps.
  constexpr double kDetourCells = 1e6;
  const Vec3 extent = (world.bounds_max - world.bounds_min).cwiseMax(0.0);
  const double coarsest = std::cbrt(extent.prod() / kDetourCells);
  const double resolution =
      std::max(std::min(corridor.planner_resolution, PairRadius() / 3.0), coarsest);
  if (path_planner && resolution == corridor.planner_resolution) return path_planner;
  return std::make_shared<PathPlanner>(world.bounds_min, world.bounds_max, world.ObstacleShapes(),
                                       PlannerOptions(*this, resolution));
}

namespace {

std::shared_ptr<const CorridorQpProblem> MakeCorridorProblem(const VehicleParams& vehicle,
                                                             const WorldSpec& world, int num_agents,
                                                             const CorridorMpcOptions& options) {
  if (num_agents < 1) throw std::invalid_argument("corridor-mpc: needs at least one agent");
  RequireValid(options, "corridor-mpc");
  return std::make_shared<const CorridorQpProblem>(vehicle, world, options);
}

}  // namespace

CorridorMpc::CorridorMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
                         const CorridorMpcOptions& options)
    : DecentralizedMpc(MakeCorridorProblem(vehicle, world, num_agents, options), world, num_agents,
                       options.threads) {}

const CorridorQpProblem& CorridorMpc::corridor_problem() const {
  return static_cast<const CorridorQpProblem&>(problem());
}

const CorridorMpcOptions& CorridorMpc::options() const { return corridor_problem().options(); }

int CorridorMpc::rows_per_stage() const { return corridor_problem().rows_per_stage(); }

const OcpQp& CorridorMpc::last_qp(int agent) const {
  return CorridorQpProblem::LastQp(data(agent));
}

double CorridorMpc::last_violation(int agent) const {
  return CorridorQpProblem::LastViolation(data(agent));
}

std::unique_ptr<SwarmController> MakeCorridorMpcController(const ControllerSetup& setup,
                                                           const CorridorMpcOptions& options) {
  return MakeDecentralizedSwarmController(
      "corridor-mpc",
      std::make_unique<CorridorMpc>(setup.vehicle, setup.world, setup.num_agents, options));
}

std::unique_ptr<DroneController> MakeCorridorMpcDroneController(const ControllerSetup& setup,
                                                                const CorridorMpcOptions& options,
                                                                int agent) {
  CorridorMpcOptions one = options;
  one.threads = 1;  // one drone per process
  return MakeDecentralizedDroneController(
      "corridor-mpc",
      std::make_unique<CorridorMpc>(setup.vehicle, setup.world, setup.num_agents, one), agent);
}

}  // namespace swarmpc
