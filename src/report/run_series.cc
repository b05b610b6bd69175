#include "swarmpc/report/run_series.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace swarmpc {

RunSeries ComputeRunSeries(const RunRecord& record) {
  RunSeries s;
  const int n = static_cast<int>(record.agents.size());
  s.num_agents = n;
  if (n == 0) return s;
  if (record.samples.size() % n != 0) {
    throw std::runtime_error("trajectory: " + std::to_string(record.samples.size()) +
                             " rows is not a multiple of " + std::to_string(n) + " agents");
  }
  const int ticks = static_cast<int>(record.samples.size() / n);
  s.num_ticks = ticks;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.time.resize(ticks);
  s.position.resize(static_cast<size_t>(ticks) * n);
  s.speed.resize(s.position.size());
  s.rotor_fraction.resize(s.position.size());
  s.saturated.resize(s.position.size());
  s.fallback.resize(s.position.size());
  s.min_agent_clearance.assign(ticks, nan);
  s.min_obstacle_clearance.assign(ticks, nan);
  s.saturated_count.assign(ticks, 0);
  s.step_wall_ms.assign(ticks, 0.0);
  s.solve_ms_max.assign(ticks, 0.0);

  std::vector<double> radius(n);
  for (int i = 0; i < n; ++i) radius[i] = record.agents[i].shape.BoundingRadius();
  const double max_speed = record.max_rotor_speed > 0 ? record.max_rotor_speed : 1.0;
  const double limit_tol = 1e-6 * max_speed;

  for (int k = 0; k < ticks; ++k) {
    for (int i = 0; i < n; ++i) {
      const TrajectorySample& sample = record.samples[static_cast<size_t>(k) * n + i];
      if (sample.agent != i) {
        throw std::runtime_error("trajectory: row " + std::to_string(k * n + i + 2) +
                                 " is not agent " + record.agents[i].name +
                                 " (rows must be tick-major, agents in order)");
      }
      if (i == 0) s.time[k] = sample.time;
      const size_t idx = static_cast<size_t>(k) * n + i;
      s.position[idx] = sample.truth.head<3>();
      s.speed[idx] = sample.truth.segment<3>(kVx).norm();
      double fastest = 0.0;
      bool at_limit = false;
      for (double w : sample.rotor_speeds) {
        fastest = std::max(fastest, w);
        if (w >= record.max_rotor_speed - limit_tol || w <= record.min_rotor_speed + limit_tol) {
          at_limit = true;
        }
      }
      s.rotor_fraction[idx] = fastest / max_speed;
      s.saturated[idx] = at_limit ? 1 : 0;
      s.fallback[idx] = sample.fallback ? 1 : 0;
      if (at_limit) ++s.saturated_count[k];
    }
    if (n > 1) {
      double best = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) {
        for (int j = i + 1; j < n; ++j) {
          best =
              std::min(best, (s.Position(k, i) - s.Position(k, j)).norm() - radius[i] - radius[j]);
        }
      }
      s.min_agent_clearance[k] = best;
    }
    if (!record.obstacles.empty()) {
      double best = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) {
        for (const Polytope& o : record.obstacles) {
          best = std::min(best, o.SignedDistance(s.Position(k, i)) - radius[i]);
        }
      }
      s.min_obstacle_clearance[k] = best;
    }
  }
  // Tick timing: matched by index (one TickRecord per tick when recorded).
  for (int k = 0; k < ticks && k < static_cast<int>(record.ticks.size()); ++k) {
    const TickRecord& t = record.ticks[k];
    s.step_wall_ms[k] = t.step_wall_ms;
    for (double ms : t.solve_ms) {
      s.solve_ms_max[k] = std::max(s.solve_ms_max[k], ms);
      s.solve_ms_all.push_back(ms);
    }
  }
  return s;
}

}  // namespace swarmpc
