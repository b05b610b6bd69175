// Runs a scenario in closed loop: world → sensing → controller → plant, and measures it.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/scenario/scenario.h"
#include "swarmpc/sim/safety_monitor.h"

namespace swarmpc {

/// Summary statistics of a sample (all zero for an empty sample); nearest-rank percentiles.
struct SampleStats {
  double mean = 0, std = 0, p50 = 0, p95 = 0, p99 = 0, max = 0;
  long count = 0;
  static SampleStats Of(std::vector<double> values);
};

/// One row of the trajectory log: one agent at one control tick.
struct TrajectorySample {
  double time = 0.0;
  int agent = 0;
  State measured = State::Zero();
  State truth = State::Zero();
  Input command = Input::Zero();
  std::vector<double> rotor_speeds;
  bool fallback = false;
  /// The controller's predicted positions x_1..x_T [m] made at `time` (x_k is the prediction
  /// for `time` + k·dt); empty when the controller gave none (e.g. on fallback).
  std::vector<Vec3> predicted_positions;
};

/// One row of the moving-obstacle log: one moving obstacle (`WorldSpec::moving_obstacles`) at
/// one control tick, its true motion (what the drones perceive is this plus their noise).
struct MovingObstacleSample {
  double time = 0.0;             ///< simulated time at the start of the tick [s]
  int obstacle = 0;              ///< index into `WorldSpec::moving_obstacles`
  Vec3 position = Vec3::Zero();  ///< true position of its reference point, world frame [m]
  Vec3 velocity = Vec3::Zero();  ///< true velocity, world frame [m/s]
};

/// Timing of one control tick (recorded with the trajectory).
struct TickRecord {
  double time = 0.0;             ///< simulated time at the start of the tick [s]
  double step_wall_ms = 0.0;     ///< wall time of the whole tick (all drones) [ms]
  std::vector<double> solve_ms;  ///< each optimisation solved during the tick [ms]
  int solver_failures = 0;       ///< failed solves and refused commands this tick
};

struct AgentOutcome {
  std::string name;
  bool reached = false;                ///< within goal tolerance at the end of the run
  std::optional<double> arrival_time;  ///< start of the final stay inside the tolerance [s]
  double final_distance = 0.0;         ///< to the goal at the end [m]
};

/// What a run measured (the fields of metrics.json).
struct RunMetrics {
  std::string scenario;
  std::string controller;
  int agents = 0;
  std::uint64_t seed = 0;
  double sim_time_s = 0.0;
  bool all_reached = false;
  int reached = 0;
  std::optional<double> makespan_s;  ///< max arrival time, when all reached
  int collisions = 0;
  std::vector<CollisionEvent> collision_events;
  std::optional<double> min_agent_clearance_m;
  std::optional<double> min_obstacle_clearance_m;
  int solver_failures = 0;
  int controller_ticks = 0;
  SampleStats solve_time_ms;  ///< per optimisation solved
  SampleStats step_wall_ms;   ///< per control tick (all drones)
  long saturated_commands = 0;
  double wall_time_s = 0.0;
  std::vector<AgentOutcome> agent_outcomes;
  /// The run was asked to stop (`RunOptions::stop_requested`) before its end: the metrics
  /// cover the `sim_time_s` flown.
  bool interrupted = false;
};

struct RunResult {
  RunMetrics metrics;
  std::vector<TrajectorySample> trajectory;
  std::vector<TickRecord> ticks;  ///< one per control tick when the trajectory is recorded
  /// One per moving obstacle per control tick when the trajectory is recorded, ordered by tick
  /// then obstacle; empty without moving obstacles.
  std::vector<MovingObstacleSample> moving_obstacles;
};

struct RunOptions {
  /// Metrics only: no trajectory, no callbacks.
  static RunOptions MetricsOnly() {
    RunOptions o;
    o.record_trajectory = false;
    return o;
  }
  bool record_trajectory = true;
  /// Called after each control tick with (simulated time, duration); may be empty.
  std::function<void(double, double)> progress;
  /// Polled after each control tick: true ends the run there (`RunMetrics::interrupted`). May
  /// be empty; called from the thread that runs the scenario.
  std::function<bool()> stop_requested;
  /// Builds the controller instead of `MakeController` (the distributed simulator's remote
  /// controller, docs/distributed.md); may be empty.
  std::function<std::unique_ptr<SwarmController>(const Scenario&)> make_controller;
  /// Called before each control tick's `Compute` with (tick, time, the moving obstacles' true
  /// motion): the distributed simulator publishes that as the drones' sensor data. May be
  /// empty.
  std::function<void(long, double, const std::vector<PerceivedMotion>&)> before_control;
};

/// A run stopped because a number that must be finite was not: a drone's true state after a
/// physics step (the plant diverged: parameters the physics step does not resolve), its
/// measured state, or the command its controller gave. Nothing after it can be trusted, so the
/// run ends there instead of reporting a flight whose clearances are NaN comparisons.
class RunDiverged : public std::runtime_error {
 public:
  RunDiverged(double time, int agent, const std::string& agent_name, const std::string& what);
  double time() const { return time_; }  ///< simulated time [s]
  int agent() const { return agent_; }   ///< the first drone found, by index
 private:
  double time_;
  int agent_;
};

/// Runs `scenario` with the controller it names. Throws std::invalid_argument when the
/// controller cannot be built and RunDiverged when a state or command stops being finite;
/// everything else in the loop is reported in the metrics.
RunResult RunScenario(const Scenario& scenario, const RunOptions& options = {});

}  // namespace swarmpc
