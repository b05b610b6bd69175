// Scenario format version 1: YAML → Scenario with strict validation (docs/scenario-format.md).
//
// The parser reads the document through two small helpers: `Context` (the file name, the applied
// `--set` overrides and typed scalar readers that throw ScenarioError naming file, line and
// dotted key) and `MapReader` (one mapping: duplicate and unknown keys, required and optional
// entries). Every node is looked up by iterating its mapping once, never with yaml-cpp's
// operator[] on a missing key, so no zombie node or InvalidNode exception can slip through.
#include "swarmpc/scenario/scenario_parser.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include "swarmpc/common/log.h"

namespace swarmpc {
namespace {

constexpr int kFormatVersion = 1;
/// dt must be an integer multiple of the physics step 1/rate within this tolerance [s].
constexpr double kDtMultipleTolerance = 1e-9;
/// Minimum physics rate [Hz] (mission §6 asks for ≥ 500 Hz in practice; 100 Hz is the floor).
constexpr double kMinPhysicsRate = 100.0;
/// Upper limit on the agents one generator may create (keeps the O(n²) checks cheap).
constexpr long long kMaxGeneratedAgents = 10000;
/// File name reported for errors that come from a `--set` override.
constexpr const char* kOverrideFile = "--set";

std::string FormatWhat(const std::string& file, int line, const std::string& key,
                       const std::string& message) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  out += ": ";
  if (!key.empty()) out += key + ": ";
  return out + message;
}

std::string ChildKey(const std::string& parent, std::string_view name) {
  return parent.empty() ? std::string(name) : parent + "." + std::string(name);
}

std::string ItemKey(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

std::string Num(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

std::string VecStr(const Vec3& v) {
  return "[" + Num(v.x()) + ", " + Num(v.y()) + ", " + Num(v.z()) + "]";
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

int LineOf(const YAML::Mark& mark) { return mark.line >= 0 ? mark.line + 1 : 0; }

int LineOf(const YAML::Node& node) { return node.IsDefined() ? LineOf(node.Mark()) : 0; }

/// Levenshtein distance, for "did you mean" hints on unknown keys.
int EditDistance(std::string_view a, std::string_view b) {
  std::vector<int> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    int diagonal = row[0];
    row[0] = static_cast<int>(i);
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

bool IsQuoted(const YAML::Node& node) {
  return node.Tag() == "!" || node.Tag() == "tag:yaml.org,2002:str";
}

std::string Describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar: {
      std::string text = node.Scalar();
      if (text.size() > 40) text = text.substr(0, 37) + "...";
      return (IsQuoted(node) ? "the string \"" : "\"") + text + "\"";
    }
    case YAML::NodeType::Undefined:
      break;
  }
  return "nothing";
}

/// Parses a YAML 1.2 core-schema float or integer; nullopt when `text` is not a number.
/// ".inf"/".nan" and C spellings ("inf", "nan") parse to non-finite values; out-of-range
/// magnitudes parse to ±infinity.
std::optional<double> ParseNumber(std::string_view text) {
  std::string_view body = text;
  bool negative = false;
  if (!body.empty() && (body.front() == '+' || body.front() == '-')) {
    negative = body.front() == '-';
    body.remove_prefix(1);
  }
  if (body == ".inf" || body == ".Inf" || body == ".INF") {
    return negative ? -HUGE_VAL : HUGE_VAL;
  }
  if (body == ".nan" || body == ".NaN" || body == ".NAN") return std::nan("");
  if (body.empty() || body.front() == '+' || body.front() == '-') return std::nullopt;
  double value = 0.0;
  const auto [end, ec] = std::from_chars(body.data(), body.data() + body.size(), value);
  if (end != body.data() + body.size()) return std::nullopt;
  if (ec == std::errc::result_out_of_range) {
    value = HUGE_VAL;
  } else if (ec != std::errc()) {
    return std::nullopt;
  }
  return negative ? -value : value;
}

enum class Range { kAny, kPositive, kNonNegative };

/// A `--set` override after it was applied: the dotted key in error-message form
/// ("agents[0].goal") and the text the user wrote.
struct AppliedOverride {
  std::string key;
  std::string text;
};

bool IsSameOrUnder(const std::string& key, const std::string& prefix) {
  if (key.size() < prefix.size() || key.compare(0, prefix.size(), prefix) != 0) return false;
  return key.size() == prefix.size() || key[prefix.size()] == '.' || key[prefix.size()] == '[';
}

bool IsValidName(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}

/// The file being parsed and typed readers for its scalars.
class Context {
 public:
  Context(std::string file, std::vector<AppliedOverride> overrides)
      : file_(std::move(file)), overrides_(std::move(overrides)) {}

  const std::string& file() const { return file_; }
  /// Whether `key` was written (or lies under a key written) by a `--set` override.
  bool FromOverride(const std::string& key) const {
    return std::any_of(overrides_.begin(), overrides_.end(),
                       [&](const AppliedOverride& o) { return IsSameOrUnder(key, o.key); });
  }

  /// Throws ScenarioError at `node`'s line. Errors at or under a key written by a `--set`
  /// override name the file "--set" (line 0) and quote the override; errors about a node that
  /// contains an overridden key keep the file and line and mention the override.
  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& message) const {
    FailAtLine(LineOf(node), key, message);
  }
  [[noreturn]] void FailAtLine(int line, const std::string& key, const std::string& message) const {
    for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
      if (IsSameOrUnder(key, it->key)) {
        throw ScenarioError(kOverrideFile, 0, key, message + " (from --set " + it->text + ")");
      }
    }
    for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
      if (!key.empty() && IsSameOrUnder(it->key, key)) {
        throw ScenarioError(file_, line, key, message + " (after --set " + it->text + ")");
      }
    }
    throw ScenarioError(file_, line, key, message);
  }

