// The `vehicle:` and `world:` sections of a scenario file (docs/scenario-format.md).
#include <optional>
#include <string>
#include <vector>

#include "../common/enum_names.h"
#include "scenario_sections.h"

namespace swarmpc::internal {

// --- vehicle -------------------------------------------------------------------------------------

namespace {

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

}  // namespace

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

namespace {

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

}  // namespace

const char* KindName(ObstacleSpec::Kind kind) {
  static constexpr EnumName<ObstacleSpec::Kind> kKindNames[] = {
      {ObstacleSpec::Kind::kBox, "box"},
      {ObstacleSpec::Kind::kPolytope, "polytope"},
      {ObstacleSpec::Kind::kHull, "hull"},
  };
  return NameIn(kKindNames, kind, "obstacle");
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

}  // namespace swarmpc::internal
