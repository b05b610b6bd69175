// The `simulation:` and `agents:` sections of a scenario file (docs/scenario-format.md).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "scenario_sections.h"

namespace swarmpc::internal {
namespace {

/// Minimum physics rate [Hz] (mission §6 asks for ≥ 500 Hz in practice; 100 Hz is the floor).
constexpr double kMinPhysicsRate = 100.0;
/// Upper limit on the agents one generator may create (keeps the O(n²) checks cheap).
constexpr long long kMaxGeneratedAgents = 10000;

}  // namespace

// --- simulation ----------------------------------------------------------------------------------

SimulationSpec ParseSimulation(const Context& ctx, const MapReader& m) {
  m.Allow({"rate", "seed", "rotor_dynamics", "drag", "wind", "noise", "observation_noise",
           "communication"});
  SimulationSpec sim;
  if (const YAML::Node* rate = m.Find("rate")) {
    sim.rate = ctx.Number(*rate, m.Key("rate"));
    if (!(sim.rate >= kMinPhysicsRate)) {
      ctx.Fail(*rate, m.Key("rate"),
               "must be >= " + Num(kMinPhysicsRate) + " Hz, got " + Num(sim.rate));
    }
  }
  if (const YAML::Node* seed = m.Find("seed")) sim.seed = ctx.Unsigned(*seed, m.Key("seed"));
  m.Read("rotor_dynamics", &sim.rotor_dynamics);
  m.Read("drag", &sim.drag);
  if (const YAML::Node* wind_node = m.Find("wind")) {
    MapReader wind(ctx, *wind_node, m.Key("wind"));
    wind.Allow({"mean", "gust_sigma", "gust_time_constant"});
    wind.Read("mean", &sim.wind.mean);
    wind.Read("gust_sigma", &sim.wind.gust_sigma, Range::kNonNegative);
    wind.Read("gust_time_constant", &sim.wind.gust_time_constant, Range::kPositive);
  }
  if (const YAML::Node* noise_node = m.Find("noise")) {
    if (noise_node->IsScalar()) {
      const std::string preset = ctx.String(*noise_node, m.Key("noise"));
      if (preset == "realistic") {
        sim.noise = SensorNoiseSpec::Realistic();
      } else if (preset != "none") {
        ctx.Fail(*noise_node, m.Key("noise"),
                 "unknown noise preset '" + preset +
                     "'; known: realistic, none (or a map {position, velocity, attitude, rate, "
                     "position_bias})");
      }
    } else {
      MapReader noise(ctx, *noise_node, m.Key("noise"));
      noise.Allow({"position", "velocity", "attitude", "rate", "position_bias"});
      noise.Read("position", &sim.noise.position, Range::kNonNegative);
      noise.Read("velocity", &sim.noise.velocity, Range::kNonNegative);
      noise.Read("attitude", &sim.noise.attitude, Range::kNonNegative);
      noise.Read("rate", &sim.noise.rate, Range::kNonNegative);
      noise.Read("position_bias", &sim.noise.position_bias);
    }
  }
  if (const YAML::Node* obs_node = m.Find("observation_noise")) {
    MapReader obs(ctx, *obs_node, m.Key("observation_noise"));
    obs.Allow({"position", "velocity", "bias"});
    obs.Read("position", &sim.observation_noise.position, Range::kNonNegative);
    obs.Read("velocity", &sim.observation_noise.velocity, Range::kNonNegative);
    obs.Read("bias", &sim.observation_noise.bias);
  }
  if (const YAML::Node* comm_node = m.Find("communication")) {
    MapReader comm(ctx, *comm_node, m.Key("communication"));
    comm.Allow({"loss", "delay"});
    if (const YAML::Node* loss = comm.Find("loss")) {
      sim.communication.loss = ctx.Number(*loss, comm.Key("loss"));
      if (!(sim.communication.loss >= 0.0 && sim.communication.loss < 1.0)) {
        ctx.Fail(*loss, comm.Key("loss"),
                 "must be a probability in [0, 1), got " + Num(sim.communication.loss));
      }
    }
    comm.Read("delay", &sim.communication.delay, Range::kNonNegative);
    if (sim.communication.delay > 10.0) {
      ctx.Fail(*comm.Find("delay"), comm.Key("delay"),
               "must be <= 10 s, got " + Num(sim.communication.delay));
    }
  }
  return sim;
}

// --- agents --------------------------------------------------------------------------------------

/// Throws about `field` ("name", "start", "goal") of `agent`: at that key for an explicit
/// agent, at the generator entry (naming the generated agent) otherwise.
[[noreturn]] void FailAgent(const Context& ctx, const AgentEntry& agent, std::string_view field,
                            const std::string& message) {
  if (agent.generated) {
    ctx.Fail(agent.node, agent.key, "generated agent " + agent.spec.name + ": " + message);
  }
  const YAML::Node& node = field == "name"    ? agent.name_node
                           : field == "start" ? agent.start_node
                                              : agent.goal_node;
  ctx.Fail(node, ChildKey(agent.key, field), message);
}

const std::vector<std::string> kGeneratorKeys = {"formation", "count",  "radius", "center",
                                                 "swap",      "prefix", "phase"};

namespace {

void ParseGenerator(const Context& ctx, const MapReader& m, std::vector<AgentEntry>* agents) {
  m.Allow(kGeneratorKeys);
  const std::string formation = ctx.String(m.Get("formation"), m.Key("formation"));
  if (formation != "circle" && formation != "sphere") {
    ctx.Fail(m.Get("formation"), m.Key("formation"),
             "unknown formation '" + formation + "'; known: circle, sphere");
  }
  const long long count = ctx.Integer(m.Get("count"), m.Key("count"));
  if (count < 1 || count > kMaxGeneratedAgents) {
    ctx.Fail(m.Get("count"), m.Key("count"),
             "must be between 1 and " + std::to_string(kMaxGeneratedAgents) + ", got " +
                 std::to_string(count));
  }
  const double radius = ctx.Number(m.Get("radius"), m.Key("radius"), Range::kPositive);
  const Vec3 center = ctx.Vector<3>(m.Get("center"), m.Key("center"));
  std::string swap = "antipodal";
  m.Read("swap", &swap);
  if (swap != "antipodal") {
    ctx.Fail(m.Get("swap"), m.Key("swap"), "unknown swap '" + swap + "'; known: antipodal");
  }
  std::string prefix = "d";
  if (m.Has("prefix")) prefix = ctx.Name(m.Get("prefix"), m.Key("prefix"));
  double phase = 0.0;
  m.Read("phase", &phase);

  const double golden_angle = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (long long k = 0; k < count; ++k) {
    Vec3 direction;
    if (formation == "circle") {
      const double angle =
          phase + 2.0 * std::numbers::pi * static_cast<double>(k) / static_cast<double>(count);
      direction = Vec3(std::cos(angle), std::sin(angle), 0.0);
    } else {
      // Fibonacci lattice: equal-area bands in z, successive points a golden angle apart.
      const double z = 1.0 - 2.0 * (static_cast<double>(k) + 0.5) / static_cast<double>(count);
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      const double angle = phase + golden_angle * static_cast<double>(k);
      direction = Vec3(r * std::cos(angle), r * std::sin(angle), z);
    }
    AgentEntry agent;
    agent.spec.name = prefix + std::to_string(k + 1);
    agent.spec.start = center + radius * direction;
    agent.spec.goal = 2.0 * center - agent.spec.start;
    agent.key = m.key();
    agent.node.reset(m.node());
    agent.generated = true;
    agents->push_back(std::move(agent));
  }
}

}  // namespace

std::vector<AgentEntry> ParseAgents(const Context& ctx, const YAML::Node& node) {
  ctx.List(node, "agents", "agents or generators");
  if (node.size() == 0) ctx.Fail(node, "agents", "no agents: the list is empty");
  std::vector<AgentEntry> agents;
  std::size_t index = 0;
  for (const auto& item : node) {
    const std::string key = ItemKey("agents", index++);
    MapReader m(ctx, item, key, "an agent {name, start, goal} or a generator {formation, ...}");
    if (m.Has("formation")) {
      ParseGenerator(ctx, m, &agents);
      continue;
    }
    m.Allow({"name", "start", "goal", "yaw"}, "; or, for a generator: " + Join(kGeneratorKeys));
    AgentEntry agent;
    agent.key = key;
    // reset(), not operator=: assigning to a yaml-cpp Node writes through to what it refers to.
    agent.node.reset(item);
    agent.name_node.reset(m.Get("name"));
    agent.start_node.reset(m.Get("start"));
    agent.goal_node.reset(m.Get("goal"));
    agent.spec.name = ctx.Name(agent.name_node, m.Key("name"));
    agent.spec.start = ctx.Vector<3>(agent.start_node, m.Key("start"));
    agent.spec.goal = ctx.Vector<3>(agent.goal_node, m.Key("goal"));
    m.Read("yaw", &agent.spec.start_yaw);
    agents.push_back(std::move(agent));
  }
  return agents;
}

/// Bounds, obstacle clearance, unique names and separation of starts and of goals.
void CheckAgents(const Context& ctx, const std::vector<AgentEntry>& agents, const WorldSpec& world,
                 double body_radius) {
  constexpr double kBoundsTolerance = 1e-9;
  for (const AgentEntry& agent : agents) {
    for (const std::string_view field : {"start", "goal"}) {
      const Vec3& p = field == "start" ? agent.spec.start : agent.spec.goal;
      if ((p.array() < world.bounds_min.array() - kBoundsTolerance).any() ||
          (p.array() > world.bounds_max.array() + kBoundsTolerance).any()) {
        FailAgent(ctx, agent, field,
                  std::string(field) + " " + VecStr(p) + " is outside the world bounds (min " +
                      VecStr(world.bounds_min) + ", max " + VecStr(world.bounds_max) + ")");
      }
      for (std::size_t j = 0; j < world.obstacles.size(); ++j) {
        const double distance = world.obstacles[j].shape.SignedDistance(p);
        if (distance < body_radius) {
          FailAgent(ctx, agent, field,
                    std::string(field) + " is within body radius of obstacle " + std::to_string(j) +
                        " (" + KindName(world.obstacles[j].kind) + "): signed distance " +
                        Num(distance) + " m < body radius " + Num(body_radius) + " m");
        }
      }
    }
  }
  std::map<std::string, const AgentEntry*> by_name;
  for (const AgentEntry& agent : agents) {
    const auto [it, inserted] = by_name.emplace(agent.spec.name, &agent);
    if (!inserted) {
      FailAgent(ctx, agent, "name",
                "duplicate agent name '" + agent.spec.name + "' (also " + it->second->key + ")");
    }
  }
  const double min_separation = 2.0 * body_radius;
  for (const std::string_view field : {"start", "goal"}) {
    for (std::size_t j = 1; j < agents.size(); ++j) {
      for (std::size_t i = 0; i < j; ++i) {
        const Vec3& a = field == "start" ? agents[i].spec.start : agents[i].spec.goal;
        const Vec3& b = field == "start" ? agents[j].spec.start : agents[j].spec.goal;
        const double distance = (a - b).norm();
        if (distance < min_separation) {
          FailAgent(ctx, agents[j], field,
                    "overlapping " + std::string(field) + "s: " + agents[i].spec.name + " and " +
                        agents[j].spec.name + " are " + Num(distance) +
                        " m apart, less than 2 x body radius = " + Num(min_separation) + " m");
        }
      }
    }
  }
}

}  // namespace swarmpc::internal
