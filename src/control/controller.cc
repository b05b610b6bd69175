#include "swarmpc/control/controller.h"

#include <chrono>
#include <stdexcept>

#include "swarmpc/common/log.h"
#include "swarmpc/control/centralized_mpc.h"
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

}  // namespace

std::vector<std::string> AvailableControllerTypes() {
  return {"orca-mpc", "orca", "tracking", "centralized", "centralized-joint"};
}

std::unique_ptr<SwarmController> MakeController(const Scenario& scenario) {
  const std::string& type = scenario.controller.type;
  if (scenario.controller.threads != 1 && type != "orca-mpc" && type != "orca") {
    Log(LogLevel::kWarning, "controller.threads = " + std::to_string(scenario.controller.threads) +
                                " is used only by the per-drone controllers orca-mpc and orca; '" +
                                type + "' runs on one thread");
  }
  if (type == "tracking") return std::make_unique<TrackingSwarmController>(scenario);
  if (type == "orca-mpc") return MakeOrcaMpcController(scenario);
  if (type == "orca") return MakeOrcaVelocityController(scenario);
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
