// Writes a synthetic run directory (no flight): N drones swapping across a circle for DURATION
// seconds at 10 Hz, with predicted horizons, tick timings and two obstacles, then its report.
// For the report's size and frame-rate checks at swarm scale.
// Usage: report_synthetic_run DIR [N=32] [DURATION=60] [--html-only]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/io/run_output.h"
#include "swarmpc/report/report.h"

namespace {

constexpr double kPi = 3.14159265358979323846;

// Smooth 0 → 1 over [0, 1] (quintic, zero velocity and acceleration at both ends).
double Ease(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10 - 15 * s + 6 * s * s);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DIR [N=32] [DURATION=60]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const int n = argc > 2 ? std::atoi(argv[2]) : 32;
  const double duration = argc > 3 ? std::atof(argv[3]) : 60.0;
  const double dt = 0.1, radius = 8.0;
  const int horizon = 20;

  swarmpc::Scenario scenario;
  scenario.name = std::string("synthetic-swap-") + std::to_string(n);
  scenario.description = "Synthetic circle swap (no flight) for report size and frame-rate tests";
  scenario.source = "synthetic";
  scenario.duration = duration;
  scenario.vehicle = swarmpc::FireflyParams();
  scenario.vehicle.body_radius = 0.2;
  scenario.controller.dt = dt;
  scenario.controller.horizon = horizon;
  scenario.world.bounds_min = swarmpc::Vec3(-12, -12, 0);
  scenario.world.bounds_max = swarmpc::Vec3(12, 12, 6);
  for (const swarmpc::Vec3& c : {swarmpc::Vec3(10.5, 0, 1.5), swarmpc::Vec3(-10.5, 3, 1.5)}) {
    swarmpc::ObstacleSpec o;
    o.kind = swarmpc::ObstacleSpec::Kind::kBox;
    o.shape = swarmpc::Polytope::Box(c, swarmpc::Vec3(1, 2, 3), 0.3);
    scenario.world.obstacles.push_back(o);
  }
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    swarmpc::AgentSpec agent;
    agent.name = std::string("d") + std::to_string(i);
    agent.start = swarmpc::Vec3(radius * std::cos(a), radius * std::sin(a), 2.0 + 0.5 * (i % 3));
    agent.goal = swarmpc::Vec3(-agent.start.x(), -agent.start.y(), agent.start.z());
    scenario.agents.push_back(agent);
  }

  const int ticks = static_cast<int>(std::ceil(duration / dt - 1e-9));
  const double travel = std::min(duration, 40.0);
  // Position of drone i at time t: a swirl around the centre so that paths do not all cross.
  auto position = [&](int i, double t) {
    const swarmpc::AgentSpec& a = scenario.agents[i];
    const double s = Ease(t / travel);
    const double angle = std::atan2(a.start.y(), a.start.x()) + kPi * s;
    const double r = radius * (1 - 0.6 * std::sin(kPi * s));
    return swarmpc::Vec3(r * std::cos(angle), r * std::sin(angle),
                         a.start.z() + 0.8 * std::sin(kPi * s) * std::sin(i));
  };
  swarmpc::RunResult result;
  const int rotors = static_cast<int>(scenario.vehicle.rotors.size());
  std::vector<double> solve_all;
  for (int k = 0; k < ticks; ++k) {
    const double t = k * dt;
    swarmpc::TickRecord tick;
    tick.time = t;
    for (int i = 0; i < n; ++i) {
      swarmpc::TrajectorySample s;
      s.time = t;
      s.agent = i;
      const swarmpc::Vec3 p = position(i, t), v = (position(i, t + 1e-3) - p) / 1e-3;
      s.truth.head<3>() = p;
      s.truth.segment<3>(swarmpc::kVx) = v;
      s.truth[swarmpc::kYaw] = 0.0;
      s.measured = s.truth;
      s.command = swarmpc::Input(scenario.vehicle.hover_thrust(), 0, 0, 0);
      for (int r = 0; r < rotors; ++r) {
        s.rotor_speeds.push_back(
            std::min(scenario.vehicle.max_rotor_speed,
                     560.0 + 300.0 * v.norm() * (0.5 + 0.5 * std::sin(r + i))));
      }
      for (int h = 1; h <= horizon; ++h) s.predicted_positions.push_back(position(i, t + h * dt));
      result.trajectory.push_back(std::move(s));
      const double ms = 2.0 + 1.5 * std::sin(0.37 * k + i) * std::sin(0.37 * k + i);
      tick.solve_ms.push_back(ms);
      solve_all.push_back(ms);
    }
    tick.step_wall_ms = 0;
    for (double ms : tick.solve_ms) tick.step_wall_ms += ms;
    result.ticks.push_back(std::move(tick));
  }
  swarmpc::RunMetrics& m = result.metrics;
  m.scenario = scenario.name;
  m.controller = "synthetic";
  m.agents = n;
  m.sim_time_s = ticks * dt;
  m.controller_ticks = ticks;
  m.reached = n;
  m.all_reached = true;
  m.makespan_s = travel;
  m.solve_time_ms = swarmpc::SampleStats::Of(solve_all);
  for (int i = 0; i < n; ++i) {
    m.agent_outcomes.push_back({scenario.agents[i].name, true, travel, 0.0});
  }
  swarmpc::WriteRunOutputs(dir, scenario, result);
  swarmpc::ReportOptions options;
  if (argc > 4 && std::string(argv[4]) == "--html-only") options.figures = options.mcap = false;
  const swarmpc::ReportFiles files = swarmpc::RegenerateReport(dir, options);
  std::printf("%s: %d drones, %d ticks; report.html %ld bytes, run.mcap %ld messages\n",
              dir.c_str(), n, ticks, files.html_bytes, files.mcap_summary.messages);
  return 0;
}