  double Number(const YAML::Node& node, const std::string& key, Range range = Range::kAny) const {
    std::optional<double> value;
    if (node.IsScalar() && !IsQuoted(node)) value = ParseNumber(node.Scalar());
    if (!value) {
      std::string hint;
      if (node.IsScalar() && IsQuoted(node) && ParseNumber(node.Scalar())) {
        hint = " (write numbers without quotes)";
      }
      Fail(node, key, "expected a number, got " + Describe(node) + hint);
    }
    if (!std::isfinite(*value)) Fail(node, key, "must be a finite number, got " + node.Scalar());
    if (range == Range::kPositive && !(*value > 0.0)) {
      Fail(node, key, "must be > 0, got " + Num(*value));
    }
    if (range == Range::kNonNegative && !(*value >= 0.0)) {
      Fail(node, key, "must be >= 0, got " + Num(*value));
    }
    return *value;
  }

  long long Integer(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && !IsQuoted(node)) {
      std::string_view text = node.Scalar();
      if (!text.empty() && text.front() == '+') text.remove_prefix(1);
      long long value = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (ec == std::errc() && end == text.data() + text.size()) return value;
      if (ec == std::errc::result_out_of_range) Fail(node, key, "integer out of range");
    }
    Fail(node, key, "expected an integer, got " + Describe(node));
  }

  std::uint64_t Unsigned(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && !IsQuoted(node)) {
      std::string_view text = node.Scalar();
      if (!text.empty() && text.front() == '+') text.remove_prefix(1);
      std::uint64_t value = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (ec == std::errc() && end == text.data() + text.size()) return value;
      if (ec == std::errc::result_out_of_range) Fail(node, key, "integer out of range");
    }
    Fail(node, key, "expected a non-negative integer, got " + Describe(node));
  }

  bool Bool(const YAML::Node& node, const std::string& key) const {
    if (node.IsScalar() && !IsQuoted(node)) {
      const std::string& text = node.Scalar();
      if (text == "true" || text == "True" || text == "TRUE") return true;
      if (text == "false" || text == "False" || text == "FALSE") return false;
    }
    Fail(node, key, "expected true or false, got " + Describe(node));
  }

  /// Any scalar, quoted or not.
  std::string String(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) Fail(node, key, "expected a string, got " + Describe(node));
    return node.Scalar();
  }

  /// A name: letters, digits, '_', '-', '.'; used in file names and reports.
  std::string Name(const YAML::Node& node, const std::string& key) const {
    std::string name = String(node, key);
    if (!IsValidName(name)) {
      Fail(node, key, "invalid name \"" + name + "\": use letters, digits, '_', '-' and '.' only");
    }
    return name;
  }

  const YAML::Node& List(const YAML::Node& node, const std::string& key,
                         const std::string& of) const {
    if (!node.IsSequence()) Fail(node, key, "expected a list of " + of + ", got " + Describe(node));
    return node;
  }

  template <int N>
  Eigen::Matrix<double, N, 1> Vector(const YAML::Node& node, const std::string& key,
                                     Range range = Range::kAny) const {
    const std::string what = "a list of " + std::to_string(N) + " numbers";
    if (!node.IsSequence()) Fail(node, key, "expected " + what + ", got " + Describe(node));
    if (node.size() != N) {
      Fail(node, key, "expected " + what + ", got " + std::to_string(node.size()) + " items");
    }
    Eigen::Matrix<double, N, 1> out;
    int i = 0;
    for (const auto& item : node) {
      out[i] = Number(item, ItemKey(key, static_cast<std::size_t>(i)), range);
      ++i;
    }
    return out;
  }

 private:
  std::string file_;
  std::vector<AppliedOverride> overrides_;
};

/// One YAML mapping: its entries in order, with duplicate keys rejected up front.
class MapReader {
 public:
  MapReader(const Context& ctx, const YAML::Node& node, std::string key,
            const std::string& expected = "a mapping")
      : ctx_(ctx), node_(node), key_(std::move(key)) {
    if (!node.IsMap()) ctx.Fail(node, key_, "expected " + expected + ", got " + Describe(node));
    for (const auto& entry : node) {
      const YAML::Node& name_node = entry.first;
      if (!name_node.IsScalar()) {
        ctx.Fail(name_node, key_, "keys must be plain names, got " + Describe(name_node));
      }
      const std::string name = name_node.Scalar();
      if (Find(name)) ctx.Fail(name_node, Key(name), "duplicate key");
      entries_.push_back({name, name_node, entry.second});
    }
  }

