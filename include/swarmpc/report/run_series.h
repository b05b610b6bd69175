// Time series a report plots, derived once from a run record: positions, speeds, clearances,
// rotor saturation and solve times per control tick.
#pragma once

#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/io/run_record.h"

namespace swarmpc {

/// Per-tick series of a run. Per-agent arrays are indexed [tick * num_agents + agent].
/// Clearances are evaluated at the control ticks on the true positions (the safety monitor's
/// metrics.json minima are taken at every physics step, so they can be slightly smaller).
struct RunSeries {
  int num_agents = 0;
  int num_ticks = 0;
  std::vector<double> time;              ///< [s] at the start of each tick
  std::vector<Vec3> position;            ///< true position [m], per agent
  std::vector<double> speed;             ///< true speed ‖v‖ [m/s], per agent
  std::vector<double> rotor_fraction;    ///< fastest rotor setpoint / Ω_max, per agent
  std::vector<unsigned char> saturated;  ///< 1 when a rotor setpoint sits at a limit, per agent
  std::vector<unsigned char> fallback;   ///< 1 when the controller's fallback flew, per agent
  /// Smallest surface distance between two drones' safety shapes (bounding spheres for
  /// non-spherical shapes) [m]; NaN with one drone. Negative = overlap.
  std::vector<double> min_agent_clearance;
  /// Smallest distance from a drone's safety shape (bounding sphere) to an obstacle [m];
  /// NaN without obstacles.
  std::vector<double> min_obstacle_clearance;
  std::vector<int> saturated_count;  ///< drones with a saturated rotor, per tick
  std::vector<double> step_wall_ms;  ///< wall time of the tick [ms] (0 when not recorded)
  std::vector<double> solve_ms_max;  ///< slowest solve of the tick [ms]
  std::vector<double> solve_ms_all;  ///< every solve of the run [ms]

  const Vec3& Position(int tick, int agent) const { return position[tick * num_agents + agent]; }
};

/// Derives the series. Throws std::runtime_error when the samples are not one per agent per
/// tick in tick-major order.
RunSeries ComputeRunSeries(const RunRecord& record);

}  // namespace swarmpc
