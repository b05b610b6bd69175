// Scenario format version 1: YAML → Scenario with strict validation (docs/scenario-format.md).
// This file reads the document (version, top-level keys, the dt / physics-step check) and applies
// `--set` overrides; each section has its own file (scenario_sections.h), the YAML readers are
// in yaml_reader.h.
#include "swarmpc/scenario/scenario_parser.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include "scenario_sections.h"
#include "yaml_reader.h"

namespace swarmpc {
using namespace internal;  // NOLINT: the parser's own private helpers
namespace {

constexpr int kFormatVersion = 1;
/// dt must be an integer multiple of the physics step 1/rate within this tolerance [s].
constexpr double kDtMultipleTolerance = 1e-9;
/// Limits of one run (docs/scenario-format.md "Limits").
constexpr double kMaxControlTicks = 1e7;
constexpr double kMaxPhysicsStepsPerTick = 1e6;
constexpr double kMinMass = 1e-3, kMaxMass = 1e4;        // [kg]
constexpr double kMinInertia = 1e-9, kMaxInertia = 1e4;  // [kg m^2]
constexpr double kMinStepsPerRadian = 2.0;

// --- document ------------------------------------------------------------------------------------

/// The dt / physics-step consistency check, reported at controller.dt (or simulation.rate).
void CheckControlPeriod(const Context& ctx, const ControllerSpec& controller,
                        const SimulationSpec& sim, const MapReader* controller_map,
                        const MapReader* sim_map, const YAML::Node& root) {
  const double steps = controller.dt * sim.rate;
  const double whole = std::round(steps);
  if (whole >= 1.0 && std::abs(controller.dt - whole / sim.rate) <= kDtMultipleTolerance) return;
  const std::string message =
      "dt = " + Num(controller.dt) +
      " s is not an integer multiple of the physics step 1/rate = " + Num(1.0 / sim.rate) + " s";
  if (controller_map && controller_map->Has("dt")) {
    ctx.Fail(controller_map->Get("dt"), "controller.dt", message);
  }
  if (sim_map && sim_map->Has("rate")) ctx.Fail(sim_map->Get("rate"), "simulation.rate", message);
  ctx.Fail(root, "controller.dt", message);
}

/// The node at `path` below `root` (mappings only), or null.
const YAML::Node* FindPath(const YAML::Node& root, std::initializer_list<const char*> path,
                           YAML::Node* storage) {
  YAML::Node node = root;
  for (const char* key : path) {
    if (!node.IsMap()) return nullptr;
    const YAML::Node& as_const = node;
    const YAML::Node next = as_const[key];
    if (!next.IsDefined()) return nullptr;
    node.reset(next);
  }
  *storage = node;
  return storage;
}

/// Reported at the first of `candidates` the document has (a key, else its section), else at
/// the top of the document.
[[noreturn]] void FailAtFirst(
    const Context& ctx, const YAML::Node& root, const std::string& key, const std::string& message,
    std::initializer_list<std::initializer_list<const char*>> candidates) {
  for (const auto& path : candidates) {
    YAML::Node storage;
    if (const YAML::Node* node = FindPath(root, path, &storage)) ctx.Fail(*node, key, message);
  }
  ctx.FailAtLine(0, key, message);
}

/// What the simulator and the runner need to fly the document at all: a tick count that fits,
/// a rotor lag and a body the physics step resolves (else the plant's state turns to NaN).
void CheckRunLength(const Context& ctx, const Scenario& s, const YAML::Node& root) {
  const double dt = s.controller.dt;
  if (!(s.duration >= dt * (1.0 - 1e-9))) {
    FailAtFirst(ctx, root, "duration",
                "duration = " + Num(s.duration) +
                    " s is shorter than one control period (dt = " + Num(dt) + " s)",
                {{"duration"}});
  }
  if (!(s.duration / dt <= kMaxControlTicks)) {
    FailAtFirst(ctx, root, "duration",
                "duration / dt = " + Num(s.duration / dt) + " control ticks; at most " +
                    Num(kMaxControlTicks) + " are flown in one run",
                {{"duration"}});
  }
  if (!(dt * s.simulation.rate <= kMaxPhysicsStepsPerTick)) {
    FailAtFirst(ctx, root, "controller.dt",
                "dt * rate = " + Num(dt * s.simulation.rate) +
                    " physics steps per control period; at most " + Num(kMaxPhysicsStepsPerTick),
                {{"controller", "dt"}, {"simulation", "rate"}});
  }
}

void CheckPlantResolution(const Context& ctx, const Scenario& s, const YAML::Node& root) {
  const VehicleParams& v = s.vehicle;
  const double h = 1.0 / s.simulation.rate;
  if (!(v.mass >= kMinMass && v.mass <= kMaxMass)) {
    FailAtFirst(ctx, root, "vehicle.mass",
                "mass = " + Num(v.mass) + " kg is outside " + Num(kMinMass) + " .. " +
                    Num(kMaxMass) + " kg",
                {{"vehicle", "mass"}, {"vehicle"}});
  }
  for (int a = 0; a < 3; ++a) {
    if (!(v.inertia[a] >= kMinInertia && v.inertia[a] <= kMaxInertia)) {
      FailAtFirst(ctx, root, "vehicle.inertia",
                  "inertia " + VecStr(v.inertia) + " kg m^2: each moment must be within " +
                      Num(kMinInertia) + " .. " + Num(kMaxInertia) + " kg m^2",
                  {{"vehicle", "inertia"}, {"vehicle"}});
    }
  }
  // The explicit RK4 step of the rotor lag is stable up to h / tau = 2.8 and accurate below
  // about 1: ask for one physics step per time constant.
  if (s.simulation.rotor_dynamics && v.motor_time_constant > 0.0 && v.motor_time_constant < h) {
    FailAtFirst(ctx, root, "vehicle.motor_time_constant",
                "motor_time_constant = " + Num(v.motor_time_constant) +
                    " s is shorter than the physics step 1/rate = " + Num(h) +
                    " s, whose rotor lag would diverge: raise simulation.rate to at least " +
                    Num(std::ceil(1.0 / v.motor_time_constant)) +
                    " Hz, or set motor_time_constant: 0 for rotors that follow their commands "
                    "at once",
                {{"vehicle", "motor_time_constant"}, {"simulation", "rate"}, {"vehicle"}});
  }
  // At full torque the body turns by 1 rad in sqrt(2 / alpha); fewer than kMinStepsPerRadian
  // physics steps for that and the attitude is not resolved (a tiny inertia: NaN at once).
  const Vec3 alpha = v.max_angular_acceleration();
  const double fastest = std::sqrt(2.0 / alpha.maxCoeff());
  if (!(fastest >= kMinStepsPerRadian * h)) {
    FailAtFirst(ctx, root, "vehicle.inertia",
                "at full torque the body turns 1 rad in " + Num(fastest) + " s, less than " +
                    Num(kMinStepsPerRadian) + " physics steps of 1/rate = " + Num(h) +
                    " s: raise the inertia " + VecStr(v.inertia) + " kg m^2 or simulation.rate",
                {{"vehicle", "inertia"}, {"simulation", "rate"}, {"vehicle"}});
  }
}

Scenario BuildScenario(const Context& ctx, const YAML::Node& root) {
  if (!root.IsDefined() || root.IsNull()) {
    ctx.FailAtLine(0, "", "the document is empty; a scenario needs at least version, name, agents");
  }
  MapReader top(ctx, root, "", "a mapping (version, name, agents, ...)");
  Scenario scenario;
  // The version first, so that a newer file is reported as such rather than by its new keys.
  const YAML::Node& version = top.Get("version");
  const long long version_number = ctx.Integer(version, "version");
  if (version_number != kFormatVersion) {
    ctx.Fail(version, "version",
             "unsupported format version " + std::to_string(version_number) +
                 "; this swarmpc reads version " + std::to_string(kFormatVersion));
  }
  scenario.version = kFormatVersion;
  top.Allow({"version", "name", "description", "duration", "until_arrived", "goal_tolerance",
             "vehicle", "world", "agents", "controller", "simulation"});
  scenario.name = ctx.Name(top.Get("name"), "name");
  if (const YAML::Node* description = top.Find("description")) {
    scenario.description = ctx.String(*description, "description");
    while (!scenario.description.empty() &&
           std::isspace(static_cast<unsigned char>(scenario.description.back()))) {
      scenario.description.pop_back();
    }
    if (scenario.description.find('\n') != std::string::npos) {
      ctx.Fail(*description, "description", "must be a single line");
    }
  }
  top.Read("duration", &scenario.duration, Range::kPositive);
  if (top.Has("until_arrived")) {
    double seconds = 0.0;
    top.Read("until_arrived", &seconds, Range::kNonNegative);
    scenario.until_arrived_s = seconds;
  }
  top.Read("goal_tolerance", &scenario.goal_tolerance, Range::kPositive);
  scenario.vehicle =
      top.Has("vehicle") ? ParseVehicle(ctx, top.Get("vehicle"), "vehicle") : FireflyParams();
  if (top.Has("world")) scenario.world = ParseWorld(ctx, top.Get("world"));

  std::optional<MapReader> controller_map;
  scenario.controller = ControllerDefaultsFor(scenario.vehicle);
  if (top.Has("controller")) {
    controller_map.emplace(ctx, top.Get("controller"), "controller");
    scenario.controller = ParseController(ctx, *controller_map, scenario.vehicle);
  }
  std::optional<MapReader> sim_map;
  if (top.Has("simulation")) {
    sim_map.emplace(ctx, top.Get("simulation"), "simulation");
    scenario.simulation = ParseSimulation(ctx, *sim_map);
  }
  CheckControlPeriod(ctx, scenario.controller, scenario.simulation,
                     controller_map ? &*controller_map : nullptr, sim_map ? &*sim_map : nullptr,
                     root);
  CheckRunLength(ctx, scenario, root);
  CheckPlantResolution(ctx, scenario, root);

  const std::vector<AgentEntry> agents = ParseAgents(ctx, top.Get("agents"));
  CheckAgents(ctx, agents, scenario.world, scenario.vehicle.body_radius);
  for (const AgentEntry& agent : agents) scenario.agents.push_back(agent.spec);
  scenario.source = ctx.file();
  return scenario;
}

// --- overrides -----------------------------------------------------------------------------------

/// Splits "a.b.0.c" (or "a.b[0].c") into segments; nullopt when a segment is empty.
std::optional<std::vector<std::string>> SplitOverrideKey(const std::string& key) {
  std::string normalized;
  for (std::size_t i = 0; i < key.size(); ++i) {
    if (key[i] == '[') {
      const std::size_t close = key.find(']', i);
      if (close == std::string::npos) return std::nullopt;
      normalized += '.';  // (not "." + substr: GCC 12 warns falsely with -Wrestrict)
      normalized.append(key, i + 1, close - i - 1);
      i = close;
    } else {
      normalized += key[i];
    }
  }
  std::vector<std::string> segments;
  std::size_t begin = 0;
  while (true) {
    const std::size_t dot = normalized.find('.', begin);
    const std::string segment = normalized.substr(begin, dot - begin);
    if (segment.empty()) return std::nullopt;
    segments.push_back(segment);
    if (dot == std::string::npos) break;
    begin = dot + 1;
  }
  return segments;
}

std::string OverrideText(const ScenarioOverride& o) { return o.key + "=" + o.value; }

[[noreturn]] void FailOverride(const std::string& text, const std::string& key,
                               const std::string& message) {
  throw ScenarioError(kOverrideFile, 0, key, message + " (from --set " + text + ")");
}

/// Writes `o.value` (parsed as YAML) at `o.key` in `root`, creating missing mapping keys.
AppliedOverride ApplyOverride(YAML::Node* root, const ScenarioOverride& o) {
  const std::string text = OverrideText(o);
  const auto fail = [&text](const std::string& key, const std::string& message) {
    FailOverride(text, key, message);
  };
  const std::optional<std::vector<std::string>> segments = SplitOverrideKey(o.key);
  if (!segments) fail(o.key, "malformed key: expected a dotted path such as controller.dt");
  // Parsed once the path is known, so that a bad value is reported under its canonical key.
  const auto load_value = [&](const std::string& key) {
    try {
      return YAML::Load(o.value);
    } catch (const YAML::Exception& e) {
      fail(key, "the value is not valid YAML: " + e.msg);
    }
    return YAML::Node();
  };
  YAML::Node current = *root;  // a handle; reset() moves it without touching the tree
  std::string path;
  for (std::size_t i = 0; i < segments->size(); ++i) {
    const std::string& segment = (*segments)[i];
    const bool last = i + 1 == segments->size();
    if (current.IsSequence()) {
      const bool digits =
          std::all_of(segment.begin(), segment.end(), [](char c) { return c >= '0' && c <= '9'; });
      if (!digits) {
        fail(ChildKey(path, segment), "'" + segment + "' is not a list index (" +
                                          (path.empty() ? "the document" : path) + " is a list)");
      }
      std::size_t index = 0;
      const auto parsed = std::from_chars(segment.data(), segment.data() + segment.size(), index);
      if (parsed.ec != std::errc() || index >= current.size()) {  // also past size_t's range
        fail(path + "[" + segment + "]", "index " + segment + " is past the end of the list (" +
                                             std::to_string(current.size()) + " items)");
      }
      path = ItemKey(path, index);
      if (last) {
        current[index] = load_value(path);
      } else {
        YAML::Node next = current[index];
        current.reset(next);
      }
    } else if (current.IsMap() || current.IsNull() || !current.IsDefined()) {
      path = ChildKey(path, segment);
      if (last) {
        current[segment] = load_value(path);
      } else {
        const YAML::Node& as_const = current;
        const YAML::Node existing = as_const[segment];
        if (!existing.IsDefined() || existing.IsNull()) {
          current[segment] = YAML::Node(YAML::NodeType::Map);
        }
        YAML::Node next = current[segment];
        current.reset(next);
        if (path == "vehicle" && current.IsScalar()) {
          // "vehicle: firefly" is shorthand for "vehicle: {preset: firefly}"; expand it so
          // that --set vehicle.mass=2 works on a preset name.
          YAML::Node expanded(YAML::NodeType::Map);
          expanded["preset"] = current.Scalar();
          current = expanded;  // operator= writes through: replaces the node in the document
        }
      }
    } else {
      fail(path, "cannot set '" + segment + "' inside " + Describe(current));
    }
  }
  return {path, text};
}

YAML::Node LoadDocument(const std::string& text, const std::string& file_name) {
  try {
    std::vector<YAML::Node> documents = YAML::LoadAll(text);
    for (std::size_t i = 1; i < documents.size(); ++i) {
      if (!documents[i].IsNull()) {
        throw ScenarioError(file_name, LineOf(documents[i]), "",
                            "a scenario file holds one YAML document; found another here");
      }
    }
    return documents.empty() ? YAML::Node(YAML::NodeType::Null) : documents.front();
  } catch (const YAML::Exception& e) {
    throw ScenarioError(file_name, LineOf(e.mark), "", "YAML syntax error: " + e.msg);
  }
}

}  // namespace

ScenarioError::ScenarioError(std::string file, int line, std::string key, const std::string& what)
    : std::runtime_error(FormatWhat(file, line, key, what)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)) {}

