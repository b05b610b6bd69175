// Settings of the decentralised ORCA controllers as a scenario gives them (docs/orca.md).
#pragma once

namespace swarmpc {

/// Settings of the decentralised ORCA controllers (types `orca-mpc`, `orca`; thesis ch. 4,
/// docs/orca.md). Every drone is a sphere of radius body radius + `agent_margin` / 2 for its
/// neighbours, stretched by `z_scale` vertically (the downwash ellipsoid): two drones keep
/// their centres out of {d : d_x² + d_y² + (d_z / z_scale)² < R²}, R = 2 body radius +
/// agent_margin.
struct OrcaSpec {
  double tau = 2.0;      ///< ORCA time horizon τ [s] > 0 (step l of the MPC uses τ − l·dt)
  double tau_min = 0.5;  ///< floor of τ − l·dt [s], 0 < tau_min ≤ tau
  double agent_margin = 0.4;     ///< [m] ≥ 0, added to the two body radii
  double z_scale = 1.5;          ///< ≥ 1; vertical stretch of the collision ellipsoid
  double sensing_radius = 10.0;  ///< [m] > 0; neighbours farther away are not seen
  int max_neighbors = 10;  ///< K ≥ 1; only the K nearest sensed neighbours constrain a drone
  /// Drones broadcast their predicted plans; neighbours use them instead of constant-velocity
  /// predictions (Algorithm 2 with communication).
  bool share_plans = false;
  /// Penalty ½ w₂ s² + w₁ s on an ORCA violation s [m/s] (soft constraints, both ≥ 0, not both
  /// 0): keeps the QP feasible when plant mismatch or noise causes slight overlap.
  double slack_l2 = 1e4, slack_l1 = 1e3;
  double obstacle_margin = 0.2;  ///< [m] ≥ 0; d_min to polytopes = body radius + margin
  /// Polytopes whose half-spaces enter one drone's QP: the nearest ones within reach, ≤ this.
  int max_obstacles = 6;
  /// Deadlock breaking: every ORCA normal is turned by this angle [rad] about the vertical
  /// (counter-clockwise seen from above), so that both drones of a pair dodge to their right.
  /// 0 ≤ bias < 0.5; 0 disables it.
  double right_hand_bias = 0.1;
  double planner_resolution = 0.25;  ///< [m] > 0, cell of the global path planner's grid
};

}  // namespace swarmpc
