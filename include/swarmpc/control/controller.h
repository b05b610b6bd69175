// The interface between the world and any swarm controller (tracking, centralised, ORCA-MPC...).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/plans.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/geometry/world.h"

namespace swarmpc {

/// What every controller is told of its mission besides its own settings: the vehicle it flies
/// (its model is derived from these parameters), the world as the drones know it (flight volume,
/// static obstacles, the moving obstacles' shapes and nominal paths) and the swarm size.
struct ControllerSetup {
  VehicleParams vehicle;
  WorldSpec world;
  int num_agents = 0;  ///< drones in the swarm, ≥ 1
};

/// What one drone knows at a control tick: its measured (possibly noisy) state and the goal it
/// was told. Never the simulator's ground truth.
struct AgentObservation {
  State state = State::Zero();
  Vec3 goal = Vec3::Zero();
};

/// What the controller is given at a control tick.
struct SwarmObservation {
  double time = 0.0;  ///< [s] since the start of the run
  std::vector<AgentObservation> agents;
  /// How each drone perceives the others and the moving obstacles (noise, radio link). A
  /// default one means perfect sensing of the broadcast states and no moving obstacles.
  Perception perception;
};

/// The controller's output for one drone.
struct AgentCommand {
  /// Commanded wrench [thrust N (absolute), Mx, My, Mz N m] in the body frame; the vehicle's
  /// low-level controller (the mixer) turns it into rotor speeds. Always finite.
  Input wrench = Input::Zero();
  /// True when the solver failed and the documented fallback produced `wrench`.
  bool fallback = false;
  /// Predicted positions over the horizon (for logs and reports); may be empty.
  std::vector<Vec3> predicted_positions;
};

/// Timing and health of one control tick.
struct ControlStepStats {
  /// Solve time [s] of each optimisation solved during the tick (one per drone for
  /// per-drone controllers, one for a centralised controller).
  std::vector<double> solve_times_s;
  int solver_failures = 0;   ///< solves that failed this tick (their drones used the fallback)
  double wall_time_s = 0.0;  ///< wall time of the whole tick
};

/// A controller for the whole swarm. `Compute` is called once per control period.
class SwarmController {
 public:
  virtual ~SwarmController() = default;
  virtual std::string name() const = 0;
  /// Fills one command per agent (`commands` is resized). Never throws in the control loop.
  virtual void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
                       ControlStepStats* stats) = 0;
};

/// One drone's controller in the distributed mode (`swarmpc agent`, docs/distributed.md): it
/// computes only its own drone's command from what that drone knows, and says which plan it
/// broadcasts to the others.
class DroneController {
 public:
  virtual ~DroneController() = default;
  virtual std::string name() const = 0;
  /// Control tick `tick` (0, 1, ... in step with the simulator) of the drone this controller
  /// flies: `observation.agents[j].state` is every drone's state as this drone knows it (its
  /// own estimate, the others' last broadcasts), `observation.perception` its sensing and radio
  /// link, `plans` the plans that came in. Fills `command` and `stats`; `plan` receives the plan
  /// x_0..x_N it broadcasts this tick (positions and velocities; both empty: none). Never
  /// throws in the control loop.
  virtual void Compute(long tick, const SwarmObservation& observation, const PlanSource& plans,
                       AgentCommand* command, ControlStepStats* stats, std::vector<Vec3>* plan_pos,
                       std::vector<Vec3>* plan_vel) = 0;
};

}  // namespace swarmpc
