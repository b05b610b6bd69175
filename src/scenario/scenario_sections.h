// The sections of a scenario document, each parsed by its own file (private to src/scenario/):
// parse_world.cc (`vehicle:`, `world:`), parse_controller.cc (`controller:`), parse_agents.cc
// (`simulation:`, `agents:`); scenario_parser.cc reads the document and applies overrides.
#pragma once

#include <string>
#include <vector>

#include "swarmpc/scenario/scenario.h"
#include "yaml_reader.h"

namespace swarmpc::internal {

/// `vehicle:` — a preset name, or a mapping with `preset` and the parameters it overrides.
VehicleParams ParseVehicle(const Context& ctx, const YAML::Node& node, const std::string& key);

/// `world:` — bounds, static obstacles (boxes, polytopes, hulls) and moving obstacles.
WorldSpec ParseWorld(const Context& ctx, const YAML::Node& node);

/// How an obstacle kind is written in a file ("box", "polytope", "hull").
const char* KindName(ObstacleSpec::Kind kind);

/// `controller:` — the type and the keys that type accepts.
/// The controller settings a scenario without them gets for `vehicle`: limits and input weights
/// scaled to it (`LimitsForVehicle`).
ControllerSpec ControllerDefaultsFor(const VehicleParams& vehicle);
ControllerSpec ParseController(const Context& ctx, MapReader m, const VehicleParams& vehicle);

/// `simulation:` — physics rate, seed, plant options, wind, noise, radio link.
SimulationSpec ParseSimulation(const Context& ctx, const MapReader& m);

/// An agent and where it was written, for error messages.
struct AgentEntry {
  AgentSpec spec;
  std::string key;  ///< "agents[i]": the explicit agent or the generator that made it
  YAML::Node node;  ///< that entry
  bool generated = false;
  YAML::Node name_node, start_node, goal_node;  ///< explicit agents only
};

/// `agents:` — explicit agents and generators (circle, sphere, grid, ...).
std::vector<AgentEntry> ParseAgents(const Context& ctx, const YAML::Node& node);

/// Names unique, starts inside the world, clear of obstacles and of each other.
void CheckAgents(const Context& ctx, const std::vector<AgentEntry>& agents, const WorldSpec& world,
                 double body_radius);

}  // namespace swarmpc::internal
