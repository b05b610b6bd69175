// Each controller type's options as a scenario sets them: the scenario's `controller:` settings
// plus what the mission fixes (flight volume, the vehicle's body radius).
#pragma once

#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/corridor_mpc.h"
#include "swarmpc/control/obca_risk_mpc.h"
#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/scenario/scenario.h"

namespace swarmpc {

/// The vehicle, world and swarm size every controller of `scenario` is built for.
ControllerSetup ControllerSetupFor(const Scenario& scenario);

/// Types `tracking` and the tracking MPC inside every other type: dt, horizon, model,
/// weights (2.9), limits (2.10), terminal cost, QP backend and time budget; the flight volume
/// and body radius of the mission.
TrackingMpcOptions TrackingMpcOptionsFor(const Scenario& scenario);

/// Types `centralized` (SQP or IPOPT by `centralized.method`) and `centralized-joint`
/// (always IPOPT, both drones' positions in each prism constraint).
CentralizedMpcOptions CentralizedMpcOptionsFor(const Scenario& scenario);

/// Types `orca-mpc` and `orca`: the `orca:` and `risk:` settings and `threads`.
OrcaMpcOptions OrcaMpcOptionsFor(const Scenario& scenario);

/// Type `corridor-mpc`: the `corridor:` settings (margins and z scale derived from the vehicle
/// where the file leaves them), `risk:` and `threads`.
CorridorMpcOptions CorridorMpcOptionsFor(const Scenario& scenario);

/// Type `obca-risk`: `risk:`, the neighbour settings of `orca:` (sensing radius, max
/// neighbours, plan sharing), the centralised margins, prism and penalty, `time_budget`.
ObcaRiskMpcOptions ObcaRiskMpcOptionsFor(const Scenario& scenario);

/// Whether the drones of `scenario`'s controller broadcast their plans and predict each other
/// from them (the distributed agents then publish plans and wait for them): `corridor-mpc`
/// always (its corridors are built from the plans), the other types as `orca.share_plans` says.
bool SharesPlans(const Scenario& scenario);

/// How `scenario`'s drones perceive each other and the moving obstacles: its observation noise
/// and radio link, seeded from `simulation.seed` (the same in the simulator and in every
/// distributed agent).
Perception PerceptionFor(const Scenario& scenario);

}  // namespace swarmpc
