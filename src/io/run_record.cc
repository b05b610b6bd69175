#include "swarmpc/io/run_record.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "swarmpc/common/check.h"

namespace swarmpc {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

Vec3 ToVec(const json& j) {
  return Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>());
}

// The names run.json gives the safety shapes and the deviation models.
template <class Enum>
using NameTable = std::initializer_list<std::pair<Enum, const char*>>;
constexpr NameTable<SafetyShape::Type> kShapeNames = {{SafetyShape::Type::kSphere, "sphere"},
                                                      {SafetyShape::Type::kEllipsoid, "ellipsoid"},
                                                      {SafetyShape::Type::kPrism, "prism"}};
constexpr NameTable<MovingObstacleSpec::Deviation> kDeviationNames = {
    {MovingObstacleSpec::Deviation::kNone, "none"},
    {MovingObstacleSpec::Deviation::kRandomWalk, "random-walk"},
    {MovingObstacleSpec::Deviation::kOrnsteinUhlenbeck, "ou"}};

template <class Enum>
const char* NameOf(NameTable<Enum> names, Enum value) {
  const auto* it = std::find_if(names.begin(), names.end(),
                                [value](const auto& entry) { return entry.first == value; });
  SWARMPC_CHECK(it != names.end(), "run record: an enumerator without a name (" +
                                       std::to_string(static_cast<int>(value)) + ")");
  return it->second;
}

// The value named `name`, or none.
template <class Enum>
std::optional<Enum> ValueOf(NameTable<Enum> names, const std::string& name) {
  for (const auto& [v, n] : names) {
    if (name == n) return v;
  }
  return std::nullopt;
}

// A polytope as run.json writes it: {p : A p <= b}, its vertices and faces.
json PolytopeJson(const Polytope& p) {
  json A = json::array(), vertices = json::array();
  for (int i = 0; i < p.num_halfspaces(); ++i) A.push_back(Vec(p.A().row(i).transpose()));
  for (const Vec3& v : p.vertices()) vertices.push_back(Vec(v));
  return {{"A", A},
          {"b", std::vector<double>(p.b().data(), p.b().data() + p.b().size())},
          {"vertices", vertices},
          {"faces", p.faces()}};
}

// The polytope {p : A p <= b} of a `PolytopeJson` object (vertices and faces are recomputed).
Polytope PolytopeFromJson(const json& o, const std::string& what) {
  const json& A = o.at("A");
  Eigen::MatrixX3d a(A.size(), 3);
  Eigen::VectorXd b(A.size());
  for (size_t i = 0; i < A.size(); ++i) {
    a.row(static_cast<Eigen::Index>(i)) = ToVec(A[i]).transpose();
    b(static_cast<Eigen::Index>(i)) = o.at("b").at(i).get<double>();
  }
  std::string error;
  auto p = Polytope::FromHalfspaces(a, b, &error);
  if (!p) throw std::runtime_error(what + ": " + error);
  return *p;
}

// Writes `path` with `write`; throws naming the file when it cannot be opened or written.
void WriteTextFile(const std::string& path, const std::function<void(std::ostream&)>& write) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  write(out);
  if (!out) throw std::runtime_error("error writing " + path);
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Splits a CSV line (no quoting: swarmpc's files never quote).
void SplitCsv(std::string_view line, std::vector<std::string_view>* fields) {
  fields->clear();
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields->push_back(line.substr(start));
      return;
    }
    fields->push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

double ParseDouble(std::string_view text, const std::string& where) {
  double v = 0;
  // from_chars does not accept a leading '+'; swarmpc never writes one.
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size()) {
    if (text == "nan" || text == "-nan") return std::nan("");
    if (text == "inf") return INFINITY;
    if (text == "-inf") return -INFINITY;
    throw std::runtime_error(where + ": not a number: '" + std::string(text) + "'");
  }
  return v;
}

// Reads a CSV file with a header line; calls `row(fields, where)` for each data line.
template <typename RowFn>
std::vector<std::string> ReadCsv(const fs::path& path, RowFn row) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path.string() + ": empty file");
  std::vector<std::string_view> fields;
  SplitCsv(line, &fields);
  std::vector<std::string> header(fields.begin(), fields.end());
  row(header, nullptr, std::string());  // header only
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    SplitCsv(line, &fields);
    const std::string where = path.string() + ":" + std::to_string(line_number);
    if (fields.size() != header.size()) {
      throw std::runtime_error(where + ": expected " + std::to_string(header.size()) +
                               " fields, got " + std::to_string(fields.size()));
    }
    row(header, &fields, where);
  }
  return header;
}

