// One row of a mission benchmark (`swarmpc bench missions`): what a run reached, how safely, how
// close to the straight-line lower bound, how long drones were stuck, and the controller's
// per-drone step times.
#pragma once

#include <optional>
#include <string>

#include "swarmpc/scenario/scenario.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {

/// When a drone counts as stuck: outside its goal tolerance and slower than `speed` for longer
/// than `min_duration`.
struct StallCriterion {
  double speed = 0.05;        ///< [m/s], on the true speed ‖v‖ at each control tick
  double min_duration = 2.0;  ///< [s]; shorter stops (take-off, a dodge) are not deadlocks
};

/// The summary of one flown mission.
struct MissionSummary {
  std::string name;
  std::string controller;
  int agents = 0;
  int reached = 0;
  bool all_reached = false;
  int agent_collisions = 0;     ///< drone–drone collision events
  int obstacle_collisions = 0;  ///< drone–obstacle events (static and moving obstacles)
  std::optional<double> makespan_s;
  double lower_bound_s = 0.0;  ///< `StraightLineMakespanBound`
  /// makespan / lower bound; nullopt when not all reached or the bound is 0.
  std::optional<double> makespan_ratio;
  std::optional<double> min_agent_clearance_m;
  std::optional<double> min_obstacle_clearance_m;
  /// The controller's solve times [ms] (`RunMetrics::solve_time_ms`): one per drone per tick for
  /// the per-drone controllers (their whole step), one per tick for the centralised ones.
  SampleStats step_ms;
  double deadlock_s = 0.0;  ///< `DeadlockTime`
  int deadlocked_agents = 0;
  int solver_failures = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
};

/// Lower bound on the makespan [s]: max over drones i of max over axes k of |goal_ik − start_ik|
/// / v_k, with v = `controller.limits.velocity` (the per-axis velocity limit): the time to cover
/// each drone's displacement with every axis at most at its limit, ignoring acceleration. 0
/// without drones.
double StraightLineMakespanBound(const Scenario& scenario);

/// Stall time of a run at control-tick resolution. Drone i is stalled at tick t when it is
/// outside the goal tolerance and its true speed is below `criterion.speed`; a stall is a
/// maximal run of consecutive stalled ticks, lasting (ticks × dt). Stalls longer than
/// `criterion.min_duration` are deadlocks. Returns the total time [s] during which at least one
/// drone is in a deadlock (the union over drones: two drones stuck together count once), and in
/// `agents` (when not null) how many drones had one. Needs the recorded trajectory (one sample per
/// drone per tick, tick-major, as `RunScenario` records it); 0 without one.
double DeadlockTime(const Scenario& scenario, const RunResult& result,
                    const StallCriterion& criterion = {}, int* agents = nullptr);

/// The summary of `result`, a run of `scenario`.
MissionSummary SummarizeMission(const Scenario& scenario, const RunResult& result,
                                const StallCriterion& criterion = {});

}  // namespace swarmpc