  /// Drops the file's entries not in `allowed` (those written by a `--set` override stay, for
  /// `Allow` to reject) and returns their keys.
  std::vector<std::string> DropFileKeysNotIn(const std::vector<std::string>& allowed) {
    std::vector<std::string> dropped;
    std::erase_if(entries_, [&](const Entry& entry) {
      if (std::find(allowed.begin(), allowed.end(), entry.name) != allowed.end()) return false;
      const std::string key = Key(entry.name);
      if (ctx_.FromOverride(key)) return false;
      dropped.push_back(ctx_.file() + ":" + std::to_string(LineOf(entry.name_node)) + ": " + key);
      return true;
    });
    return dropped;
  }

  /// Rejects every key not in `allowed`; `hint` is appended to the message.
  void Allow(const std::vector<std::string>& allowed, const std::string& hint = "") const {
    for (const Entry& entry : entries_) {
      if (std::find(allowed.begin(), allowed.end(), entry.name) != allowed.end()) continue;
      std::string message = "unknown key";
      std::string best;
      int best_distance = 3;
      for (const std::string& candidate : allowed) {
        const int distance = EditDistance(entry.name, candidate);
        if (distance < best_distance) {
          best_distance = distance;
          best = candidate;
        }
      }
      if (!best.empty()) message += " (did you mean '" + best + "'?)";
      message += "; allowed here: " + Join(allowed) + hint;
      ctx_.Fail(entry.name_node, Key(entry.name), message);
    }
  }

  const YAML::Node* Find(std::string_view name) const {
    for (const Entry& entry : entries_) {
      if (entry.name == name) return &entry.value;
    }
    return nullptr;
  }
  bool Has(std::string_view name) const { return Find(name) != nullptr; }
  /// A required entry (ScenarioError "missing required key" at the mapping's line).
  const YAML::Node& Get(std::string_view name) const {
    const YAML::Node* value = Find(name);
    if (!value) ctx_.Fail(node_, Key(name), "missing required key");
    return *value;
  }
  std::string Key(std::string_view name) const { return ChildKey(key_, name); }
  const std::string& key() const { return key_; }
  const YAML::Node& node() const { return node_; }
  std::size_t size() const { return entries_.size(); }
  const std::string& first_name() const { return entries_.front().name; }

  // Optional entries: `out` keeps its default when the key is absent.
  void Read(std::string_view name, double* out, Range range = Range::kAny) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.Number(*value, Key(name), range);
  }
  void Read(std::string_view name, bool* out) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.Bool(*value, Key(name));
  }
  void Read(std::string_view name, std::string* out) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.String(*value, Key(name));
  }
  template <int N>
  void Read(std::string_view name, Eigen::Matrix<double, N, 1>* out,
            Range range = Range::kAny) const {
    if (const YAML::Node* value = Find(name)) *out = ctx_.Vector<N>(*value, Key(name), range);
  }

 private:
  struct Entry {
    std::string name;
    YAML::Node name_node;
    YAML::Node value;
  };
  const Context& ctx_;
  YAML::Node node_;
  std::string key_;
  std::vector<Entry> entries_;
};

// --- vehicle -------------------------------------------------------------------------------------

VehicleParams PresetByName(const Context& ctx, const YAML::Node& node, const std::string& key) {
  const std::string name = ctx.String(node, key);
  std::optional<VehicleParams> preset = VehiclePreset(name);
  if (!preset) {
    ctx.Fail(node, key,
             "unknown vehicle preset '" + name + "'; known: " + Join(VehiclePresetNames()));
  }
  return *preset;
}

std::vector<Rotor> ParseRotors(const Context& ctx, const YAML::Node& node, const std::string& key) {
  ctx.List(node, key, "rotors");
  if (node.size() == 0) ctx.Fail(node, key, "needs at least one rotor");
  std::vector<Rotor> rotors;
  for (const auto& item : node) {
    MapReader m(ctx, item, ItemKey(key, rotors.size()));
    m.Allow({"position", "direction"});
    Rotor rotor;
    rotor.position = ctx.Vector<3>(m.Get("position"), m.Key("position"));
    const long long direction = ctx.Integer(m.Get("direction"), m.Key("direction"));
    if (direction != 1 && direction != -1) {
      ctx.Fail(m.Get("direction"), m.Key("direction"),
               "must be 1 (counter-clockwise seen from above) or -1 (clockwise), got " +
                   std::to_string(direction));
    }
    rotor.direction = static_cast<int>(direction);
    rotors.push_back(rotor);
  }
  return rotors;
}

VehicleParams ParseVehicle(const Context& ctx, const YAML::Node& node, const std::string& key) {
  VehicleParams vehicle;
  if (node.IsScalar()) {
    vehicle = PresetByName(ctx, node, key);
  } else {
    MapReader m(ctx, node, key, "a preset name or a mapping");
    m.Allow({"preset", "name", "mass", "inertia", "force_constant", "moment_constant",
             "motor_time_constant", "max_rotor_speed", "min_rotor_speed", "body_radius", "drag",
             "rotors"});
    vehicle =
        m.Has("preset") ? PresetByName(ctx, m.Get("preset"), m.Key("preset")) : FireflyParams();
    if (m.Has("name")) vehicle.name = ctx.Name(m.Get("name"), m.Key("name"));
    m.Read("mass", &vehicle.mass, Range::kPositive);
    m.Read("inertia", &vehicle.inertia, Range::kPositive);
    m.Read("force_constant", &vehicle.force_constant, Range::kPositive);
    m.Read("moment_constant", &vehicle.moment_constant, Range::kPositive);
    m.Read("motor_time_constant", &vehicle.motor_time_constant, Range::kNonNegative);
    m.Read("max_rotor_speed", &vehicle.max_rotor_speed, Range::kPositive);
    m.Read("min_rotor_speed", &vehicle.min_rotor_speed, Range::kNonNegative);
    m.Read("body_radius", &vehicle.body_radius, Range::kPositive);
    m.Read("drag", &vehicle.drag, Range::kNonNegative);
    if (m.Has("rotors")) vehicle.rotors = ParseRotors(ctx, m.Get("rotors"), m.Key("rotors"));
  }
  std::string error;
  if (!vehicle.IsValid(&error)) ctx.Fail(node, key, "invalid vehicle: " + error);
  return vehicle;
}

