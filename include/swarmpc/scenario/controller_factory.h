// Builds a scenario's controller by its type name: the one place that knows every type.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/control/controller.h"
#include "swarmpc/scenario/scenario.h"

namespace swarmpc {

/// Builds the controller `scenario.controller.type` for `scenario`. Throws std::invalid_argument
/// with a user-facing message when the type is unknown, not available, or its options are bad.
std::unique_ptr<SwarmController> MakeController(const Scenario& scenario);

/// Controller types that `MakeController` can build.
std::vector<std::string> AvailableControllerTypes();

/// Builds the controller of drone `agent` (index into `scenario.agents`) for the distributed
/// mode. Throws std::invalid_argument when the type cannot fly one drone per process (the
/// centralised types solve all drones in one problem) or its options are bad.
std::unique_ptr<DroneController> MakeDroneController(const Scenario& scenario, int agent);

/// Controller types `MakeDroneController` can build.
std::vector<std::string> DroneControllerTypes();

}  // namespace swarmpc
