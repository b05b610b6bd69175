#include "swarmpc/report/run_mcap.h"

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "palette.h"
#include "swarmpc/io/mcap_writer.h"

namespace swarmpc {
namespace {

using nlohmann::json;

// JSON schemas of the Foxglove well-known messages used here (the fields swarmpc writes;
// Foxglove identifies them by schema name).
const char* kTimeSchema = R"({"type":"object","properties":{"sec":{"type":"integer","minimum":0},)"
                          R"("nsec":{"type":"integer","minimum":0,"maximum":999999999}}})";
const char* kVector3Schema =
    R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},)"
    R"("z":{"type":"number"}}})";
const char* kQuaternionSchema =
    R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},)"
    R"("z":{"type":"number"},"w":{"type":"number"}}})";
const char* kColorSchema =
    R"({"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},)"
    R"("b":{"type":"number"},"a":{"type":"number"}}})";

std::string PoseSchema() {
  return std::string(R"({"type":"object","properties":{"position":)") + kVector3Schema +
         R"(,"orientation":)" + kQuaternionSchema + "}}";
}

std::string PosesInFrameSchema() {
  return std::string(R"({"title":"foxglove.PosesInFrame","type":"object","properties":{)") +
         R"("timestamp":)" + kTimeSchema + R"(,"frame_id":{"type":"string"},)" +
         R"("poses":{"type":"array","items":)" + PoseSchema() + "}}}";
}

std::string SceneUpdateSchema() {
  const std::string pose = PoseSchema();
  const std::string color = kColorSchema;
  const std::string vec = kVector3Schema;
  auto array_of = [](const std::string& item) {
    return R"({"type":"array","items":)" + item + "}";
  };
  const std::string sphere_or_cube = R"({"type":"object","properties":{"pose":)" + pose +
                                     R"(,"size":)" + vec + R"(,"color":)" + color + "}}";
  const std::string line =
      R"({"type":"object","properties":{"type":{"type":"integer","enum":[0,1,2],)"
      R"("description":"0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},"pose":)" +
      pose + R"(,"thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},"points":)" +
      array_of(vec) + R"(,"color":)" + color + R"(,"colors":)" + array_of(color) +
      R"(,"indices":{"type":"array","items":{"type":"integer"}}}})";
  const std::string triangles = R"({"type":"object","properties":{"pose":)" + pose +
                                R"(,"points":)" + array_of(vec) + R"(,"color":)" + color +
                                R"(,"colors":)" + array_of(color) +
                                R"(,"indices":{"type":"array","items":{"type":"integer"}}}})";
  const std::string entity =
      std::string(R"({"type":"object","properties":{"timestamp":)") + kTimeSchema +
      R"(,"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":)" + kTimeSchema +
      R"(,"frame_locked":{"type":"boolean"},"metadata":{"type":"array","items":{"type":"object",)"
      R"("properties":{"key":{"type":"string"},"value":{"type":"string"}}}},"arrows":{"type":"array"},)"
      R"("cubes":)" +
      array_of(sphere_or_cube) + R"(,"spheres":)" + array_of(sphere_or_cube) +
      R"(,"cylinders":{"type":"array"},"lines":)" + array_of(line) + R"(,"triangles":)" +
      array_of(triangles) + R"(,"texts":{"type":"array"},"models":{"type":"array"}}})";
  return std::string(R"({"title":"foxglove.SceneUpdate","type":"object","properties":{)") +
         R"("deletions":{"type":"array","items":{"type":"object","properties":{"timestamp":)" +
         kTimeSchema + R"(,"type":{"type":"integer"},"id":{"type":"string"}}}},)" +
         R"("entities":)" + array_of(entity) + "}}";
}

std::string TickMetricsSchema() {
  return R"({"title":"swarmpc.TickMetrics","type":"object","properties":{)"
         R"("time_s":{"type":"number"},)"
         R"("min_agent_clearance_m":{"type":["number","null"]},)"
         R"("min_obstacle_clearance_m":{"type":["number","null"]},)"
         R"("step_wall_ms":{"type":"number"},"solve_ms_max":{"type":"number"},)"
         R"("saturated_drones":{"type":"integer"},"fallback_drones":{"type":"integer"}}})";
}