// --- world ---------------------------------------------------------------------------------------

const char* KindName(ObstacleSpec::Kind kind) {
  switch (kind) {
    case ObstacleSpec::Kind::kBox:
      return "box";
    case ObstacleSpec::Kind::kPolytope:
      return "polytope";
    case ObstacleSpec::Kind::kHull:
      return "hull";
  }
  return "obstacle";
}

ObstacleSpec ParseObstacle(const Context& ctx, const YAML::Node& node, const std::string& key) {
  MapReader entry(ctx, node, key, "a mapping with one of box, polytope, hull");
  entry.Allow({"box", "polytope", "hull"});
  if (entry.size() != 1) {
    ctx.Fail(
        node, key,
        "an obstacle has exactly one of box, polytope, hull; got " + std::to_string(entry.size()));
  }
  const std::string kind = entry.first_name();
  MapReader m(ctx, entry.Get(kind), entry.Key(kind));
  ObstacleSpec obstacle;
  if (kind == "box") {
    m.Allow({"center", "size", "yaw"});
    const Vec3 center = ctx.Vector<3>(m.Get("center"), m.Key("center"));
    const Vec3 size = ctx.Vector<3>(m.Get("size"), m.Key("size"), Range::kPositive);
    double yaw = 0.0;
    m.Read("yaw", &yaw);
    obstacle.kind = ObstacleSpec::Kind::kBox;
    obstacle.shape = Polytope::Box(center, size, yaw);
  } else if (kind == "polytope") {
    m.Allow({"A", "b"});
    const YAML::Node& a_node = ctx.List(m.Get("A"), m.Key("A"), "rows [a_x, a_y, a_z]");
    const YAML::Node& b_node = ctx.List(m.Get("b"), m.Key("b"), "numbers");
    Eigen::MatrixX3d A(static_cast<Eigen::Index>(a_node.size()), 3);
    Eigen::VectorXd b(static_cast<Eigen::Index>(b_node.size()));
    Eigen::Index i = 0;
    for (const auto& row : a_node) {
      A.row(i) = ctx.Vector<3>(row, ItemKey(m.Key("A"), static_cast<std::size_t>(i))).transpose();
      ++i;
    }
    i = 0;
    for (const auto& value : b_node) {
      b[i] = ctx.Number(value, ItemKey(m.Key("b"), static_cast<std::size_t>(i)));
      ++i;
    }
    if (A.rows() != b.size()) {
      ctx.Fail(b_node, m.Key("b"),
               "has " + std::to_string(b.size()) + " entries but A has " +
                   std::to_string(A.rows()) + " rows");
    }
    std::string error;
    std::optional<Polytope> polytope = Polytope::FromHalfspaces(A, b, &error);
    if (!polytope) ctx.Fail(m.node(), m.key(), "invalid polytope {p : A p <= b}: " + error);
    obstacle.kind = ObstacleSpec::Kind::kPolytope;
    obstacle.shape = *polytope;
  } else {
    m.Allow({"vertices"});
    const YAML::Node& v_node = ctx.List(m.Get("vertices"), m.Key("vertices"), "points [x, y, z]");
    std::vector<Vec3> vertices;
    for (const auto& point : v_node) {
      vertices.push_back(ctx.Vector<3>(point, ItemKey(m.Key("vertices"), vertices.size())));
    }
    if (vertices.size() < 4) {
      ctx.Fail(v_node, m.Key("vertices"),
               "degenerate hull: needs at least 4 points, got " + std::to_string(vertices.size()));
    }
    std::string error;
    std::optional<Polytope> hull = Polytope::ConvexHull(vertices, &error);
    if (!hull) ctx.Fail(v_node, m.Key("vertices"), "degenerate hull: " + error);
    obstacle.kind = ObstacleSpec::Kind::kHull;
    obstacle.shape = *hull;
  }
  return obstacle;
}

