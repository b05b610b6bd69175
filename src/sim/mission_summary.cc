#include "swarmpc/sim/mission_summary.h"

#include <algorithm>
#include <vector>

namespace swarmpc {

double StraightLineMakespanBound(const Scenario& scenario) {
  const Vec3& limit = scenario.controller.limits.velocity;
  double bound = 0.0;
  for (const AgentSpec& a : scenario.agents) {
    const Vec3 d = (a.goal - a.start).cwiseAbs();
    bound = std::max(bound, d.cwiseQuotient(limit).maxCoeff());
  }
  return bound;
}

double DeadlockTime(const Scenario& scenario, const RunResult& result,
                    const StallCriterion& criterion, int* agents) {
  if (agents != nullptr) *agents = 0;
  const int n = static_cast<int>(scenario.agents.size());
  if (n == 0 || result.trajectory.empty()) return 0.0;
  const int ticks = static_cast<int>(result.trajectory.size()) / n;
  const double dt = scenario.controller.dt;
  std::vector<unsigned char> deadlocked(static_cast<size_t>(ticks), 0);
  int stuck_agents = 0;
  for (int i = 0; i < n; ++i) {
    bool had_deadlock = false;
    int run_start = 0;  // first tick of the current stall
    for (int t = 0; t <= ticks; ++t) {
      bool stalled = false;
      if (t < ticks) {
        const TrajectorySample& s = result.trajectory[static_cast<size_t>(t) * n + i];
        const double to_goal = (Position(s.truth) - scenario.agents[i].goal).norm();
        stalled = to_goal > scenario.goal_tolerance && Velocity(s.truth).norm() < criterion.speed;
      }
      if (stalled) continue;
      if ((t - run_start) * dt > criterion.min_duration) {
        had_deadlock = true;
        std::fill(deadlocked.begin() + run_start, deadlocked.begin() + t, 1);
      }
      run_start = t + 1;
    }
    if (had_deadlock) ++stuck_agents;
  }
  if (agents != nullptr) *agents = stuck_agents;
  return dt * static_cast<double>(std::count(deadlocked.begin(), deadlocked.end(), 1));
}

MissionSummary SummarizeMission(const Scenario& scenario, const RunResult& result,
                                const StallCriterion& criterion) {
  const RunMetrics& m = result.metrics;
  MissionSummary s;
  s.name = m.scenario;
  s.controller = m.controller;
  s.agents = m.agents;
  s.reached = m.reached;
  s.all_reached = m.all_reached;
  for (const CollisionEvent& e : m.collision_events) {
    ++(e.with_obstacle ? s.obstacle_collisions : s.agent_collisions);
  }
  s.makespan_s = m.makespan_s;
  s.lower_bound_s = StraightLineMakespanBound(scenario);
  if (m.makespan_s && s.lower_bound_s > 0) s.makespan_ratio = *m.makespan_s / s.lower_bound_s;
  s.min_agent_clearance_m = m.min_agent_clearance_m;
  s.min_obstacle_clearance_m = m.min_obstacle_clearance_m;
  s.step_ms = m.solve_time_ms;
  s.deadlock_s = DeadlockTime(scenario, result, criterion, &s.deadlocked_agents);
  s.solver_failures = m.solver_failures;
  s.sim_time_s = m.sim_time_s;
  s.wall_time_s = m.wall_time_s;
  return s;
}

}  // namespace swarmpc
