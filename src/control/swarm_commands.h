// The per-drone results of a swarm controller's step, handed to the world as commands.
#pragma once

#include <chrono>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "swarmpc/control/controller.h"
#include "swarmpc/control/plans.h"

namespace swarmpc::internal {

/// Moves drone i's wrench, fallback flag and predicted positions of `result` (a
/// `CentralizedMpcResult` or `OrcaMpcResult`: fields wrenches, fallback, predicted,
/// solve_times_s, failures) into `commands`, its solve times and failures into `stats`.
template <class Result>
void MoveToCommands(Result* result, std::vector<AgentCommand>* commands, ControlStepStats* stats) {
  for (size_t i = 0; i < commands->size() && i < result->wrenches.size(); ++i) {
    AgentCommand& c = (*commands)[i];
    c.wrench = result->wrenches[i];
    c.fallback = result->fallback[i] != 0;
    c.predicted_positions = std::move(result->predicted[i]);
  }
  stats->solve_times_s = std::move(result->solve_times_s);
  stats->solver_failures = result->failures;
}

/// The measured states and goals of `observation`'s first n drones; a drone missing from it is
/// non-finite (so the MPC takes its documented fallback rather than invent a state).
inline void MeasuredAndGoals(const SwarmObservation& observation, size_t n,
                             std::vector<State>* measured, std::vector<Vec3>* goals) {
  measured->resize(n);
  goals->resize(n);
  for (size_t i = 0; i < n; ++i) {
    const bool have = i < observation.agents.size();
    (*measured)[i] = have ? observation.agents[i].state
                          : State::Constant(std::numeric_limits<double>::infinity());
    (*goals)[i] = have ? observation.agents[i].goal : Vec3::Zero();
  }
}

/// Whether the first n measured states and goals exist and are finite (a decentralised MPC acts
/// on nothing else).
inline bool AllFinite(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                      size_t n) {
  bool finite = measured.size() == n && goals.size() == n;
  for (size_t i = 0; finite && i < n; ++i) {
    finite = measured[i].allFinite() && goals[i].allFinite();
  }
  return finite;
}

/// A decentralised MPC (`OrcaMpc`, `ObcaRiskMpc`: constructed from vehicle, world, drone count
/// and options; `Step(measured, goals, time, perception)`) as a `SwarmController`.
template <class Mpc, class Options>
class PerDroneSwarmController final : public SwarmController {
 public:
  PerDroneSwarmController(std::string name, const ControllerSetup& setup, const Options& options)
      : name_(std::move(name)), mpc_(setup.vehicle, setup.world, setup.num_agents, options) {}
  std::string name() const override { return name_; }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const auto start = std::chrono::steady_clock::now();
    const size_t n = static_cast<size_t>(mpc_.num_agents());
    commands->resize(n);
    MeasuredAndGoals(observation, n, &measured_, &goals_);
    auto r = mpc_.Step(measured_, goals_, observation.time, &observation.perception);
    MoveToCommands(&r, commands, stats);
    stats->wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

 private:
  std::string name_;
  Mpc mpc_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
};

/// Drone `agent` of a decentralised MPC (`OrcaMpc`, `ObcaRiskMpc`: also
/// `StepDrone(agent, tick, measured, goals, time, perception, plans, &broadcast, &ok)`) as a
/// `DroneController` for the distributed mode: the same arithmetic as its `Step` for that drone.
template <class Mpc, class Options>
class PerDroneDroneController final : public DroneController {
 public:
  PerDroneDroneController(std::string name, const ControllerSetup& setup, const Options& options,
                          int agent)
      : name_(std::move(name)),
        agent_(agent),
        mpc_(setup.vehicle, setup.world, setup.num_agents, options) {}
  std::string name() const override { return name_; }

  void Compute(long tick, const SwarmObservation& observation, const PlanSource& plans,
               AgentCommand* command, ControlStepStats* stats, std::vector<Vec3>* plan_pos,
               std::vector<Vec3>* plan_vel) override {
    const auto start = std::chrono::steady_clock::now();
    const size_t is = static_cast<size_t>(agent_);
    MeasuredAndGoals(observation, static_cast<size_t>(mpc_.num_agents()), &measured_, &goals_);
    PlanView plan;
    bool plan_ok = false;
    auto r = mpc_.StepDrone(agent_, tick, measured_, goals_, observation.time,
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
    stats->wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

 private:
  std::string name_;
  int agent_;
  Mpc mpc_;
  std::vector<State> measured_;
  std::vector<Vec3> goals_;
};

}  // namespace swarmpc::internal