/// One entry of `world.moving_obstacles` (docs/scenario-format.md).
MovingObstacleSpec ParseMovingObstacle(const Context& ctx, const YAML::Node& node,
                                       const std::string& key, std::size_t index) {
  MapReader m(ctx, node, key, "a mapping with a shape (sphere, box, hull) and a path");
  m.Allow({"name", "sphere", "box", "hull", "path", "speed", "deviation"});
  MovingObstacleSpec o;
  o.name = "moving" + std::to_string(index);
  if (const YAML::Node* name = m.Find("name")) o.name = ctx.Name(*name, m.Key("name"));
  int shapes = 0;
  for (const char* kind : {"sphere", "box", "hull"}) shapes += m.Has(kind) ? 1 : 0;
  if (shapes != 1) {
    ctx.Fail(node, key,
             "a moving obstacle has exactly one shape of sphere, box, hull; got " +
                 std::to_string(shapes));
  }
  if (const YAML::Node* sphere = m.Find("sphere")) {
    MapReader sm(ctx, *sphere, m.Key("sphere"));
    sm.Allow({"radius"});
    o.shape = MovingObstacleSpec::Shape::kSphere;
    o.radius = ctx.Number(sm.Get("radius"), sm.Key("radius"), Range::kPositive);
    o.body = Polytope::Box(Vec3::Zero(), Vec3::Constant(2.0 * o.radius));
  } else if (const YAML::Node* box = m.Find("box")) {
    MapReader bm(ctx, *box, m.Key("box"));
    bm.Allow({"size", "yaw"});
    const Vec3 size = ctx.Vector<3>(bm.Get("size"), bm.Key("size"), Range::kPositive);
    double yaw = 0.0;
    bm.Read("yaw", &yaw);
    o.shape = MovingObstacleSpec::Shape::kPolytope;
    o.body = Polytope::Box(Vec3::Zero(), size, yaw);
    o.radius = 0.5 * size.norm();
  } else {
    const YAML::Node& hull = *m.Find("hull");
    MapReader hm(ctx, hull, m.Key("hull"));
    hm.Allow({"vertices"});
    const YAML::Node& v_node =
        ctx.List(hm.Get("vertices"), hm.Key("vertices"), "points [x, y, z] about the reference");
    std::vector<Vec3> vertices;
    for (const auto& point : v_node) {
      vertices.push_back(ctx.Vector<3>(point, ItemKey(hm.Key("vertices"), vertices.size())));
    }
    std::string error;
    std::optional<Polytope> body =
        vertices.size() >= 4 ? Polytope::ConvexHull(vertices, &error) : std::nullopt;
    if (!body) {
      ctx.Fail(v_node, hm.Key("vertices"),
               "degenerate hull" +
                   (error.empty() ? std::string(": needs at least 4 points") : ": " + error));
    }
    o.shape = MovingObstacleSpec::Shape::kPolytope;
    o.body = *body;
    o.radius = o.body.bounding_radius() + o.body.center().norm();
  }
  const YAML::Node& path = ctx.List(m.Get("path"), m.Key("path"), "waypoints [x, y, z]");
  for (const auto& point : path) {
    o.path.push_back(ctx.Vector<3>(point, ItemKey(m.Key("path"), o.path.size())));
  }
  if (o.path.empty()) ctx.Fail(path, m.Key("path"), "needs at least one waypoint");
  m.Read("speed", &o.speed, Range::kNonNegative);
  if (const YAML::Node* dev = m.Find("deviation")) {
    MapReader dm(ctx, *dev, m.Key("deviation"));
    dm.Allow({"model", "sigma", "time_constant", "planar"});
    if (const YAML::Node* model = dm.Find("model")) {
      const std::string name = ctx.String(*model, dm.Key("model"));
      if (name == "ou") {
        o.deviation = MovingObstacleSpec::Deviation::kOrnsteinUhlenbeck;
      } else if (name == "random-walk") {
        o.deviation = MovingObstacleSpec::Deviation::kRandomWalk;
      } else if (name == "none") {
        o.deviation = MovingObstacleSpec::Deviation::kNone;
      } else {
        ctx.Fail(*model, dm.Key("model"),
                 "unknown deviation model '" + name + "'; known: ou, random-walk, none");
      }
    }
    dm.Read("sigma", &o.sigma, Range::kNonNegative);
    dm.Read("time_constant", &o.time_constant, Range::kPositive);
    dm.Read("planar", &o.planar);
  }
  return o;
}

WorldSpec ParseWorld(const Context& ctx, const YAML::Node& node) {
  MapReader m(ctx, node, "world");
  m.Allow({"bounds", "obstacles", "moving_obstacles"});
  WorldSpec world;
  if (const YAML::Node* bounds_node = m.Find("bounds")) {
    MapReader bounds(ctx, *bounds_node, m.Key("bounds"));
    bounds.Allow({"min", "max"});
    bounds.Read("min", &world.bounds_min);
    bounds.Read("max", &world.bounds_max);
    if (!(world.bounds_min.array() < world.bounds_max.array()).all()) {
      ctx.Fail(*bounds_node, m.Key("bounds"),
               "min must be < max on every axis; got min " + VecStr(world.bounds_min) + ", max " +
                   VecStr(world.bounds_max));
    }
  }
  if (const YAML::Node* obstacles = m.Find("obstacles")) {
    ctx.List(*obstacles, m.Key("obstacles"), "obstacles");
    for (const auto& item : *obstacles) {
      world.obstacles.push_back(
          ParseObstacle(ctx, item, ItemKey(m.Key("obstacles"), world.obstacles.size())));
    }
  }
  if (const YAML::Node* moving = m.Find("moving_obstacles")) {
    ctx.List(*moving, m.Key("moving_obstacles"), "moving obstacles");
    for (const auto& item : *moving) {
      const std::size_t index = world.moving_obstacles.size();
      const std::string item_key = ItemKey(m.Key("moving_obstacles"), index);
      world.moving_obstacles.push_back(ParseMovingObstacle(ctx, item, item_key, index));
      for (std::size_t w = 0; w < world.moving_obstacles.back().path.size(); ++w) {
        const Vec3& p = world.moving_obstacles.back().path[w];
        if (!((p.array() >= world.bounds_min.array()).all() &&
              (p.array() <= world.bounds_max.array()).all())) {
          ctx.Fail(item, ItemKey(ChildKey(item_key, "path"), w),
                   "waypoint " + VecStr(p) + " is outside the world bounds");
        }
      }
    }
  }
  return world;
}

