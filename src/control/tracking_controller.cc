// The `tracking` controller type: every drone flies its own tracking MPC (2.9)–(2.10) to its
// goal, ignoring the others (no collision avoidance; the thesis's baseline).
#include <chrono>
#include <stdexcept>

#include "swarm_commands.h"
#include "swarmpc/common/timing.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/tracking_mpc.h"

namespace swarmpc {
namespace {

/// Every drone flies its own tracking MPC, ignoring the others (no collision avoidance).
class TrackingSwarmController final : public SwarmController {
 public:
  TrackingSwarmController(const ControllerSetup& setup, const TrackingMpcOptions& options) {
    for (int i = 0; i < setup.num_agents; ++i) mpcs_.emplace_back(setup.vehicle, options);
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
      TrackingMpcResult& r = result_;
      mpcs_[i].Step(agent.state, agent.goal, &r);
      AgentCommand& command = (*commands)[i];
      command.wrench = r.wrench;
      command.fallback = r.fallback;
      // Swapped: the command's old storage is the next drone's scratch.
      command.predicted_positions.swap(r.predicted_positions);
      stats->solve_times_s.push_back(r.summary.solve_time_s);
      if (r.fallback) ++stats->solver_failures;
    }
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  std::vector<TrackingMpc> mpcs_;
  TrackingMpcResult result_;  // scratch, reused every step
};

/// One drone's own tracking MPC (no collision avoidance, no plans).
class TrackingDroneController final : public DroneController {
 public:
  TrackingDroneController(const ControllerSetup& setup, const TrackingMpcOptions& options,
                          int agent)
      : agent_(agent), mpc_(setup.vehicle, options) {}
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
    internal::SetDroneStepStats(*command, r.summary.solve_time_s, stats, plan_pos, plan_vel);
    stats->wall_time_s = SecondsSince(start);
  }

 private:
  int agent_;
  TrackingMpc mpc_;
};

}  // namespace

std::unique_ptr<SwarmController> MakeTrackingController(const ControllerSetup& setup,
                                                        const TrackingMpcOptions& options) {
  return std::make_unique<TrackingSwarmController>(setup, options);
}

std::unique_ptr<DroneController> MakeTrackingDroneController(const ControllerSetup& setup,
                                                             const TrackingMpcOptions& options,
                                                             int agent) {
  return std::make_unique<TrackingDroneController>(setup, options, agent);
}

}  // namespace swarmpc
