#include "swarmpc/control/obca_risk_mpc.h"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "keep_out_checks.h"
#include "swarmpc/common/check.h"
#include "swarmpc/control/risk_obca_drone_problem.h"

namespace swarmpc {

// --- options ------------------------------------------------------------------------------------

bool ObcaRiskMpcOptions::IsValid(std::string* error) const {
  if (!tracking.IsValid(error)) return false;
  if (!(sensing_radius > 0)) return Invalid(error, "sensing_radius must be > 0");
  if (max_neighbors < 1) return Invalid(error, "max_neighbors must be >= 1");
  if (!KeepOutSettingsValid(*this, error)) return false;
  if (!(chance_epsilon > 0) || !std::isfinite(chance_epsilon)) {
    return Invalid(error, "chance_epsilon must be finite and > 0");
  }
  if (!(planner_resolution > 0)) return Invalid(error, "planner_resolution must be > 0");
  if (!(risk.alpha > 0 && risk.alpha < 1)) return Invalid(error, "risk alpha must be in (0, 1)");
  if (!(risk.theta >= 0) || !std::isfinite(risk.theta) || !(risk.max_margin >= 0)) {
    return Invalid(error, "risk theta and max_margin must be finite and >= 0");
  }
  if (risk.samples < 1) return Invalid(error, "risk samples must be >= 1");
  std::string ipopt_error;
  if (!ipopt.IsValid(&ipopt_error)) return Invalid(error, "ipopt: " + ipopt_error);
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

// --- the controller ------------------------------------------------------------------------------

namespace {

/// The risk-OBCA problem of `options` (validated first, so the errors name the controller).
std::shared_ptr<const RiskObcaDroneProblem> MakeRiskObcaProblem(const VehicleParams& vehicle,
                                                                const WorldSpec& world,
                                                                int num_agents,
                                                                const ObcaRiskMpcOptions& options) {
  if (num_agents < 1) throw std::invalid_argument("obca-risk: needs at least one agent");
  RequireValid(options, "obca-risk");
  return std::make_shared<const RiskObcaDroneProblem>(vehicle, world, options);
}

/// One drone after another: IPOPT solves are serialised process-wide anyway.
std::unique_ptr<DecentralizedMpc> MakeRiskObcaMpc(const VehicleParams& vehicle,
                                                  const WorldSpec& world, int num_agents,
                                                  const ObcaRiskMpcOptions& options) {
  return std::make_unique<DecentralizedMpc>(
      MakeRiskObcaProblem(vehicle, world, num_agents, options), world, num_agents, 1);
}

}  // namespace

ObcaRiskMpc::ObcaRiskMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
                         const ObcaRiskMpcOptions& options)
    : options_(options), mpc_(MakeRiskObcaMpc(vehicle, world, num_agents, options)) {}

ObcaRiskMpc::~ObcaRiskMpc() = default;

const RiskObcaProblem& ObcaRiskMpc::last_problem(int agent) const {
  return RiskObcaDroneProblem::LastProblem(mpc_->data(agent));
}

ObcaRiskMpcResult ObcaRiskMpc::WithSummaries(DecentralizedMpcResult base, long tick) const {
  ObcaRiskMpcResult result;
  static_cast<DecentralizedMpcResult&>(result) = std::move(base);
  const size_t na = static_cast<size_t>(mpc_->num_agents());
  result.keep_outs.assign(na, 0);
  result.summaries.assign(na, {});
  for (size_t i = 0; i < na; ++i) {
    RiskObcaDroneProblem::SolvedAt(mpc_->data(static_cast<int>(i)), tick, &result.keep_outs[i],
                                   &result.summaries[i]);
  }
  return result;
}

ObcaRiskMpcResult ObcaRiskMpc::Step(const std::vector<State>& measured,
                                    const std::vector<Vec3>& goals, double time,
                                    const Perception* perception) {
  const long tick = mpc_->tick();
  return WithSummaries(mpc_->Step(measured, goals, time, perception), tick);
}

ObcaRiskMpcResult ObcaRiskMpc::StepDrone(int agent, long tick, const std::vector<State>& measured,
                                         const std::vector<Vec3>& goals, double time,
                                         const Perception* perception, const PlanSource& plans,
                                         PlanView* broadcast, bool* broadcast_ok) {
  return WithSummaries(mpc_->StepDrone(agent, tick, measured, goals, time, perception, plans,
                                       broadcast, broadcast_ok),
                       tick);
}

// --- swarm controller --------------------------------------------------------------------------

std::unique_ptr<SwarmController> MakeObcaRiskMpcController(const ControllerSetup& setup,
                                                           const ObcaRiskMpcOptions& options) {
  RequireValid(options, "controller 'obca-risk'");
  return MakeDecentralizedSwarmController(
      "obca-risk", MakeRiskObcaMpc(setup.vehicle, setup.world, setup.num_agents, options));
}

std::unique_ptr<DroneController> MakeObcaRiskMpcDroneController(const ControllerSetup& setup,
                                                                const ObcaRiskMpcOptions& options,
                                                                int agent) {
  RequireValid(options, "controller 'obca-risk'");
  return MakeDecentralizedDroneController(
      "obca-risk", MakeRiskObcaMpc(setup.vehicle, setup.world, setup.num_agents, options), agent);
}

}  // namespace swarmpc