// --- controller ----------------------------------------------------------------------------------

/// Reads one key under `controller:` into the spec.
using ControllerKeyParser = void (*)(const Context& ctx, const YAML::Node& node,
                                     const std::string& key, ControllerSpec* spec);

struct ControllerKey {
  std::string_view name;
  ControllerKeyParser parse;
  /// Controller types that accept the key; empty: all.
  std::vector<std::string_view> types;
};

/// The keys allowed under `controller:` besides `type`. A new controller adds its keys here
/// (restricted to its types) together with the ControllerSpec fields they fill.
const std::vector<ControllerKey>& ControllerKeys() {
  static const std::vector<ControllerKey> keys = {
      {"dt",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->dt = ctx.Number(node, key, Range::kPositive);
       },
       {}},
      {"horizon",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const long long horizon = ctx.Integer(node, key);
         if (horizon < 1 || horizon > 100000) {
           ctx.Fail(node, key, "must be an integer >= 1, got " + std::to_string(horizon));
         }
         s->horizon = static_cast<int>(horizon);
       },
       {}},
      {"solver",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->solver = ctx.Name(node, key);
         if (s->solver != "riccati" && s->solver != "ipopt") {
           ctx.Fail(node, key, "unknown QP solver '" + s->solver + "' (known: riccati, ipopt)");
         }
       },
       {}},
      {"discretization",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const std::string method = ctx.String(node, key);
         if (method == "zoh") {
           s->discretization = Discretization::kZeroOrderHold;
         } else if (method == "euler") {
           s->discretization = Discretization::kForwardEuler;
         } else {
           ctx.Fail(node, key, "unknown discretization '" + method + "'; known: zoh, euler");
         }
       },
       {}},
      {"terminal_cost",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const std::string kind = ctx.String(node, key);
         if (kind == "lqr") {
           s->terminal_cost = TerminalCost::kLqr;
         } else if (kind == "stage") {
           s->terminal_cost = TerminalCost::kStage;
         } else {
           ctx.Fail(node, key, "unknown terminal cost '" + kind + "'; known: lqr, stage");
         }
       },
       {}},
      {"time_budget",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->solver_time_budget_s = ctx.Number(node, key, Range::kNonNegative);
       },
       {}},
      {"weights",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"Q", "R"});
         m.Read("Q", &s->q_diag, Range::kNonNegative);
         m.Read("R", &s->r_diag, Range::kPositive);
       },
       {}},
      {"limits",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"velocity", "angle", "rate", "input"});
         m.Read("velocity", &s->limits.velocity, Range::kPositive);
         m.Read("angle", &s->limits.angle, Range::kPositive);
         m.Read("rate", &s->limits.rate, Range::kPositive);
         m.Read("input", &s->limits.input, Range::kPositive);
       },
       {}},
      // --- centralised OBCA MPC (docs/centralized.md) ---
      {"method",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const std::string method = ctx.String(node, key);
         if (method != "sqp" && method != "ipopt") {
           ctx.Fail(node, key, "unknown method '" + method + "'; known: sqp, ipopt");
         }
         s->centralized.method = method;
       },
       {"centralized"}},
      {"sqp",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"iterations", "tolerance"});
         if (const YAML::Node* it = m.Find("iterations")) {
           const long long n = ctx.Integer(*it, m.Key("iterations"));
           if (n < 1 || n > 1000) {
             ctx.Fail(*it, m.Key("iterations"),
                      "must be an integer in 1..1000, got " + std::to_string(n));
           }
           s->centralized.sqp_iterations = static_cast<int>(n);
         }
         m.Read("tolerance", &s->centralized.sqp_tolerance, Range::kPositive);
       },
       {"centralized"}},
      {"obstacle_margin",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->centralized.obstacle_margin = ctx.Number(node, key, Range::kNonNegative);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"agent_margin",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         s->centralized.agent_margin = ctx.Number(node, key, Range::kNonNegative);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"downwash",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"sides", "radius", "half_height"});
         if (const YAML::Node* sides = m.Find("sides")) {
           const long long n = ctx.Integer(*sides, m.Key("sides"));
           if (n < 3 || n > 64) {
             ctx.Fail(*sides, m.Key("sides"),
                      "must be an integer in 3..64, got " + std::to_string(n));
           }
           s->centralized.prism_sides = static_cast<int>(n);
         }
         m.Read("radius", &s->centralized.prism_radius, Range::kPositive);
         m.Read("half_height", &s->centralized.prism_half_height, Range::kPositive);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"collision_penalty",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"l2", "l1"});
         m.Read("l2", &s->centralized.collision_l2, Range::kNonNegative);
         m.Read("l1", &s->centralized.collision_l1, Range::kNonNegative);
       },
       {"centralized", "centralized-joint", "obca-risk"}},
      {"threads",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         const long long n = ctx.Integer(node, key);
         if (n < 0 || n > 1024) {
           ctx.Fail(node, key,
                    "must be an integer in 0..1024 (0: one per core), got " + std::to_string(n));
         }
         s->threads = static_cast<int>(n);
       },
       {}},
      // --- risk-aware constraints (docs/risk.md) ---
      {"risk",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         m.Allow({"type", "alpha", "theta", "samples", "max_margin"});
         RiskSpec& r = s->risk;
         if (const YAML::Node* type = m.Find("type")) {
           const std::string name = ctx.String(*type, m.Key("type"));
           if (name == "deterministic") {
             r.type = RiskType::kDeterministic;
           } else if (name == "chance") {
             r.type = RiskType::kChance;
           } else if (name == "cvar") {
             r.type = RiskType::kCvar;
           } else if (name == "dr-cvar") {
             r.type = RiskType::kDrCvar;
           } else {
             ctx.Fail(
                 *type, m.Key("type"),
                 "unknown risk type '" + name + "'; known: deterministic, chance, cvar, dr-cvar");
           }
         }
         if (const YAML::Node* alpha = m.Find("alpha")) {
           r.alpha = ctx.Number(*alpha, m.Key("alpha"));
           if (!(r.alpha > 0.0 && r.alpha < 1.0)) {
             ctx.Fail(*alpha, m.Key("alpha"), "must be in (0, 1), got " + Num(r.alpha));
           }
         }
         m.Read("theta", &r.theta, Range::kNonNegative);
         if (const YAML::Node* samples = m.Find("samples")) {
           const long long n = ctx.Integer(*samples, m.Key("samples"));
           if (n < 1 || n > 1000) {
             ctx.Fail(*samples, m.Key("samples"),
                      "must be an integer in 1..1000, got " + std::to_string(n));
           }
           r.samples = static_cast<int>(n);
         }
         m.Read("max_margin", &r.max_margin, Range::kNonNegative);
       },
       {"orca-mpc", "obca-risk"}},
      // --- decentralised ORCA controllers (docs/orca.md) ---
      {"orca",
       [](const Context& ctx, const YAML::Node& node, const std::string& key, ControllerSpec* s) {
         MapReader m(ctx, node, key);
         const std::vector<std::string> all = {
             "tau",           "tau_min",         "agent_margin",
             "z_scale",       "sensing_radius",  "max_neighbors",
             "share_plans",   "penalty",         "obstacle_margin",
             "max_obstacles", "right_hand_bias", "planner_resolution"};
         if (s->type == "obca-risk") {
           // obca-risk uses only how far a drone senses, how many neighbours and plan sharing;
           // the other ORCA settings would be silently ignored, so they are errors — unless the
           // type was changed by --controller / --set: then the file's are dropped, with a
           // warning.
           const std::vector<std::string> used = {"sensing_radius", "max_neighbors", "share_plans"};
           if (ctx.FromOverride("controller.type")) {
             for (const std::string& dropped : m.DropFileKeysNotIn(used)) {
               Log(LogLevel::kWarning, dropped +
                                           ": not used by controller type obca-risk (set by "
                                           "an override); ignored");
             }
           }
           for (const std::string& name : all) {
             if (std::find(used.begin(), used.end(), name) != used.end()) continue;
             if (const YAML::Node* v = m.Find(name)) {
               ctx.Fail(*v, m.Key(name),
                        "an ORCA setting that controller type obca-risk does not use (it reads "
                        "only orca.sensing_radius, orca.max_neighbors and orca.share_plans; its "
                        "margins are controller.agent_margin and controller.obstacle_margin)");
             }
           }
           m.Allow(used, " (for controller type obca-risk)");
         } else {
           m.Allow(all);
         }
         OrcaSpec& o = s->orca;
         m.Read("tau", &o.tau, Range::kPositive);
         m.Read("tau_min", &o.tau_min, Range::kPositive);
         if (o.tau_min > o.tau) {
           // At the key the user wrote: tau_min when given, else tau (below the default floor).
           const char* at = m.Find("tau_min") ? "tau_min" : "tau";
           ctx.Fail(*m.Find(at), m.Key(at),
                    "tau_min (" + Num(o.tau_min) + ") must be <= tau (" + Num(o.tau) + ")" +
                        (m.Find("tau_min") ? "" : "; lower tau_min too"));
         }
         m.Read("agent_margin", &o.agent_margin, Range::kNonNegative);
         if (const YAML::Node* z = m.Find("z_scale")) {
           o.z_scale = ctx.Number(*z, m.Key("z_scale"));
           if (!(o.z_scale >= 1.0 && o.z_scale <= 10.0)) {
             ctx.Fail(*z, m.Key("z_scale"), "must be in [1, 10], got " + Num(o.z_scale));
           }
         }
         m.Read("sensing_radius", &o.sensing_radius, Range::kPositive);
         auto integer = [&](const char* name, int lo, int hi, int* out) {
           if (const YAML::Node* v = m.Find(name)) {
             const long long n = ctx.Integer(*v, m.Key(name));
             if (n < lo || n > hi) {
               ctx.Fail(*v, m.Key(name),
                        "must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi) +
                            ", got " + std::to_string(n));
             }
             *out = static_cast<int>(n);
           }
         };
         integer("max_neighbors", 1, 64, &o.max_neighbors);
         integer("max_obstacles", 0, 64, &o.max_obstacles);
         m.Read("share_plans", &o.share_plans);
         if (const YAML::Node* p = m.Find("penalty")) {
           MapReader pm(ctx, *p, m.Key("penalty"));
           pm.Allow({"l2", "l1"});
           pm.Read("l2", &o.slack_l2, Range::kNonNegative);
           pm.Read("l1", &o.slack_l1, Range::kNonNegative);
           if (o.slack_l2 + o.slack_l1 <= 0) {
             ctx.Fail(*p, m.Key("penalty"), "l2 and l1 must not both be 0 (ORCA rows are soft)");
           }
         }
         m.Read("obstacle_margin", &o.obstacle_margin, Range::kNonNegative);
         if (const YAML::Node* b = m.Find("right_hand_bias")) {
           o.right_hand_bias = ctx.Number(*b, m.Key("right_hand_bias"));
           if (!(o.right_hand_bias >= 0.0 && o.right_hand_bias < 0.5)) {
             ctx.Fail(*b, m.Key("right_hand_bias"),
                      "must be in [0, 0.5) rad, got " + Num(o.right_hand_bias));
           }
         }
         m.Read("planner_resolution", &o.planner_resolution, Range::kPositive);
       },
       {"orca-mpc", "orca", "obca-risk"}},
  };
  return keys;
}