int ColumnIndex(const std::vector<std::string>& header, const std::string& name,
                const fs::path& path) {
  const auto it = std::find(header.begin(), header.end(), name);
  if (it == header.end()) throw std::runtime_error(path.string() + ": missing column " + name);
  return static_cast<int>(it - header.begin());
}

}  // namespace

double SafetyShape::BoundingRadius() const {
  switch (type) {
    case Type::kSphere:
      return radii.x();
    case Type::kEllipsoid:
      return radii.maxCoeff();
    case Type::kPrism:
      return std::hypot(radii.x(), radii.z());
  }
  return radii.x();
}

RunRecord MakeRunRecord(const Scenario& scenario, const RunResult& result) {
  RunRecord r;
  r.scenario = scenario.name;
  r.description = scenario.description;
  r.source = scenario.source;
  r.controller =
      result.metrics.controller.empty() ? scenario.controller.type : result.metrics.controller;
  r.dt = scenario.controller.dt;
  r.horizon = scenario.controller.horizon;
  r.duration = scenario.duration;
  r.goal_tolerance = scenario.goal_tolerance;
  r.vehicle = scenario.vehicle.name;
  r.rotors = static_cast<int>(scenario.vehicle.rotors.size());
  r.max_rotor_speed = scenario.vehicle.max_rotor_speed;
  r.min_rotor_speed = scenario.vehicle.min_rotor_speed;
  r.bounds_min = scenario.world.bounds_min;
  r.bounds_max = scenario.world.bounds_max;
  for (const ObstacleSpec& o : scenario.world.obstacles) r.obstacles.push_back(o.shape);
  r.moving_obstacles = scenario.world.moving_obstacles;
  for (const AgentSpec& a : scenario.agents) {
    RunRecordAgent agent;
    agent.name = a.name;
    agent.start = a.start;
    agent.goal = a.goal;
    // The safety monitor judges every drone as a sphere of the body radius.
    agent.shape.type = SafetyShape::Type::kSphere;
    agent.shape.radii = Vec3::Constant(scenario.vehicle.body_radius);
    r.agents.push_back(agent);
  }
  r.samples = result.trajectory;
  r.ticks = result.ticks;
  r.moving_samples = result.moving_obstacles;
  return r;
}

void WriteRunJson(const std::string& path, const RunRecord& r) {
  json j;
  j["format"] = "swarmpc-run";
  j["version"] = 1;
  j["scenario"] = {{"name", r.scenario},
                   {"description", r.description},
                   {"source", r.source},
                   {"duration_s", r.duration},
                   {"goal_tolerance_m", r.goal_tolerance}};
  j["controller"] = {{"type", r.controller}, {"dt_s", r.dt}, {"horizon", r.horizon}};
  j["vehicle"] = {{"name", r.vehicle},
                  {"rotors", r.rotors},
                  {"max_rotor_speed_rad_s", r.max_rotor_speed},
                  {"min_rotor_speed_rad_s", r.min_rotor_speed}};
  json obstacles = json::array();
  for (const Polytope& p : r.obstacles) obstacles.push_back(PolytopeJson(p));
  json moving = json::array();
  for (const MovingObstacleSpec& o : r.moving_obstacles) {
    json path = json::array();
    for (const Vec3& p : o.path) path.push_back(Vec(p));
    const bool sphere = o.shape == MovingObstacleSpec::Shape::kSphere;
    json entry = {
        {"name", o.name}, {"shape", sphere ? "sphere" : "polytope"}, {"radius_m", o.radius}};
    if (!sphere) entry["body"] = PolytopeJson(o.body);
    entry["path"] = path;
    entry["speed_m_s"] = o.speed;
    entry["deviation"] = {{"model", NameOf(kDeviationNames, o.deviation)},
                          {"sigma", o.sigma},
                          {"time_constant_s", o.time_constant},
                          {"planar", o.planar}};
    moving.push_back(entry);
  }
  j["world"] = {{"bounds_min", Vec(r.bounds_min)},
                {"bounds_max", Vec(r.bounds_max)},
                {"obstacles", obstacles},
                {"moving_obstacles", moving}};
  json agents = json::array();
  for (const RunRecordAgent& a : r.agents) {
    json shape = {{"type", NameOf(kShapeNames, a.shape.type)}};
    switch (a.shape.type) {
      case SafetyShape::Type::kSphere:
        shape["radius_m"] = a.shape.radii.x();
        break;
      case SafetyShape::Type::kEllipsoid:
        shape["semi_axes_m"] = Vec(a.shape.radii);
        break;
      case SafetyShape::Type::kPrism:
        shape["sides"] = a.shape.sides;
        shape["radius_m"] = a.shape.radii.x();
        shape["half_height_m"] = a.shape.radii.z();
        break;
    }
    agents.push_back({{"name", a.name},
                      {"start", Vec(a.start)},
                      {"goal", Vec(a.goal)},
                      {"safety_shape", shape}});
  }
  j["agents"] = agents;
  json time = json::array(), wall = json::array(), solves = json::array(), failures = json::array();
  for (const TickRecord& t : r.ticks) {
    time.push_back(t.time);
    wall.push_back(t.step_wall_ms);
    solves.push_back(t.solve_ms);
    failures.push_back(t.solver_failures);
  }
  j["ticks"] = {{"time_s", time},
                {"step_wall_ms", wall},
                {"solve_ms", solves},
                {"solver_failures", failures}};
  WriteTextFile(path, [&](std::ostream& out) { out << j.dump(1) << "\n"; });
}

