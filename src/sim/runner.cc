#include "swarmpc/sim/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/sim/simulator.h"

namespace swarmpc {

SampleStats SampleStats::Of(std::vector<double> values) {
  SampleStats s;
  s.count = static_cast<long>(values.size());
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  double sum = 0, sum_sq = 0;
  for (double v : values) sum += v;
  s.mean = sum / values.size();
  for (double v : values) sum_sq += (v - s.mean) * (v - s.mean);
  s.std = values.size() > 1 ? std::sqrt(sum_sq / (values.size() - 1)) : 0.0;
  // Nearest-rank percentiles.
  auto rank = [&](double p) {
    const auto idx = static_cast<size_t>(std::ceil(p * values.size())) - 1;
    return values[std::min(idx, values.size() - 1)];
  };
  s.p50 = rank(0.50);
  s.p95 = rank(0.95);
  s.p99 = rank(0.99);
  s.max = values.back();
  return s;
}

namespace {

std::string DivergedMessage(double time, const std::string& agent_name, const std::string& what) {
  char head[96];
  std::snprintf(head, sizeof(head), "diverged at t = %.3f s (drone ", time);
  return head + agent_name + "): " + what;
}

/// Every drone has been within tolerance of its goal for at least `stay` [s] at `now`. O(n).
bool AllStayed(const std::vector<std::optional<double>>& entered, double now, double stay) {
  return std::all_of(entered.begin(), entered.end(), [&](const std::optional<double>& since) {
    return since && now - *since >= stay - 1e-9;
  });
}

}  // namespace

RunDiverged::RunDiverged(double time, int agent, const std::string& agent_name,
                         const std::string& what)
    : std::runtime_error(DivergedMessage(time, agent_name, what)), time_(time), agent_(agent) {}

RunResult RunScenario(const Scenario& scenario, const RunOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto wall_start = Clock::now();

  std::unique_ptr<SwarmController> controller =
      options.make_controller ? options.make_controller(scenario) : MakeController(scenario);
  if (!controller) throw std::invalid_argument("RunScenario: no controller was built");
  Simulator sim(scenario);
  const int n = sim.num_agents();
  // The parser keeps both within int (CheckRunLength); a hand-built scenario is checked here.
  const double steps = std::round(scenario.controller.dt * scenario.simulation.rate);
  const double tick_count = std::ceil(scenario.duration / scenario.controller.dt - 1e-9);
  if (!(steps >= 1 && steps <= 1e6 && tick_count >= 1 && tick_count <= 1e7)) {
    throw std::invalid_argument("RunScenario: duration, dt and rate give " +
                                std::to_string(tick_count) + " ticks of " + std::to_string(steps) +
                                " physics steps (1 .. 1e7 ticks of 1 .. 1e6 steps)");
  }
  const int steps_per_tick = static_cast<int>(steps);
  const int ticks = static_cast<int>(tick_count);
  const auto diverged = [&](int i, const std::string& what) {
    return RunDiverged(sim.time(), i, scenario.agents[static_cast<size_t>(i)].name, what);
  };

  RunResult result;
  RunMetrics& m = result.metrics;
  m.scenario = scenario.name;
  m.controller = controller->name();
  m.agents = n;
  m.seed = scenario.simulation.seed;

  SwarmObservation observation;
  observation.agents.resize(n);
  observation.perception = PerceptionFor(scenario);
  std::vector<PerceivedMotion> broadcast(static_cast<size_t>(n)), moving_truth;
  for (int i = 0; i < n; ++i) observation.agents[i].goal = scenario.agents[i].goal;
  std::vector<AgentCommand> commands;
  std::vector<double> solve_ms, step_ms;
  std::vector<std::optional<double>> entered(n);  // start of the current stay in tolerance

  auto update_arrivals = [&]() {
    for (int i = 0; i < n; ++i) {
      const double d = (sim.truth(i).position - scenario.agents[i].goal).norm();
      if (d <= scenario.goal_tolerance) {
        if (!entered[i]) entered[i] = sim.time();
      } else {
        entered[i].reset();
      }
    }
  };
  update_arrivals();

  for (int tick = 0; tick < ticks; ++tick) {
    observation.time = sim.time();
    for (int i = 0; i < n; ++i) {
      observation.agents[i].state = sim.Measure(i);
      if (!observation.agents[i].state.allFinite())
        throw diverged(i, "its measured state is not finite");
      broadcast[static_cast<size_t>(i)] = {Position(observation.agents[i].state),
                                           Velocity(observation.agents[i].state)};
    }
    const MovingObstacleField& movers = sim.moving_obstacles();
    moving_truth.resize(static_cast<size_t>(movers.size()));
    for (int m = 0; m < movers.size(); ++m) {
      moving_truth[static_cast<size_t>(m)] = {movers.position(m), movers.velocity(m)};
      if (options.record_trajectory) {
        result.moving_obstacles.push_back(
            {observation.time, m, movers.position(m), movers.velocity(m)});
      }
    }
    observation.perception.BeginTick(tick, broadcast, moving_truth);
    if (options.before_control) options.before_control(tick, observation.time, moving_truth);
    ControlStepStats stats;
    const auto tick_start = Clock::now();
    controller->Compute(observation, &commands, &stats);
    const double tick_wall = std::chrono::duration<double>(Clock::now() - tick_start).count();
    step_ms.push_back(1e3 * (stats.wall_time_s > 0 ? stats.wall_time_s : tick_wall));
    for (double t : stats.solve_times_s) solve_ms.push_back(1e3 * t);
    m.solver_failures += stats.solver_failures;
    const int failures_before = m.solver_failures - stats.solver_failures;

    for (int i = 0; i < n; ++i) {
      const Input& wrench = commands[i].wrench;
      // Controllers fall back to finite commands themselves: a NaN here is a broken controller.
      if (!wrench.allFinite()) throw diverged(i, "its controller's command is not finite");
      sim.SetCommand(i, wrench);
      if (options.record_trajectory) {
        TrajectorySample sample;
        sample.time = sim.time();
        sample.agent = i;
        sample.measured = observation.agents[i].state;
        sample.truth = sim.TrueState(i);
        sample.command = wrench;
        const RotorVector& rotors = sim.rotor_setpoints(i);
        sample.rotor_speeds.assign(rotors.data(), rotors.data() + rotors.size());
        sample.fallback = commands[i].fallback;
        sample.predicted_positions = commands[i].predicted_positions;
        result.trajectory.push_back(std::move(sample));
      }
    }
    if (options.record_trajectory) {
      TickRecord record;
      record.time = observation.time;
      record.step_wall_ms = step_ms.back();
      for (double t : stats.solve_times_s) record.solve_ms.push_back(1e3 * t);
      record.solver_failures = m.solver_failures - failures_before;
      result.ticks.push_back(std::move(record));
    }
    // Advance one control period, tracking arrivals at physics resolution.
    for (int s = 0; s < steps_per_tick; ++s) {
      sim.Advance(1);
      // O(n) per physics step, beside the O(n) plant steps: the plant's own state, not the
      // Euler angles `TrueState` would convert it to.
      for (int i = 0; i < n; ++i) {
        if (!sim.truth(i).AllFinite()) {
          throw diverged(i,
                         "its simulated state is not finite (the physics step does not "
                         "resolve the vehicle: check motor_time_constant, inertia and "
                         "simulation.rate)");
        }
      }
      update_arrivals();
    }
    ++m.controller_ticks;
    if (options.progress) options.progress(sim.time(), scenario.duration);
    if (options.stop_requested && options.stop_requested()) {
      m.interrupted = true;
      break;
    }
    if (scenario.until_arrived_s && AllStayed(entered, sim.time(), *scenario.until_arrived_s)) {
      if (options.progress) options.progress(sim.time(), sim.time());  // done: 100 %
      break;
    }
  }

  m.sim_time_s = sim.time();
  m.reached = 0;
  double makespan = 0.0;
  for (int i = 0; i < n; ++i) {
    AgentOutcome outcome;
    outcome.name = scenario.agents[i].name;
    outcome.final_distance = (sim.truth(i).position - scenario.agents[i].goal).norm();
    outcome.reached = entered[i].has_value();
    outcome.arrival_time = entered[i];
    if (outcome.reached) {
      ++m.reached;
      makespan = std::max(makespan, *entered[i]);
    }
    m.agent_outcomes.push_back(outcome);
  }
  m.all_reached = (m.reached == n);
  if (m.all_reached) m.makespan_s = makespan;
  m.collision_events = sim.safety().collisions();
  m.collisions = static_cast<int>(m.collision_events.size());
  m.min_agent_clearance_m = sim.safety().min_agent_clearance();
  m.min_obstacle_clearance_m = sim.safety().min_obstacle_clearance();
  m.solve_time_ms = SampleStats::Of(std::move(solve_ms));
  m.step_wall_ms = SampleStats::Of(std::move(step_ms));
  m.saturated_commands = sim.saturated_commands();
  m.wall_time_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return result;
}

}  // namespace swarmpc