std::string AgentStateSchema() {
  const std::string state =
      R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},)"
      R"("z":{"type":"number"},"vx":{"type":"number"},"vy":{"type":"number"},)"
      R"("vz":{"type":"number"},"roll":{"type":"number"},"pitch":{"type":"number"},)"
      R"("yaw":{"type":"number"},"p":{"type":"number"},"q":{"type":"number"},)"
      R"("r":{"type":"number"}}})";
  return R"({"title":"swarmpc.AgentState","type":"object","properties":{)"
         R"("time_s":{"type":"number"},"agent":{"type":"string"},"measured":)" +
         state + R"(,"truth":)" + state +
         R"(,"speed_m_s":{"type":"number"},"command":{"type":"object","properties":{)"
         R"("thrust_n":{"type":"number"},"mx_nm":{"type":"number"},"my_nm":{"type":"number"},)"
         R"("mz_nm":{"type":"number"}}},"rotor_speeds_rad_s":{"type":"array","items":{"type":"number"}},)"
         R"("rotor_fraction":{"type":"number"},"saturated":{"type":"boolean"},)"
         R"("fallback":{"type":"boolean"}}})";
}

// Rounded to 0.1 mm / 1e-4 so that the shortest round-trip decimal stays short.
double R(double v) { return std::isfinite(v) ? std::round(v * 1e4) / 1e4 : 0.0; }
json Num(double v) { return std::isfinite(v) ? json(R(v)) : json(nullptr); }

json Time(std::uint64_t ns) { return {{"sec", ns / 1000000000ull}, {"nsec", ns % 1000000000ull}}; }
json Vec(const Vec3& v) { return {{"x", R(v.x())}, {"y", R(v.y())}, {"z", R(v.z())}}; }
json Quat(const Eigen::Quaterniond& q) {
  return {{"x", R(q.x())}, {"y", R(q.y())}, {"z", R(q.z())}, {"w", R(q.w())}};
}
json Pose(const Vec3& p, const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  return {{"position", Vec(p)}, {"orientation", Quat(q)}};
}
json Color(std::uint32_t rgb, double alpha) {
  return {{"r", R(((rgb >> 16) & 0xFF) / 255.0)},
          {"g", R(((rgb >> 8) & 0xFF) / 255.0)},
          {"b", R((rgb & 0xFF) / 255.0)},
          {"a", alpha}};
}
json Entity(const std::string& id, std::uint64_t ns) {
  return {{"timestamp", Time(ns)},      {"frame_id", "world"},    {"id", id},
          {"lifetime", Time(0)},        {"frame_locked", false},  {"metadata", json::array()},
          {"arrows", json::array()},    {"cubes", json::array()}, {"spheres", json::array()},
          {"cylinders", json::array()}, {"lines", json::array()}, {"triangles", json::array()},
          {"texts", json::array()},     {"models", json::array()}};
}

// Moving obstacles' colour (#c2185b, as in the page and the figures).
constexpr std::uint32_t kMovingObstacleRgb = 0xc2185b;

// A line entry of a SceneUpdate entity: `type` 0 LINE_STRIP, 2 LINE_LIST.
json Lines(int type, json points, double thickness, const json& color) {
  return {{"type", type},
          {"pose", Pose(Vec3::Zero())},
          {"thickness", thickness},
          {"scale_invariant", false},
          {"points", std::move(points)},
          {"color", color},
          {"colors", json::array()},
          {"indices", json::array()}};
}

// Fan triangulation of each (convex) face of `p`, in the polytope's own frame.
json TrianglePoints(const Polytope& p) {
  json points = json::array();
  for (const auto& face : p.faces()) {
    for (size_t k = 1; k + 1 < face.size(); ++k) {
      points.push_back(Vec(p.vertices()[face[0]]));
      points.push_back(Vec(p.vertices()[face[k]]));
      points.push_back(Vec(p.vertices()[face[k + 1]]));
    }
  }
  return points;
}

// ZXY Euler angles (thesis (2.1)): R = Rz(yaw) Rx(roll) Ry(pitch).
Eigen::Quaterniond Attitude(const State& x) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(x[kYaw], Vec3::UnitZ()) *
                            Eigen::AngleAxisd(x[kRoll], Vec3::UnitX()) *
                            Eigen::AngleAxisd(x[kPitch], Vec3::UnitY()));
}

json StateJson(const State& x) {
  static const char* kNames[kNx] = {"x",    "y",     "z",   "vx", "vy", "vz",
                                    "roll", "pitch", "yaw", "p",  "q",  "r"};
  json j;
  for (int i = 0; i < kNx; ++i) j[kNames[i]] = R(x[i]);
  return j;
}

}  // namespace

