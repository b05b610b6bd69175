// The per-drone results of a swarm controller's step, handed to the world as commands.
#pragma once

#include <utility>
#include <vector>

#include "swarmpc/control/controller.h"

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

}  // namespace swarmpc::internal