ControllerSpec ParseController(const Context& ctx, MapReader m) {
  ControllerSpec spec;
  if (m.Has("type")) {
    spec.type = ctx.String(m.Get("type"), m.Key("type"));
    const std::vector<std::string> known = KnownControllerTypes();
    if (std::find(known.begin(), known.end(), spec.type) == known.end()) {
      ctx.Fail(m.Get("type"), m.Key("type"),
               "unknown controller type '" + spec.type + "'; known: " + Join(known));
    }
  }
  // obca-risk predicts its neighbours from their shared plans unless `orca.share_plans` says
  // otherwise (Algorithm 1's predictions from the neighbours' last solutions): at constant
  // velocity, drones meeting head-on each plan into the gap the other is predicted to leave
  // (hexagon-swap collides).
  if (spec.type == "obca-risk") spec.orca.share_plans = true;
  std::vector<std::string> allowed = {"type"};
  for (const ControllerKey& key : ControllerKeys()) {
    if (key.types.empty() ||
        std::find(key.types.begin(), key.types.end(), spec.type) != key.types.end()) {
      allowed.emplace_back(key.name);
    }
  }
  if (m.Has("type") && ctx.FromOverride(m.Key("type"))) {
    // The type was changed by --controller / --set: the file's settings of its own type that
    // the new one does not use are dropped, with a warning (an override's are still errors).
    for (const std::string& dropped : m.DropFileKeysNotIn(allowed)) {
      Log(LogLevel::kWarning, dropped + ": not used by controller type " + spec.type +
                                  " (set by an override); ignored");
    }
  }
  m.Allow(allowed, " (for controller type " + spec.type + ")");
  for (const ControllerKey& key : ControllerKeys()) {
    if (const YAML::Node* node = m.Find(key.name)) {
      key.parse(ctx, *node, m.Key(key.name), &spec);
    }
  }
  return spec;
}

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

