#include "swarmpc/report/html_report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "palette.h"
#include "report_assets.h"
#include "swarmpc/common/check.h"

namespace swarmpc {
namespace {

using nlohmann::json;

std::string Base64(const void* data, size_t size) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const std::uint32_t v = p[i] << 16 | p[i + 1] << 8 | p[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < size) {
    std::uint32_t v = p[i] << 16;
    if (i + 1 < size) v |= p[i + 1] << 8;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// Little-endian float32 array (NaN kept: the page treats it as a gap).
std::string F32(const std::vector<double>& v) {
  std::vector<float> f(v.begin(), v.end());
  static_assert(sizeof(float) == 4);
  return Base64(f.data(), f.size() * sizeof(float));
}

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// Every moving obstacle is drawn in this colour (as in the figures and the MCAP scene): apart
// from the drones' tab10 colours and the static obstacles' slate grey.
constexpr const char* kMovingObstacleColor = "#c2185b";

// A polytope for the page: its vertices and the faces with at least three of them.
json PolytopeMesh(const Polytope& p) {
  json vertices = json::array();
  for (const Vec3& v : p.vertices()) vertices.push_back(Vec(v));
  json faces = json::array();
  for (const auto& f : p.faces()) {
    if (f.size() >= 3) faces.push_back(f);
  }
  return {{"vertices", vertices}, {"faces", faces}};
}

// Replaces the first `{{key}}` in `page` by `value`.
void Fill(std::string* page, const std::string& key, const std::string& value) {
  const std::string marker = "{{" + key + "}}";
  const size_t at = page->find(marker);
  SWARMPC_CHECK(at != std::string::npos, "report template: no " + marker);
  page->replace(at, marker.size(), value);
}

// HTML-escapes text for the title.
std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

std::string RenderHtmlReport(const RunRecord& r, const RunSeries& s) {
  const int n = s.num_agents, ticks = s.num_ticks;
  json d;
  d["format"] = 1;
  d["scenario"] = {{"name", r.scenario},
                   {"description", r.description},
                   {"source", r.source},
                   {"controller", r.controller},
                   {"dt", r.dt},
                   {"horizon", r.horizon},
                   {"duration", r.duration},
                   {"goal_tolerance", r.goal_tolerance},
                   {"vehicle", r.vehicle},
                   {"rotors", r.rotors},
                   {"max_rotor_speed", r.max_rotor_speed}};
  try {
    d["metrics"] = json::parse(r.metrics_json);
  } catch (const json::exception&) {
    d["metrics"] = json::object();
  }
  json obstacles = json::array();
  for (const Polytope& p : r.obstacles) obstacles.push_back(PolytopeMesh(p));
  // Moving obstacles: shape about the reference point and waypoint path; their positions per
  // tick are `moving_position` below.
  json moving = json::array();
  for (const MovingObstacleSpec& o : r.moving_obstacles) {
    json shape = o.shape == MovingObstacleSpec::Shape::kSphere
                     ? json{{"type", "sphere"}, {"radius", o.radius}}
                     : json{{"type", "polytope"}, {"mesh", PolytopeMesh(o.body)}};
    json path = json::array();
    for (const Vec3& p : o.path) path.push_back(Vec(p));
    moving.push_back(
        {{"name", o.name}, {"color", kMovingObstacleColor}, {"shape", shape}, {"path", path}});
  }
  d["world"] = {{"bounds_min", Vec(r.bounds_min)},
                {"bounds_max", Vec(r.bounds_max)},
                {"obstacles", obstacles},
                {"moving_obstacles", moving}};
  json agents = json::array();
  for (int i = 0; i < n; ++i) {
    const RunRecordAgent& a = r.agents[i];
    json shape;
    switch (a.shape.type) {
      case SafetyShape::Type::kSphere:
        shape = {{"type", "sphere"}, {"radius", a.shape.radii.x()}};
        break;
      case SafetyShape::Type::kEllipsoid:
        shape = {{"type", "ellipsoid"}, {"radii", Vec(a.shape.radii)}};
        break;
      case SafetyShape::Type::kPrism:
        shape = {{"type", "prism"},
                 {"sides", a.shape.sides},
                 {"radius", a.shape.radii.x()},
                 {"half_height", a.shape.radii.z()}};
        break;
    }
    agents.push_back({{"name", a.name},
                      {"start", Vec(a.start)},
                      {"goal", Vec(a.goal)},
                      {"color", AgentColorHex(i)},
                      {"shape", shape}});
  }
  d["agents"] = agents;
  d["ticks"] = ticks;
  d["time"] = F32(s.time);

  std::vector<double> position(static_cast<size_t>(ticks) * n * 3);
  for (size_t i = 0; i < s.position.size(); ++i) {
    for (int c = 0; c < 3; ++c) position[3 * i + c] = s.position[i][c];
  }
  d["position"] = F32(position);
  // Moving obstacles' true positions [K][M][3], matched to the drones' ticks by time; NaN where
  // a tick has no sample (the page hides the obstacle there).
  const size_t num_moving = r.moving_obstacles.size();
  std::vector<double> moving_position(static_cast<size_t>(ticks) * num_moving * 3,
                                      std::numeric_limits<double>::quiet_NaN());
  {
    int k = 0;
    for (const MovingObstacleSample& m : r.moving_samples) {
      while (k < ticks && s.time[k] < m.time - 1e-6) ++k;
      if (k == ticks) break;
      if (std::abs(s.time[k] - m.time) > 1e-6 || m.obstacle < 0 ||
          static_cast<size_t>(m.obstacle) >= num_moving) {
        continue;
      }
      for (int c = 0; c < 3; ++c) {
        moving_position[(static_cast<size_t>(k) * num_moving + m.obstacle) * 3 + c] = m.position[c];
      }
    }
  }
  d["moving_position"] = F32(moving_position);
  d["speed"] = F32(s.speed);
  d["rotor_fraction"] = F32(s.rotor_fraction);
  d["saturated"] = Base64(s.saturated.data(), s.saturated.size());
  d["fallback"] = Base64(s.fallback.data(), s.fallback.size());
  d["min_agent_clearance"] = F32(s.min_agent_clearance);
  d["min_obstacle_clearance"] = F32(s.min_obstacle_clearance);
  d["step_wall_ms"] = F32(s.step_wall_ms);
  d["solve_ms_max"] = F32(s.solve_ms_max);
  d["solve_ms_all"] = F32(s.solve_ms_all);

  // Predicted horizons: int8 centimetre steps, starting from the (float32) drone position.
  size_t steps = 0;
  for (const TrajectorySample& sample : r.samples) {
    steps = std::max(steps, sample.predicted_positions.size());
  }
  std::vector<std::int8_t> horizon(static_cast<size_t>(ticks) * n * steps * 3, 0);
  std::vector<std::uint8_t> horizon_length(static_cast<size_t>(ticks) * n, 0);
  for (size_t idx = 0; idx < r.samples.size() && idx < horizon_length.size(); ++idx) {
    const auto& predicted = r.samples[idx].predicted_positions;
    horizon_length[idx] = static_cast<std::uint8_t>(std::min<size_t>(predicted.size(), 255));
    float current[3] = {static_cast<float>(s.position[idx].x()),
                        static_cast<float>(s.position[idx].y()),
                        static_cast<float>(s.position[idx].z())};
    for (size_t k = 0; k < predicted.size() && k < steps; ++k) {
      for (int c = 0; c < 3; ++c) {
        const double delta_cm = std::round((predicted[k][c] - current[c]) * 100.0);
        const int q = static_cast<int>(std::clamp(delta_cm, -127.0, 127.0));
        horizon[(idx * steps + k) * 3 + c] = static_cast<std::int8_t>(q);
        current[c] += static_cast<float>(q) / 100.0f;  // track what the page reconstructs
      }
    }
  }
  d["horizon_steps"] = steps;
  d["horizon"] = Base64(horizon.data(), horizon.size());
  d["horizon_length"] = Base64(horizon_length.data(), horizon_length.size());

  // The data block: JSON inside <script type="application/json">; '<' escaped so that no
  // string in it can close the tag.
  std::string data = d.dump();
  std::string safe;
  safe.reserve(data.size());
  for (char c : data) {
    if (c == '<') {
      safe += "\\u003c";
    } else {
      safe += c;
    }
  }
  std::string page = internal::kReportTemplate;
  Fill(&page, "TITLE", Escape("swarmpc report: " + r.scenario + " (" + r.controller + ")"));
  // The script goes in last so that placeholders inside it are never replaced.
  const size_t script_at = page.find("{{SCRIPT}}");
  SWARMPC_CHECK(script_at != std::string::npos, "report template: no {{SCRIPT}}");
  std::string tail = page.substr(script_at + std::strlen("{{SCRIPT}}"));
  page.resize(script_at);
  Fill(&page, "DATA", safe);
  page += internal::kReportScript;
  page += tail;
  return page;
}

}  // namespace swarmpc
