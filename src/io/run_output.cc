#include "swarmpc/io/run_output.h"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "swarmpc/io/run_record.h"

namespace swarmpc {
namespace {

using nlohmann::json;

json OptionalNumber(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json StatsJson(const SampleStats& s) {
  return {{"mean", s.mean}, {"std", s.std}, {"p50", s.p50},
          {"p95", s.p95},   {"max", s.max}, {"count", s.count}};
}

}  // namespace

std::string MetricsToJson(const RunMetrics& m) {
  json j;
  j["scenario"] = m.scenario;
  j["controller"] = m.controller;
  j["agents"] = m.agents;
  j["seed"] = m.seed;
  j["sim_time_s"] = m.sim_time_s;
  j["interrupted"] = m.interrupted;
  j["all_reached"] = m.all_reached;
  j["reached"] = m.reached;
  j["makespan_s"] = OptionalNumber(m.makespan_s);
  j["collisions"] = m.collisions;
  j["min_agent_clearance_m"] = OptionalNumber(m.min_agent_clearance_m);
  j["min_obstacle_clearance_m"] = OptionalNumber(m.min_obstacle_clearance_m);
  j["solver_failures"] = m.solver_failures;
  j["controller_ticks"] = m.controller_ticks;
  j["solve_time_ms"] = StatsJson(m.solve_time_ms);
  j["step_wall_ms"] = StatsJson(m.step_wall_ms);
  j["saturated_commands"] = m.saturated_commands;
  j["wall_time_s"] = m.wall_time_s;
  j["real_time_factor"] = m.wall_time_s > 0 ? m.sim_time_s / m.wall_time_s : 0.0;
  json events = json::array();
  for (const CollisionEvent& e : m.collision_events) {
    events.push_back(
        {{"time_s", e.time},
         {"agent", m.agent_outcomes.at(e.agent).name},
         {"with", e.moving ? "moving_obstacle" : (e.with_obstacle ? "obstacle" : "agent")},
         {"other", e.with_obstacle ? json(e.other) : json(m.agent_outcomes.at(e.other).name)},
         {"depth_m", e.depth}});
  }
  j["collision_events"] = events;
  json agents = json::array();
  for (const AgentOutcome& a : m.agent_outcomes) {
    agents.push_back({{"name", a.name},
                      {"reached", a.reached},
                      {"arrival_time_s", OptionalNumber(a.arrival_time)},
                      {"final_distance_m", a.final_distance}});
  }
  j["agent_results"] = agents;
  return j.dump(2) + "\n";
}

void WriteTrajectoryCsv(const std::string& path, const Scenario& scenario,
                        const std::vector<TrajectorySample>& trajectory) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  static const char* kStateNames[kNx] = {"x",    "y",     "z",   "vx", "vy", "vz",
                                         "roll", "pitch", "yaw", "p",  "q",  "r"};
  out << "time,agent";
  for (const char* prefix : {"meas_", "true_"}) {
    for (const char* s : kStateNames) out << ',' << prefix << s;
  }
  out << ",cmd_thrust,cmd_mx,cmd_my,cmd_mz";
  const size_t rotors = scenario.vehicle.rotors.size();
  for (size_t r = 0; r < rotors; ++r) out << ",rotor" << r;
  out << ",fallback\n";
  out.precision(9);
  for (const TrajectorySample& s : trajectory) {
    out << s.time << ',' << scenario.agents[s.agent].name;
    for (int i = 0; i < kNx; ++i) out << ',' << s.measured[i];
    for (int i = 0; i < kNx; ++i) out << ',' << s.truth[i];
    for (int i = 0; i < kNu; ++i) out << ',' << s.command[i];
    for (size_t r = 0; r < rotors; ++r) {
      out << ',' << (r < s.rotor_speeds.size() ? s.rotor_speeds[r] : 0.0);
    }
    out << ',' << (s.fallback ? 1 : 0) << '\n';
  }
  if (!out) throw std::runtime_error("error writing " + path);
}

void WriteRunOutputs(const std::string& directory, const Scenario& scenario,
                     const RunResult& result) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) throw std::runtime_error("cannot create " + directory + ": " + ec.message());
  const std::string metrics_path = (std::filesystem::path(directory) / "metrics.json").string();
  std::ofstream metrics(metrics_path);
  if (!metrics) throw std::runtime_error("cannot write " + metrics_path);
  metrics << MetricsToJson(result.metrics);
  if (!metrics) throw std::runtime_error("error writing " + metrics_path);
  WriteTrajectoryCsv((std::filesystem::path(directory) / "trajectory.csv").string(), scenario,
                     result.trajectory);
  const RunRecord record = MakeRunRecord(scenario, result);
  WriteRunJson((std::filesystem::path(directory) / "run.json").string(), record);
  WritePredictionsCsv((std::filesystem::path(directory) / "predictions.csv").string(), record);
  const std::filesystem::path moving = std::filesystem::path(directory) / "moving_obstacles.csv";
  if (!scenario.world.moving_obstacles.empty()) {
    WriteMovingObstaclesCsv(moving.string(), record);
  } else {
    std::filesystem::remove(moving, ec);  // a stale one from an earlier run in `directory`
  }
}

}  // namespace swarmpc