/// An agent and where it was written, for error messages.
struct AgentEntry {
  AgentSpec spec;
  std::string key;  ///< "agents[i]": the explicit agent or the generator that made it
  YAML::Node node;  ///< that entry
  bool generated = false;
  YAML::Node name_node, start_node, goal_node;  ///< explicit agents only
};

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
  top.Allow({"version", "name", "description", "duration", "goal_tolerance", "vehicle", "world",
             "agents", "controller", "simulation"});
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
  top.Read("goal_tolerance", &scenario.goal_tolerance, Range::kPositive);
  scenario.vehicle =
      top.Has("vehicle") ? ParseVehicle(ctx, top.Get("vehicle"), "vehicle") : FireflyParams();
  if (top.Has("world")) scenario.world = ParseWorld(ctx, top.Get("world"));

  std::optional<MapReader> controller_map;
  if (top.Has("controller")) {
    controller_map.emplace(ctx, top.Get("controller"), "controller");
    scenario.controller = ParseController(ctx, *controller_map);
  }
  std::optional<MapReader> sim_map;
  if (top.Has("simulation")) {
    sim_map.emplace(ctx, top.Get("simulation"), "simulation");
    scenario.simulation = ParseSimulation(ctx, *sim_map);
  }
  CheckControlPeriod(ctx, scenario.controller, scenario.simulation,
                     controller_map ? &*controller_map : nullptr, sim_map ? &*sim_map : nullptr,
                     root);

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
      std::from_chars(segment.data(), segment.data() + segment.size(), index);
      if (index >= current.size()) {
        fail(ItemKey(path, index), "index " + std::to_string(index) +
                                       " is past the end of the list (" +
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
  return {"tracking", "orca-mpc", "orca", "centralized", "centralized-joint", "obca-risk"};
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
