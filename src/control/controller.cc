#include "swarmpc/control/controller.h"

#include <chrono>
#include <stdexcept>

#include "swarmpc/common/log.h"
#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/control/obca_risk_mpc.h"
#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/control/orca_velocity.h"
#include "swarmpc/control/tracking_mpc.h"

namespace swarmpc {
namespace {

/// Every drone flies its own tracking MPC, ignoring the others (no collision avoidance).
class TrackingSwarmController final : public SwarmController {
 public:
  explicit TrackingSwarmController(const Scenario& scenario) {
    const TrackingMpcOptions options = TrackingMpcOptions::FromScenario(scenario);
    for (size_t i = 0; i < scenario.agents.size(); ++i) {
      mpcs_.emplace_back(scenario.vehicle, options);
    }
  }
  std::string name() const override { return "tracking"; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const auto start = std::chrono::steady_clock::now();
    commands->resize(mpcs_.size());
    stats->solve_times_s.clear();
    stats->solver_failures = 0;
    for (size_t i = 0; i < mpcs_.size(); ++i) {
      const AgentObservation& agent = observation.agents[i];
      TrackingMpcResult r = mpcs_[i].Step(agent.state, agent.goal);
      AgentCommand& command = (*commands)[i];
      command.wrench = r.wrench;
      command.fallback = r.fallback;
      command.predicted_positions = std::move(r.predicted_positions);
      stats->solve_times_s.push_back(r.summary.solve_time_s);
      if (r.fallback) ++stats->solver_failures;
    }
    stats->wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

 private:
  std::vector<TrackingMpc> mpcs_;
};

/// One drone's own tracking MPC (no collision avoidance, no plans).
class TrackingDroneController final : public DroneController {
 public:
  TrackingDroneController(const Scenario& scenario, int agent)
      : agent_(agent), mpc_(scenario.vehicle, TrackingMpcOptions::FromScenario(scenario)) {}
  std::string name() const override { return "tracking"; }
  void Compute(long /*tick*/, const SwarmObservation& observation, const PlanSource& /*plans*/,
               AgentCommand* command, ControlStepStats* stats, std::vector<Vec3>* plan_pos,
               std::vector<Vec3>* plan_vel) override {
    const auto start = std::chrono::steady_clock::now();
    const AgentObservation& me = observation.agents.at(static_cast<size_t>(agent_));
    TrackingMpcResult r = mpc_.Step(me.state, me.goal);
    command->wrench = r.wrench;
    command->fallback = r.fallback;
    command->predicted_positions = std::move(r.predicted_positions);
    stats->solve_times_s.assign(1, r.summary.solve_time_s);
    stats->solver_failures = r.fallback ? 1 : 0;
    plan_pos->clear();
    plan_vel->clear();
    stats->wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

 private:
  int agent_;
  TrackingMpc mpc_;
};

}  // namespace

std::vector<std::string> DroneControllerTypes() {
  return {"orca-mpc", "orca", "obca-risk", "tracking"};
}

std::unique_ptr<DroneController> MakeDroneController(const Scenario& scenario, int agent) {
  const std::string& type = scenario.controller.type;
  if (agent < 0 || agent >= static_cast<int>(scenario.agents.size())) {
    throw std::invalid_argument("no agent #" + std::to_string(agent) + " in scenario '" +
                                scenario.name + "'");
  }
  if (type == "orca-mpc") return MakeOrcaMpcDroneController(scenario, agent);
  if (type == "orca") return MakeOrcaVelocityDroneController(scenario, agent);
  if (type == "obca-risk") return MakeObcaRiskMpcDroneController(scenario, agent);
  if (type == "tracking") return std::make_unique<TrackingDroneController>(scenario, agent);
  std::string list;
  for (const std::string& t : DroneControllerTypes()) list += (list.empty() ? "" : ", ") + t;
  throw std::invalid_argument("controller type '" + type +
                              "' cannot fly one drone per process (distributed mode flies " + list +
                              ")");
}

std::vector<std::string> AvailableControllerTypes() {
  return {"orca-mpc", "orca", "tracking", "centralized", "centralized-joint", "obca-risk"};
}

std::unique_ptr<SwarmController> MakeController(const Scenario& scenario) {
  const std::string& type = scenario.controller.type;
  if (scenario.controller.threads != 1 && type != "orca-mpc" && type != "orca") {
    Log(LogLevel::kWarning,
        "controller.threads = " + std::to_string(scenario.controller.threads) +
            " is used only by the per-drone controllers orca-mpc and orca; '" + type +
            "' runs on one thread" +
            (type == "obca-risk" ? " (its drones' IPOPT solves are serialised process-wide)" : ""));
  }
  if (!scenario.world.moving_obstacles.empty() && type != "orca-mpc" && type != "obca-risk") {
    Log(LogLevel::kWarning, "world.moving_obstacles: controller type '" + type +
                                "' does not see them (only orca-mpc and obca-risk avoid moving "
                                "obstacles); the safety monitor still counts contacts with them");
  }
  if (type == "tracking") return std::make_unique<TrackingSwarmController>(scenario);
  if (type == "orca-mpc") return MakeOrcaMpcController(scenario);
  if (type == "orca") return MakeOrcaVelocityController(scenario);
  if (type == "obca-risk") return MakeObcaRiskMpcController(scenario);
  if (type == "centralized" || type == "centralized-joint") {
    return MakeCentralizedController(scenario);
  }
  std::string available;
  for (const std::string& t : AvailableControllerTypes()) {
    available += std::string(available.empty() ? "" : ", ") + t;
  }
  throw std::invalid_argument("controller '" + type +
                              "' is not available in this build (available: " + available + ")");
}

}  // namespace swarmpc
