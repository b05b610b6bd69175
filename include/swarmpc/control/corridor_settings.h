// Settings of the safe-corridor MPC (`corridor-mpc`, docs/corridor.md) as a scenario gives them.
#pragma once

namespace swarmpc {

/// Settings of the safe-corridor MPC (type `corridor-mpc`, docs/corridor.md). Two drones keep
/// their centres out of the downwash ellipsoid {d : d_x² + d_y² + (d_z / z_scale)² < R²},
/// R = 2 body radius + `agent_margin`; a drone keeps its centre at least body radius +
/// `obstacle_margin` from every polytope. Negative margins and a `z_scale` of 0 mean "derived
/// from the vehicle" (`CorridorSpec::ForVehicle`).
struct CorridorSpec {
  double agent_margin = -1.0;     ///< [m] ≥ 0 added to the two body radii; < 0: derived
  double z_scale = 0.0;           ///< ≥ 1, vertical stretch of the ellipsoid; 0: derived
  double obstacle_margin = -1.0;  ///< [m] ≥ 0; < 0: derived
  double sensing_radius = 10.0;   ///< [m] > 0; drones farther away are not seen
  int max_neighbors = 10;         ///< K ≥ 1 neighbours per drone problem
  int max_obstacles = 6;          ///< polytopes per drone problem, the nearest within reach
  /// Exact-penalty weight [1/m] on a corridor row's violation: large enough that a plan inside
  /// all corridors is the solution whenever one exists; the violation only absorbs what the
  /// tracking error and noise make infeasible.
  double penalty = 1e5;
  /// Deadlock breaking: both planes of a pair turned by this angle [rad] about the vertical,
  /// so that both drones of a head-on pair pass to their right. 0 ≤ bias < 0.5.
  double right_hand_bias = 0.1;
  double planner_resolution = 0.25;  ///< [m] > 0, cell of the global path planner's grid
};

}  // namespace swarmpc
