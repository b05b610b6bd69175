// The classic baseline: pure ORCA velocities (van den Berg et al. 2011) flown by a low-level
// velocity tracker.
#pragma once

#include <memory>

#include "swarmpc/control/controller.h"
#include "swarmpc/control/orca_mpc.h"

namespace swarmpc {

/// Controller type `orca`. Every control step, for every drone independently and in parallel:
///  1. the preferred velocity points at the target (`PathFollower`) with speed
///     min(v_max, distance / `kArrivalTime`), v_max = the smallest velocity limit;
///  2. one ORCA half-space per neighbour (the K nearest within the sensing radius, their
///     broadcast states, horizon τ, reciprocal ½u, the right-hand bias), and one per polytope
///     within reach: n·v ≥ (d_min − dist)/τ along the separating normal n — the drone may not
///     close on the face faster than it reaches d_min in τ;
///  3. the new velocity: the closest to the preferred one inside all half-spaces and the speed
///     ball, least violation when empty (`SolveOrcaVelocity`);
///  4. the velocity tracker: the hover LQR of the tracking MPC's model and weights with the
///     reference state (measured position, new velocity, level, zero rates), clipped to the
///     input limits.
/// Uses the same `OrcaMpcOptions` as `orca-mpc` (its horizon and QP settings are unused).
/// Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeOrcaVelocityController(const ControllerSetup& setup,
                                                            const OrcaMpcOptions& options);
/// Drone `agent`'s `orca` controller for the distributed mode (the same per-drone steps 1-4,
/// the others' states as this drone received their broadcasts; one thread).
std::unique_ptr<DroneController> MakeOrcaVelocityDroneController(const ControllerSetup& setup,
                                                                 const OrcaMpcOptions& options,
                                                                 int agent);

/// Seconds a drone takes to reach its target at the preferred speed when closer than
/// v_max · kArrivalTime (slows it down on arrival).
inline constexpr double kOrcaArrivalTime = 1.5;

}  // namespace swarmpc