McapSummary WriteRunMcap(const RunRecord& r, const RunSeries& s, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  McapWriter mcap(&out);
  const std::uint16_t scene_schema =
      mcap.AddSchema("foxglove.SceneUpdate", "jsonschema", SceneUpdateSchema());
  const std::uint16_t poses_schema =
      mcap.AddSchema("foxglove.PosesInFrame", "jsonschema", PosesInFrameSchema());
  const std::uint16_t metrics_schema =
      mcap.AddSchema("swarmpc.TickMetrics", "jsonschema", TickMetricsSchema());
  const std::uint16_t agent_schema =
      mcap.AddSchema("swarmpc.AgentState", "jsonschema", AgentStateSchema());
  const std::uint16_t world_ch = mcap.AddChannel(scene_schema, "/world/scene", "json");
  const std::uint16_t poses_ch = mcap.AddChannel(poses_schema, "/swarm/poses", "json");
  const std::uint16_t swarm_ch = mcap.AddChannel(scene_schema, "/swarm/scene", "json");
  const std::uint16_t metrics_ch = mcap.AddChannel(metrics_schema, "/swarm/metrics", "json");
  std::vector<std::uint16_t> agent_ch;
  for (const RunRecordAgent& a : r.agents) {
    agent_ch.push_back(mcap.AddChannel(agent_schema, "/agent/" + a.name + "/state", "json"));
  }
  const int n = s.num_agents;
  auto ns_of = [](double t) {
    return static_cast<std::uint64_t>(std::llround(std::max(0.0, t) * 1e9));
  };

  // The static world, once.
  {
    json entities = json::array();
    for (size_t o = 0; o < r.obstacles.size(); ++o) {
      const Polytope& p = r.obstacles[o];
      json e = Entity(std::string("obstacle/") + std::to_string(o), 0);
      e["triangles"].push_back({{"pose", Pose(Vec3::Zero())},
                                {"points", TrianglePoints(p)},
                                {"color", Color(0x74849a, 0.85)},
                                {"colors", json::array()},
                                {"indices", json::array()}});
      entities.push_back(e);
    }
    json bounds = Entity("world/bounds", 0);
    const Vec3 &lo = r.bounds_min, &hi = r.bounds_max;
    json edges = json::array();
    for (int c = 0; c < 8; ++c) {
      for (int axis = 0; axis < 3; ++axis) {
        if (c & (1 << axis)) continue;
        const int d = c | (1 << axis);
        auto corner = [&](int m) {
          return Vec3(m & 1 ? hi.x() : lo.x(), m & 2 ? hi.y() : lo.y(), m & 4 ? hi.z() : lo.z());
        };
        edges.push_back(Vec(corner(c)));
        edges.push_back(Vec(corner(d)));
      }
    }
    bounds["lines"].push_back(Lines(2, edges, 0.02, Color(0x888888, 0.6)));
    entities.push_back(bounds);
    for (const MovingObstacleSpec& o : r.moving_obstacles) {  // waypoint paths, faint
      if (o.path.size() < 2) continue;
      json points = json::array();
      for (const Vec3& p : o.path) points.push_back(Vec(p));
      json path = Entity("moving_path/" + o.name, 0);
      path["lines"].push_back(Lines(0, points, 0.02, Color(kMovingObstacleRgb, 0.35)));
      entities.push_back(path);
    }
    for (int i = 0; i < n; ++i) {
      json goal = Entity("goal/" + r.agents[i].name, 0);
      goal["cubes"].push_back({{"pose", Pose(r.agents[i].goal)},
                               {"size", Vec(Vec3::Constant(0.15))},
                               {"color", Color(AgentColorRgb(i), 0.9)}});
      entities.push_back(goal);
    }
    mcap.WriteMessage(world_ch, 0, 0,
                      json{{"deletions", json::array()}, {"entities", entities}}.dump());
  }

  // Moving obstacles' shapes in their own frame (triangles of a polytope body), once.
  const size_t num_moving = r.moving_obstacles.size();
  std::vector<json> moving_triangles(num_moving);
  for (size_t m = 0; m < num_moving; ++m) {
    if (r.moving_obstacles[m].shape == MovingObstacleSpec::Shape::kPolytope) {
      moving_triangles[m] = TrianglePoints(r.moving_obstacles[m].body);
    }
  }
  size_t moving_cursor = 0;  // moving samples are in tick order: the next unread one

  for (int k = 0; k < s.num_ticks; ++k) {
    const std::uint64_t ns = ns_of(s.time[k]);
    json poses = json::array(), entities = json::array();
    int fallbacks = 0;
    for (int i = 0; i < n; ++i) {
      const TrajectorySample& sample = r.samples[static_cast<size_t>(k) * n + i];
      const size_t idx = static_cast<size_t>(k) * n + i;
      const Eigen::Quaterniond q = Attitude(sample.truth);
      poses.push_back(Pose(s.position[idx], q));
      fallbacks += s.fallback[idx];
      json e = Entity("drone/" + r.agents[i].name, ns);
      const SafetyShape& shape = r.agents[i].shape;
      const Vec3 size = shape.type == SafetyShape::Type::kEllipsoid
                            ? Vec3(2 * shape.radii)
                            : Vec3::Constant(2 * shape.BoundingRadius());
      e["spheres"].push_back({{"pose", Pose(s.position[idx], q)},
                              {"size", Vec(size)},
                              {"color", Color(AgentColorRgb(i), 0.45)}});
      if (!sample.predicted_positions.empty()) {
        json points = json::array();
        points.push_back(Vec(s.position[idx]));
        for (const Vec3& p : sample.predicted_positions) points.push_back(Vec(p));
        e["lines"].push_back(Lines(0, points, 0.03, Color(AgentColorRgb(i), 0.9)));
      }
      entities.push_back(e);

      json state = {{"time_s", R(sample.time)},
                    {"agent", r.agents[i].name},
                    {"measured", StateJson(sample.measured)},
                    {"truth", StateJson(sample.truth)},
                    {"speed_m_s", R(s.speed[idx])},
                    {"command",
                     {{"thrust_n", R(sample.command[0])},
                      {"mx_nm", R(sample.command[1])},
                      {"my_nm", R(sample.command[2])},
                      {"mz_nm", R(sample.command[3])}}},
                    {"rotor_speeds_rad_s", json::array()},
                    {"rotor_fraction", R(s.rotor_fraction[idx])},
                    {"saturated", s.saturated[idx] != 0},
                    {"fallback", sample.fallback}};
      for (double w : sample.rotor_speeds) state["rotor_speeds_rad_s"].push_back(R(w));
      mcap.WriteMessage(agent_ch[i], ns, ns, state.dump());
    }
    // One entity per moving obstacle sampled at this tick: its shape at its true position.
    while (moving_cursor < r.moving_samples.size() &&
           r.moving_samples[moving_cursor].time < s.time[k] - 1e-6) {
      ++moving_cursor;
    }
    for (; moving_cursor < r.moving_samples.size() &&
           r.moving_samples[moving_cursor].time <= s.time[k] + 1e-6;
         ++moving_cursor) {
      const MovingObstacleSample& sample = r.moving_samples[moving_cursor];
      if (sample.obstacle < 0 || static_cast<size_t>(sample.obstacle) >= num_moving) continue;
      const MovingObstacleSpec& o = r.moving_obstacles[sample.obstacle];
      json e = Entity("moving/" + o.name, ns);
      const json color = Color(kMovingObstacleRgb, 0.85);
      if (o.shape == MovingObstacleSpec::Shape::kSphere) {
        e["spheres"].push_back({{"pose", Pose(sample.position)},
                                {"size", Vec(Vec3::Constant(2 * o.radius))},
                                {"color", color}});
      } else {
        e["triangles"].push_back({{"pose", Pose(sample.position)},
                                  {"points", moving_triangles[sample.obstacle]},
                                  {"color", color},
                                  {"colors", json::array()},
                                  {"indices", json::array()}});
      }
      entities.push_back(e);
    }
    mcap.WriteMessage(
        poses_ch, ns, ns,
        json{{"timestamp", Time(ns)}, {"frame_id", "world"}, {"poses", poses}}.dump());
    mcap.WriteMessage(swarm_ch, ns, ns,
                      json{{"deletions", json::array()}, {"entities", entities}}.dump());
    mcap.WriteMessage(metrics_ch, ns, ns,
                      json{{"time_s", R(s.time[k])},
                           {"min_agent_clearance_m", Num(s.min_agent_clearance[k])},
                           {"min_obstacle_clearance_m", Num(s.min_obstacle_clearance[k])},
                           {"step_wall_ms", R(s.step_wall_ms[k])},
                           {"solve_ms_max", R(s.solve_ms_max[k])},
                           {"saturated_drones", s.saturated_count[k]},
                           {"fallback_drones", fallbacks}}
                          .dump());
  }
  McapSummary summary;
  summary.messages = static_cast<long>(mcap.message_count());
  summary.channels = 4 + n;
  summary.schemas = 4;
  if (!mcap.Finish()) throw std::runtime_error("error writing " + path);
  return summary;
}

}  // namespace swarmpc
