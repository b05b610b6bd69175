#include "swarmpc/scenario/controller_factory.h"

#include <stdexcept>

#include "swarmpc/common/log.h"
#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/control/corridor_mpc.h"
#include "swarmpc/control/obca_risk_mpc.h"
#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/control/orca_velocity.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/scenario/controller_options.h"

namespace swarmpc {
namespace {

std::string JoinTypes(const std::vector<std::string>& types) {
  std::string list;
  for (const std::string& t : types) list += (list.empty() ? "" : ", ") + t;
  return list;
}

}  // namespace

std::vector<std::string> AvailableControllerTypes() {
  return {"orca-mpc",    "corridor-mpc",      "orca",     "tracking",
          "centralized", "centralized-joint", "obca-risk"};
}

std::unique_ptr<SwarmController> MakeController(const Scenario& scenario) {
  const std::string& type = scenario.controller.type;
  const bool per_drone = type == "orca-mpc" || type == "corridor-mpc" || type == "orca";
  if (scenario.controller.threads != 1 && !per_drone) {
    Log(LogLevel::kWarning,
        "controller.threads = " + std::to_string(scenario.controller.threads) +
            " is used only by the per-drone controllers orca-mpc, corridor-mpc and orca; '" + type +
            "' runs on one thread" +
            (type == "obca-risk" ? " (its drones' IPOPT solves are serialised process-wide)" : ""));
  }
  if (!scenario.world.moving_obstacles.empty() && type != "orca-mpc" && type != "corridor-mpc" &&
      type != "obca-risk") {
    Log(LogLevel::kWarning, "world.moving_obstacles: controller type '" + type +
                                "' does not see them (only orca-mpc, corridor-mpc and obca-risk "
                                "avoid moving obstacles); the safety monitor still counts "
                                "contacts with them");
  }
  const ControllerSetup setup = ControllerSetupFor(scenario);
  if (type == "tracking") return MakeTrackingController(setup, TrackingMpcOptionsFor(scenario));
  if (type == "orca-mpc") return MakeOrcaMpcController(setup, OrcaMpcOptionsFor(scenario));
  if (type == "corridor-mpc") {
    return MakeCorridorMpcController(setup, CorridorMpcOptionsFor(scenario));
  }
  if (type == "orca") return MakeOrcaVelocityController(setup, OrcaMpcOptionsFor(scenario));
  if (type == "obca-risk") return MakeObcaRiskMpcController(setup, ObcaRiskMpcOptionsFor(scenario));
  if (type == "centralized" || type == "centralized-joint") {
    return MakeCentralizedController(setup, CentralizedMpcOptionsFor(scenario));
  }
  throw std::invalid_argument("controller '" + type +
                              "' is not available in this build (available: " +
                              JoinTypes(AvailableControllerTypes()) + ")");
}

std::vector<std::string> DroneControllerTypes() {
  return {"orca-mpc", "corridor-mpc", "orca", "obca-risk", "tracking"};
}

std::unique_ptr<DroneController> MakeDroneController(const Scenario& scenario, int agent) {
  const std::string& type = scenario.controller.type;
  if (agent < 0 || agent >= static_cast<int>(scenario.agents.size())) {
    throw std::invalid_argument("no agent #" + std::to_string(agent) + " in scenario '" +
                                scenario.name + "'");
  }
  const ControllerSetup setup = ControllerSetupFor(scenario);
  if (type == "orca-mpc") {
    return MakeOrcaMpcDroneController(setup, OrcaMpcOptionsFor(scenario), agent);
  }
  if (type == "corridor-mpc") {
    return MakeCorridorMpcDroneController(setup, CorridorMpcOptionsFor(scenario), agent);
  }
  if (type == "orca") {
    return MakeOrcaVelocityDroneController(setup, OrcaMpcOptionsFor(scenario), agent);
  }
  if (type == "obca-risk") {
    return MakeObcaRiskMpcDroneController(setup, ObcaRiskMpcOptionsFor(scenario), agent);
  }
  if (type == "tracking") {
    return MakeTrackingDroneController(setup, TrackingMpcOptionsFor(scenario), agent);
  }
  throw std::invalid_argument("controller type '" + type +
                              "' cannot fly one drone per process (distributed mode flies " +
                              JoinTypes(DroneControllerTypes()) + ")");
}

}  // namespace swarmpc