std::vector<std::string> KnownControllerTypes() {
  return {"tracking",    "orca-mpc",          "corridor-mpc", "orca",
          "centralized", "centralized-joint", "obca-risk"};
}

ScenarioOverride ParseOverride(const std::string& text) {
  const std::size_t equals = text.find('=');
  if (equals == std::string::npos) {
    throw ScenarioError(kOverrideFile, 0, "",
                        "expected key.path=value, got \"" + text + "\" (no '=')");
  }
  ScenarioOverride result;
  result.key = text.substr(0, equals);
  result.value = text.substr(equals + 1);
  const auto is_space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!result.key.empty() && is_space(result.key.back())) result.key.pop_back();
  while (!result.key.empty() && is_space(result.key.front())) result.key.erase(0, 1);
  if (result.key.empty()) {
    throw ScenarioError(kOverrideFile, 0, "", "expected key.path=value, got \"" + text + "\"");
  }
  if (!SplitOverrideKey(result.key) ||
      std::any_of(result.key.begin(), result.key.end(), is_space)) {
    throw ScenarioError(kOverrideFile, 0, result.key,
                        "malformed key in \"" + text +
                            "\": expected a dotted path such as controller.dt or agents.0.goal");
  }
  return result;
}

Scenario ParseScenario(const std::string& yaml_text, const std::string& file_name,
                       const std::vector<ScenarioOverride>& overrides) {
  YAML::Node root = LoadDocument(yaml_text, file_name);
  std::vector<AppliedOverride> applied;
  for (const ScenarioOverride& o : overrides) applied.push_back(ApplyOverride(&root, o));
  const Context ctx(file_name, std::move(applied));
  try {
    return BuildScenario(ctx, root);
  } catch (const YAML::Exception& e) {
    // Not expected (every lookup is checked), but never let a yaml-cpp exception escape.
    throw ScenarioError(file_name, LineOf(e.mark), "", e.msg);
  }
}

Scenario LoadScenarioFile(const std::string& path, const std::vector<ScenarioOverride>& overrides) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) throw ScenarioError(path, 0, "", "no such file");
  if (!std::filesystem::is_regular_file(path, error)) {
    throw ScenarioError(path, 0, "", "not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path, 0, "", "cannot open the file");
  std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) throw ScenarioError(path, 0, "", "cannot read the file");
  return ParseScenario(text, path, overrides);
}

}  // namespace swarmpc
