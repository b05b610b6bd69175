#include "swarmpc/control/orca_mpc.h"

#include <memory>
#include <stdexcept>
#include <string>

#include "swarmpc/common/check.h"
#include "swarmpc/control/orca_qp_problem.h"

namespace swarmpc {

// --- options ------------------------------------------------------------------------------------

bool OrcaMpcOptions::IsValid(std::string* error) const {
  if (!tracking.IsValid(error)) return false;
  const OrcaSpec& o = orca;
  if (!(o.tau > 0) || !(o.tau_min > 0) || o.tau_min > o.tau) {
    return Invalid(error, "need 0 < tau_min <= tau");
  }
  if (!(o.agent_margin >= 0) || !(o.obstacle_margin >= 0)) {
    return Invalid(error, "margins must be >= 0");
  }
  if (!(o.z_scale >= 1.0)) return Invalid(error, "z_scale must be >= 1");
  if (!(o.sensing_radius > 0)) return Invalid(error, "sensing_radius must be > 0");
  if (o.max_neighbors < 1 || o.max_obstacles < 0) {
    return Invalid(error, "max_neighbors must be >= 1 and max_obstacles >= 0");
  }
  if (!(o.slack_l2 >= 0) || !(o.slack_l1 >= 0) || o.slack_l2 + o.slack_l1 <= 0) {
    return Invalid(error, "ORCA penalties must be >= 0 and not both 0");
  }
  if (!(o.right_hand_bias >= 0 && o.right_hand_bias < 0.5)) {
    return Invalid(error, "right_hand_bias must be in [0, 0.5)");
  }
  if (!(o.planner_resolution > 0)) return Invalid(error, "planner_resolution must be > 0");
  if (threads < 0) return Invalid(error, "threads must be >= 0");
  if (!(risk.alpha > 0 && risk.alpha < 1)) return Invalid(error, "risk alpha must be in (0, 1)");
  if (!(risk.theta >= 0) || !(risk.max_margin >= 0)) {
    return Invalid(error, "risk theta and max_margin must be >= 0");
  }
  if (risk.samples < 1) return Invalid(error, "risk samples must be >= 1");
  return true;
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

// --- the controller ------------------------------------------------------------------------------

namespace {

/// The ORCA problem of `options` (validated first, so the errors name the controller).
std::shared_ptr<const OrcaQpProblem> MakeOrcaProblem(const VehicleParams& vehicle,
                                                     const WorldSpec& world, int num_agents,
                                                     const OrcaMpcOptions& options) {
  if (num_agents < 1) throw std::invalid_argument("orca-mpc: needs at least one agent");
  RequireValid(options, "orca-mpc");
  return std::make_shared<const OrcaQpProblem>(vehicle, world, options);
}

}  // namespace

OrcaMpc::OrcaMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
                 const OrcaMpcOptions& options)
    : DecentralizedMpc(MakeOrcaProblem(vehicle, world, num_agents, options), world, num_agents,
                       options.threads) {}

const OrcaQpProblem& OrcaMpc::orca_problem() const {
  return static_cast<const OrcaQpProblem&>(problem());
}

const OrcaMpcOptions& OrcaMpc::options() const { return orca_problem().options(); }

int OrcaMpc::rows_per_stage() const { return orca_problem().rows_per_stage(); }

const OcpQp& OrcaMpc::last_qp(int agent) const { return OrcaQpProblem::LastQp(data(agent)); }

double OrcaMpc::last_max_margin(int agent) const {
  return OrcaQpProblem::LastMaxMargin(data(agent));
}

std::unique_ptr<DroneController> MakeOrcaMpcDroneController(const ControllerSetup& setup,
                                                            const OrcaMpcOptions& drone_options,
                                                            int agent) {
  OrcaMpcOptions options = drone_options;
  options.threads = 1;  // one drone per process
  RequireValid(options, "controller 'orca-mpc'");
  return MakeDecentralizedDroneController(
      "orca-mpc", std::make_unique<OrcaMpc>(setup.vehicle, setup.world, setup.num_agents, options),
      agent);
}

std::unique_ptr<SwarmController> MakeOrcaMpcController(const ControllerSetup& setup,
                                                       const OrcaMpcOptions& options) {
  RequireValid(options, "controller 'orca-mpc'");
  return MakeDecentralizedSwarmController(
      "orca-mpc", std::make_unique<OrcaMpc>(setup.vehicle, setup.world, setup.num_agents, options));
}

}  // namespace swarmpc
