// The per-drone results of a swarm controller's step, handed to the world as commands.
#pragma once

#include <limits>
#include <vector>

#include "swarmpc/control/controller.h"

namespace swarmpc::internal {

/// Moves drone i's wrench, fallback flag and predicted positions of `result` (a
/// `CentralizedMpcResult` or `DecentralizedMpcResult`: fields wrenches, fallback, predicted,
/// solve_times_s, failures) into `commands`, its solve times and failures into `stats`. The
/// vectors are swapped: `result` keeps the storage `commands` and `stats` had, for the next
/// step to reuse.
template <class Result>
void MoveToCommands(Result* result, std::vector<AgentCommand>* commands, ControlStepStats* stats) {
  for (size_t i = 0; i < commands->size() && i < result->wrenches.size(); ++i) {
    AgentCommand& c = (*commands)[i];
    c.wrench = result->wrenches[i];
    c.fallback = result->fallback[i] != 0;
    c.predicted_positions.swap(result->predicted[i]);
  }
  stats->solve_times_s.swap(result->solve_times_s);
  stats->solver_failures = result->failures;
}

/// The stats of one drone's step that shares no plan: one solve of `solve_time_s` [s], a failure
/// when `command` is a fallback; the plan is left empty.
inline void SetDroneStepStats(const AgentCommand& command, double solve_time_s,
                              ControlStepStats* stats, std::vector<Vec3>* plan_pos,
                              std::vector<Vec3>* plan_vel) {
  stats->solve_times_s.assign(1, solve_time_s);
  stats->solver_failures = command.fallback ? 1 : 0;
  plan_pos->clear();
  plan_vel->clear();
}

/// The measured states and goals of `observation`'s first n drones. A drone missing from it gets
/// the state `missing` and a zero goal; by default non-finite, so that a decentralised MPC takes
/// its documented fallback rather than invent a state.
inline void MeasuredAndGoals(
    const SwarmObservation& observation, size_t n, std::vector<State>* measured,
    std::vector<Vec3>* goals,
    const State& missing = State::Constant(std::numeric_limits<double>::infinity())) {
  measured->resize(n);
  goals->resize(n);
  for (size_t i = 0; i < n; ++i) {
    const bool have = i < observation.agents.size();
    (*measured)[i] = have ? observation.agents[i].state : missing;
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

}  // namespace swarmpc::internal