void WritePredictionsCsv(const std::string& path, const RunRecord& r) {
  WriteTextFile(path, [&](std::ostream& out) {
    out << "time,agent,step,x,y,z\n";
    out.precision(9);
    for (const TrajectorySample& s : r.samples) {
      const std::string& name = r.agents.at(s.agent).name;
      for (size_t k = 0; k < s.predicted_positions.size(); ++k) {
        const Vec3& p = s.predicted_positions[k];
        out << s.time << ',' << name << ',' << (k + 1) << ',' << p.x() << ',' << p.y() << ','
            << p.z() << '\n';
      }
    }
  });
}

void WriteMovingObstaclesCsv(const std::string& path, const RunRecord& r) {
  WriteTextFile(path, [&](std::ostream& out) {
    out << "time_s,obstacle,name,x,y,z,vx,vy,vz\n";
    out.precision(9);
    for (const MovingObstacleSample& s : r.moving_samples) {
      const Vec3 &p = s.position, &v = s.velocity;
      out << s.time << ',' << s.obstacle << ',' << r.moving_obstacles.at(s.obstacle).name << ','
          << p.x() << ',' << p.y() << ',' << p.z() << ',' << v.x() << ',' << v.y() << ',' << v.z()
          << '\n';
    }
  });
}

RunRecord ReadRunRecord(const std::string& directory) {
  const fs::path dir(directory);
  RunRecord r;
  r.metrics_json = ReadFile(dir / "metrics.json");

  const fs::path run_path = dir / "run.json";
  json j;
  try {
    j = json::parse(ReadFile(run_path));
    if (j.at("format") != "swarmpc-run") throw std::runtime_error("not a swarmpc run file");
    if (j.at("version").get<int>() != 1) throw std::runtime_error("unsupported version");
    const json& s = j.at("scenario");
    r.scenario = s.at("name").get<std::string>();
    r.description = s.value("description", "");
    r.source = s.value("source", "");
    r.duration = s.at("duration_s").get<double>();
    r.goal_tolerance = s.at("goal_tolerance_m").get<double>();
    const json& c = j.at("controller");
    r.controller = c.at("type").get<std::string>();
    r.dt = c.at("dt_s").get<double>();
    r.horizon = c.at("horizon").get<int>();
    const json& v = j.at("vehicle");
    r.vehicle = v.at("name").get<std::string>();
    r.rotors = v.at("rotors").get<int>();
    r.max_rotor_speed = v.at("max_rotor_speed_rad_s").get<double>();
    r.min_rotor_speed = v.at("min_rotor_speed_rad_s").get<double>();
    const json& w = j.at("world");
    r.bounds_min = ToVec(w.at("bounds_min"));
    r.bounds_max = ToVec(w.at("bounds_max"));
    for (const json& o : w.at("obstacles")) r.obstacles.push_back(PolytopeFromJson(o, "obstacle"));
    // Absent in runs written before moving obstacles existed.
    for (const json& o : w.value("moving_obstacles", json::array())) {
      MovingObstacleSpec m;
      m.name = o.at("name").get<std::string>();
      const std::string shape = o.at("shape").get<std::string>();
      m.radius = o.at("radius_m").get<double>();
      if (shape == "sphere") {
        m.shape = MovingObstacleSpec::Shape::kSphere;
        m.body = Polytope::Box(Vec3::Zero(), Vec3::Constant(2.0 * m.radius));
      } else if (shape == "polytope") {
        m.shape = MovingObstacleSpec::Shape::kPolytope;
        m.body = PolytopeFromJson(o.at("body"), "moving obstacle " + m.name);
      } else {
        throw std::runtime_error("moving obstacle " + m.name + ": unknown shape '" + shape + "'");
      }
      for (const json& p : o.at("path")) m.path.push_back(ToVec(p));
      m.speed = o.value("speed_m_s", m.speed);
      if (const auto d = o.find("deviation"); d != o.end()) {
        const std::string model =
            d->value("model", std::string(NameOf(kDeviationNames, m.deviation)));
        const auto deviation = ValueOf(kDeviationNames, model);
        if (!deviation) {
          throw std::runtime_error("moving obstacle " + m.name + ": unknown deviation model '" +
                                   model + "'");
        }
        m.deviation = *deviation;
        m.sigma = d->value("sigma", m.sigma);
        m.time_constant = d->value("time_constant_s", m.time_constant);
        m.planar = d->value("planar", m.planar);
      }
      r.moving_obstacles.push_back(std::move(m));
    }
    for (const json& a : j.at("agents")) {
      RunRecordAgent agent;
      agent.name = a.at("name").get<std::string>();
      agent.start = ToVec(a.at("start"));
      agent.goal = ToVec(a.at("goal"));
      const json& shape = a.at("safety_shape");
      const std::string type = shape.at("type").get<std::string>();
      if (type == "sphere") {
        agent.shape.type = SafetyShape::Type::kSphere;
        agent.shape.radii = Vec3::Constant(shape.at("radius_m").get<double>());
      } else if (type == "ellipsoid") {
        agent.shape.type = SafetyShape::Type::kEllipsoid;
        agent.shape.radii = ToVec(shape.at("semi_axes_m"));
      } else if (type == "prism") {
        agent.shape.type = SafetyShape::Type::kPrism;
        agent.shape.sides = shape.at("sides").get<int>();
        const double radius = shape.at("radius_m").get<double>();
        agent.shape.radii = Vec3(radius, radius, shape.at("half_height_m").get<double>());
      } else {
        throw std::runtime_error("unknown safety shape '" + type + "'");
      }
      r.agents.push_back(agent);
    }
    const json& t = j.at("ticks");
    const json& times = t.at("time_s");
    for (size_t k = 0; k < times.size(); ++k) {
      TickRecord tick;
      tick.time = times[k].get<double>();
      tick.step_wall_ms = t.at("step_wall_ms").at(k).get<double>();
      tick.solve_ms = t.at("solve_ms").at(k).get<std::vector<double>>();
      tick.solver_failures = t.at("solver_failures").at(k).get<int>();
      r.ticks.push_back(std::move(tick));
    }
  } catch (const json::exception& e) {
    throw std::runtime_error(run_path.string() + ": " + e.what());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(run_path.string() + ": " + e.what());
  }

  std::map<std::string, int, std::less<>> agent_index;
  for (size_t i = 0; i < r.agents.size(); ++i) agent_index[r.agents[i].name] = static_cast<int>(i);
  auto find_agent = [&](std::string_view name, const std::string& where) {
    const auto it = agent_index.find(name);
    if (it == agent_index.end()) {
      throw std::runtime_error(where + ": unknown agent '" + std::string(name) + "'");
    }
    return it->second;
  };

  // trajectory.csv: columns by name, so added columns do not break old readers.
  const fs::path traj_path = dir / "trajectory.csv";
  static const char* kStateNames[kNx] = {"x",    "y",     "z",   "vx", "vy", "vz",
                                         "roll", "pitch", "yaw", "p",  "q",  "r"};
  std::vector<int> meas_col(kNx), true_col(kNx), cmd_col(kNu), rotor_col(r.rotors);
  int time_col = 0, agent_col = 0, fallback_col = 0;
  ReadCsv(traj_path, [&](const std::vector<std::string>& header,
                         const std::vector<std::string_view>* f, const std::string& where) {
    if (f == nullptr) {
      time_col = ColumnIndex(header, "time", traj_path);
      agent_col = ColumnIndex(header, "agent", traj_path);
      for (int i = 0; i < kNx; ++i) {
        meas_col[i] = ColumnIndex(header, std::string("meas_") + kStateNames[i], traj_path);
        true_col[i] = ColumnIndex(header, std::string("true_") + kStateNames[i], traj_path);
      }
      const char* cmd[kNu] = {"cmd_thrust", "cmd_mx", "cmd_my", "cmd_mz"};
      for (int i = 0; i < kNu; ++i) cmd_col[i] = ColumnIndex(header, cmd[i], traj_path);
      for (int i = 0; i < r.rotors; ++i) {
        rotor_col[i] = ColumnIndex(header, std::string("rotor") + std::to_string(i), traj_path);
      }
      fallback_col = ColumnIndex(header, "fallback", traj_path);
      return;
    }
    TrajectorySample s;
    s.time = ParseDouble((*f)[time_col], where);
    s.agent = find_agent((*f)[agent_col], where);
    for (int i = 0; i < kNx; ++i) {
      s.measured[i] = ParseDouble((*f)[meas_col[i]], where);
      s.truth[i] = ParseDouble((*f)[true_col[i]], where);
    }
    for (int i = 0; i < kNu; ++i) s.command[i] = ParseDouble((*f)[cmd_col[i]], where);
    for (int i = 0; i < r.rotors; ++i) {
      s.rotor_speeds.push_back(ParseDouble((*f)[rotor_col[i]], where));
    }
    s.fallback = (*f)[fallback_col] == "1";
    r.samples.push_back(std::move(s));
  });

  // predictions.csv: attach each row to the sample of the same agent and time. Rows come in
  // sample order, so a forward cursor finds them.
  const fs::path pred_path = dir / "predictions.csv";
  if (fs::exists(pred_path)) {
    size_t cursor = 0;
    ReadCsv(pred_path, [&](const std::vector<std::string>& header,
                           const std::vector<std::string_view>* f, const std::string& where) {
      if (f == nullptr) {
        const std::vector<std::string> expected = {"time", "agent", "step", "x", "y", "z"};
        if (header != expected) throw std::runtime_error(pred_path.string() + ": bad header");
        return;
      }
      const double time = ParseDouble((*f)[0], where);
      const int agent = find_agent((*f)[1], where);
      const size_t start = cursor;
      while (cursor < r.samples.size() &&
             !(r.samples[cursor].agent == agent && r.samples[cursor].time == time)) {
        ++cursor;
      }
      if (cursor == r.samples.size()) {
        // Out of order: search from the beginning once.
        cursor = 0;
        while (cursor < start &&
               !(r.samples[cursor].agent == agent && r.samples[cursor].time == time)) {
          ++cursor;
        }
        if (cursor == start) throw std::runtime_error(where + ": no trajectory row for it");
      }
      r.samples[cursor].predicted_positions.emplace_back(
          ParseDouble((*f)[3], where), ParseDouble((*f)[4], where), ParseDouble((*f)[5], where));
    });
  }

  // moving_obstacles.csv: columns by name; each row's obstacle index must name the obstacle
  // of run.json it claims to be.
  const fs::path moving_path = dir / "moving_obstacles.csv";
  if (fs::exists(moving_path)) {
    static const char* kColumns[] = {"time_s", "obstacle", "name", "x", "y", "z", "vx", "vy", "vz"};
    int col[9] = {};
    ReadCsv(moving_path, [&](const std::vector<std::string>& header,
                             const std::vector<std::string_view>* f, const std::string& where) {
      if (f == nullptr) {
        for (int c = 0; c < 9; ++c) col[c] = ColumnIndex(header, kColumns[c], moving_path);
        return;
      }
      MovingObstacleSample s;
      s.time = ParseDouble((*f)[col[0]], where);
      const double index = ParseDouble((*f)[col[1]], where);
      if (!(index >= 0 && index < static_cast<double>(r.moving_obstacles.size())) ||
          index != std::floor(index)) {
        throw std::runtime_error(where + ": no moving obstacle " + std::string((*f)[col[1]]) +
                                 " in run.json");
      }
      s.obstacle = static_cast<int>(index);
      if ((*f)[col[2]] != r.moving_obstacles[s.obstacle].name) {
        throw std::runtime_error(where + ": moving obstacle " + std::to_string(s.obstacle) +
                                 " is '" + r.moving_obstacles[s.obstacle].name +
                                 "' in run.json, not '" + std::string((*f)[col[2]]) + "'");
      }
      for (int c = 0; c < 3; ++c) {
        s.position[c] = ParseDouble((*f)[col[3 + c]], where);
        s.velocity[c] = ParseDouble((*f)[col[6 + c]], where);
      }
      r.moving_samples.push_back(s);
    });
  }
  return r;
}

}  // namespace swarmpc
