// The built-in scenarios (their geometry as the docs state it) and the peer missions under
// bench/missions/: every file parses with the settings its README gives.
#include "swarmpc/scenario/builtin_scenarios.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc {
namespace {

constexpr const char* kMinimal = R"(version: 1
name: t
agents:
  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}
)";

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(BuiltinScenariosTest, EveryBuiltinParsesAndMatchesItsFile) {
  const std::vector<BuiltinScenarioInfo> builtins = BuiltinScenarios();
  std::set<std::string> names;
  for (const BuiltinScenarioInfo& info : builtins) {
    SCOPED_TRACE(info.name);
    names.insert(info.name);
    EXPECT_FALSE(info.description.empty());
    EXPECT_EQ(info.description.find('\n'), std::string::npos);
    const Scenario s = LoadScenario(info.name);
    EXPECT_EQ(s.name, info.name);
    EXPECT_EQ(s.description, info.description);
    EXPECT_EQ(s.source, "builtin:" + info.name);
    const std::filesystem::path file =
        std::filesystem::path(SWARMPC_SOURCE_DIR) / "scenarios" / (info.name + ".yaml");
    EXPECT_EQ(BuiltinScenarioYaml(info.name).value_or(""), ReadFile(file));
  }
  // Every file in scenarios/ is embedded.
  std::set<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(
           std::filesystem::path(SWARMPC_SOURCE_DIR) / "scenarios")) {
    if (entry.path().extension() == ".yaml") files.insert(entry.path().stem().string());
  }
  EXPECT_EQ(names, files);
  for (const char* name :
       {"single-hover", "point-to-point", "hexagon-expand", "cube-demo", "hexagon-swap",
        "rectangle-swap", "head-on", "triangle-teams", "obstacle-field", "circle-swap-16",
        "sphere-swap-32", "forest", "window"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
  EXPECT_EQ(builtins.front().name, "single-hover");
  EXPECT_FALSE(BuiltinScenarioYaml("no-such-scenario").has_value());
}

TEST(BuiltinScenariosTest, BuiltinsHaveTheStatedGeometry) {
  const Scenario hover = LoadScenario("single-hover");
  ASSERT_EQ(hover.agents.size(), 1u);
  EXPECT_EQ(hover.agents[0].start, Vec3(0, 0, 0));
  EXPECT_EQ(hover.agents[0].goal, Vec3(0, 0, 1.5));
  EXPECT_DOUBLE_EQ(hover.duration, 15.0);

  const Scenario p2p = LoadScenario("point-to-point");
  EXPECT_EQ(p2p.agents[0].start, Vec3(0, 0, 1));
  EXPECT_EQ(p2p.agents[0].goal, Vec3(6, 4, 3));
  EXPECT_DOUBLE_EQ(p2p.duration, 25.0);

  const Scenario cube = LoadScenario("cube-demo");
  EXPECT_EQ(cube.controller.type, "centralized");
  ASSERT_EQ(cube.world.obstacles.size(), 1u);
  EXPECT_TRUE(cube.world.obstacles[0].shape.Contains(Vec3(6.9, 6.9, 6.9)));
  EXPECT_EQ(cube.agents[0].goal, Vec3(10, 10, 10));

  const Scenario head_on = LoadScenario("head-on");
  ASSERT_EQ(head_on.agents.size(), 6u);
  const std::vector<Vec3> goals = {{-3, -5, 3}, {0, -5, 3}, {3, -5, 3},
                                   {3, 5, 3},   {0, 5, 3},  {-3, 5, 3}};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(head_on.agents[i].goal, goals[i]);
    EXPECT_EQ(head_on.agents[i].start, Vec3(goals[i].x(), -goals[i].y(), goals[i].z()));
  }

  // Swap missions: the goals are a permutation of the starts.
  for (const char* name :
       {"hexagon-swap", "rectangle-swap", "head-on", "triangle-teams", "circle-swap-16"}) {
    SCOPED_TRACE(name);
    const Scenario s = LoadScenario(name);
    EXPECT_EQ(s.controller.type, "orca-mpc");
    EXPECT_GE(s.agents.size(), 4u);
    for (const AgentSpec& a : s.agents) {
      EXPECT_TRUE(std::any_of(s.agents.begin(), s.agents.end(), [&](const AgentSpec& b) {
        return (b.start - a.goal).norm() < 1e-9;
      }));
    }
  }
}

/// The smallest signed distance from the straight segment start → goal to any obstacle, by
/// sampling 2001 points (≤ 9 mm apart on the built-ins); `which` gets that obstacle's index.
double StraightLineClearance(const Scenario& s, const AgentSpec& a, int* which = nullptr) {
  double closest = std::numeric_limits<double>::infinity();
  for (int step = 0; step <= 2000; ++step) {
    const Vec3 p = a.start + (step / 2000.0) * (a.goal - a.start);
    for (std::size_t j = 0; j < s.world.obstacles.size(); ++j) {
      const double d = s.world.obstacles[j].shape.SignedDistance(p);
      if (d < closest) {
        closest = d;
        if (which != nullptr) *which = static_cast<int>(j);
      }
    }
  }
  return closest;
}

TEST(BuiltinScenariosTest, SwapBuiltinsOfTheOrcaChapter) {
  const Scenario circle = LoadScenario("circle-swap-16");
  EXPECT_EQ(circle.controller.type, "orca-mpc");
  ASSERT_EQ(circle.agents.size(), 16u);
  const Vec3 circle_center(0, 0, 3);
  for (std::size_t i = 0; i < 16; ++i) {
    const AgentSpec& a = circle.agents[i];
    EXPECT_EQ(a.name, std::string(1, 'd').append(std::to_string(i + 1)));
    EXPECT_NEAR((a.start - circle_center).norm(), 6.0, 1e-12);
    EXPECT_NEAR(a.start.z(), 3.0, 1e-12);
    EXPECT_LT((a.goal - (2.0 * circle_center - a.start)).norm(), 1e-12);
    // Antipodal on an even circle: d(i) flies to d(i+8)'s start, through the centre.
    EXPECT_LT((a.goal - circle.agents[(i + 8) % 16].start).norm(), 1e-12);
    // Neighbours on the circle are 2·6·sin(π/16) ≈ 2.34 m apart.
    EXPECT_NEAR((a.start - circle.agents[(i + 1) % 16].start).norm(),
                12.0 * std::sin(std::numbers::pi / 16), 1e-12);
  }
  EXPECT_DOUBLE_EQ(circle.duration, 45.0);

  const Scenario sphere = LoadScenario("sphere-swap-32");
  EXPECT_EQ(sphere.controller.type, "orca-mpc");
  ASSERT_EQ(sphere.agents.size(), 32u);
  const Vec3 sphere_center(0, 0, 7.5);
  double lowest = 1e9, highest = -1e9, min_separation = 1e9;
  for (std::size_t i = 0; i < 32; ++i) {
    const AgentSpec& a = sphere.agents[i];
    EXPECT_NEAR((a.start - sphere_center).norm(), 6.0, 1e-12);
    EXPECT_NEAR((a.goal - sphere_center).norm(), 6.0, 1e-12);
    EXPECT_LT((a.start + a.goal - 2.0 * sphere_center).norm(), 1e-12);
    lowest = std::min({lowest, a.start.z(), a.goal.z()});
    highest = std::max({highest, a.start.z(), a.goal.z()});
    for (std::size_t j = 0; j < i; ++j) {
      min_separation = std::min(min_separation, (a.start - sphere.agents[j].start).norm());
    }
  }
  // A Fibonacci lattice is not symmetric under p → −p: unlike the circle, a goal is not
  // another drone's start. Point k sits at z = 7.5 + 6 (1 − (2k + 1)/32).
  for (const AgentSpec& a : sphere.agents) {
    for (const AgentSpec& b : sphere.agents) EXPECT_GT((a.goal - b.start).norm(), 0.1);
  }
  EXPECT_NEAR(highest, 7.5 + 6.0 * (1.0 - 1.0 / 32), 1e-12);
  EXPECT_NEAR(lowest, 7.5 - 6.0 * (1.0 - 1.0 / 32), 1e-12);
  EXPECT_GT(lowest, sphere.world.bounds_min.z());
  EXPECT_LT(highest, sphere.world.bounds_max.z());
  EXPECT_GT(min_separation, 3.0);
}

/// Asserts that `s` is flown by the ORCA-MPC with `agents` agents among `obstacles` obstacles.
void AssertOrcaMpcWithSizes(const Scenario& s, size_t agents, size_t obstacles) {
  EXPECT_EQ(s.controller.type, "orca-mpc");
  ASSERT_EQ(s.agents.size(), agents);
  ASSERT_EQ(s.world.obstacles.size(), obstacles);
}

TEST(BuiltinScenariosTest, ForestBlocksEveryStraightLine) {
  const Scenario s = LoadScenario("forest");
  ASSERT_NO_FATAL_FAILURE(AssertOrcaMpcWithSizes(s, 8, 12));
  const int hulls = static_cast<int>(
      std::count_if(s.world.obstacles.begin(), s.world.obstacles.end(),
                    [](const ObstacleSpec& o) { return o.kind == ObstacleSpec::Kind::kHull; }));
  EXPECT_EQ(hulls, 2);
  // Pillars from the ground to at least 5 m; the drones fly at 2 to 3 m.
  for (const ObstacleSpec& o : s.world.obstacles) {
    double bottom = 1e9, top = -1e9;
    for (const Vec3& v : o.shape.vertices()) {
      bottom = std::min(bottom, v.z());
      top = std::max(top, v.z());
    }
    EXPECT_NEAR(bottom, 0.0, 1e-9);
    EXPECT_GE(top, 5.0 - 1e-9);
  }
  // Two perpendicular streams: 17 m along x or along y at a constant height.
  int along_x = 0, along_y = 0, through = 0, touching = 0;
  const double body = s.vehicle.body_radius;
  for (const AgentSpec& a : s.agents) {
    SCOPED_TRACE(a.name);
    const Vec3 d = a.goal - a.start;
    EXPECT_DOUBLE_EQ(d.z(), 0.0);
    EXPECT_GE(a.start.z(), 2.0);
    EXPECT_LE(a.start.z(), 3.0);
    EXPECT_DOUBLE_EQ(d.head<2>().norm(), 17.0);
    along_x += d.y() == 0.0;
    along_y += d.x() == 0.0;
    // Flying straight breaks the ORCA obstacle margin (body radius + 0.2 m) of some pillar.
    const double clearance = StraightLineClearance(s, a);
    EXPECT_LT(clearance, body + s.controller.orca.obstacle_margin);
    through += clearance < 0.0;
    touching += clearance < body;
  }
  EXPECT_EQ(along_x, 4);
  EXPECT_EQ(along_y, 4);
  // ew1 and ew2 fly through a pillar, five more would touch one (a clearance below the body
  // radius); only we2 would not, passing 0.37 m from a pillar.
  EXPECT_EQ(through, 2);
  EXPECT_EQ(touching, 7);
}

TEST(BuiltinScenariosTest, WindowIsTheOnlyWayThroughTheWall) {
  const Scenario s = LoadScenario("window");
  ASSERT_NO_FATAL_FAILURE(AssertOrcaMpcWithSizes(s, 6, 4));
  // The plane x = 0, sampled on a 0.5 m grid (off the edges), inside the bounds: blocked
  // everywhere except the open window |y| < 1, 2 < z < 4.
  int open = 0;
  for (double y = s.world.bounds_min.y() + 0.25; y < s.world.bounds_max.y(); y += 0.5) {
    for (double z = s.world.bounds_min.z() + 0.25; z < s.world.bounds_max.z(); z += 0.5) {
      const Vec3 p(0, y, z);
      const bool blocked = std::any_of(s.world.obstacles.begin(), s.world.obstacles.end(),
                                       [&](const ObstacleSpec& o) { return o.shape.Contains(p); });
      const bool in_window = std::abs(y) < 1.0 && z > 2.0 && z < 4.0;
      EXPECT_EQ(blocked, !in_window) << p.transpose();
      open += !blocked;
    }
  }
  EXPECT_EQ(open, 16);  // 4 x 4 grid points in the 2 m x 2 m window
  // The wall is 0.3 m thick.
  EXPECT_TRUE(s.world.obstacles[0].shape.Contains(Vec3(0.14, -4, 3)));
  EXPECT_FALSE(s.world.obstacles[0].shape.Contains(Vec3(0.16, -4, 3)));
  int west = 0;
  for (const AgentSpec& a : s.agents) {
    SCOPED_TRACE(a.name);
    // Each drone changes sides: |x| = 5 at start and goal, opposite signs.
    EXPECT_DOUBLE_EQ(std::abs(a.start.x()), 5.0);
    EXPECT_DOUBLE_EQ(a.goal.x(), -a.start.x());
    west += a.start.x() < 0;
    // Every straight line runs into the wall (beside, above or below the window): flying
    // straight does not get through.
    const double t = a.start.x() / (a.start.x() - a.goal.x());  // where the line meets x = 0
    const Vec3 cross = a.start + t * (a.goal - a.start);
    EXPECT_FALSE(std::abs(cross.y()) < 1.0 && cross.z() > 2.0 && cross.z() < 4.0)
        << cross.transpose();
    EXPECT_LT(StraightLineClearance(s, a), 0.0);
  }
  EXPECT_EQ(west, 3);
}

TEST(BuiltinScenariosTest, HexagonExpandPathsStayApartWithoutAvoidance) {
  // Every drone flying its straight line at a common normalised pace s ∈ [0, 1] keeps more
  // than two body radii from every other: a controller without collision avoidance is safe.
  const Scenario s = LoadScenario("hexagon-expand");
  ASSERT_EQ(s.agents.size(), 6u);
  EXPECT_EQ(s.controller.type, "tracking");
  double closest = 1e9;
  for (int step = 0; step <= 1000; ++step) {
    const double t = step / 1000.0;
    for (std::size_t i = 0; i < 6; ++i) {
      for (std::size_t j = 0; j < i; ++j) {
        const Vec3 pi = s.agents[i].start + t * (s.agents[i].goal - s.agents[i].start);
        const Vec3 pj = s.agents[j].start + t * (s.agents[j].goal - s.agents[j].start);
        closest = std::min(closest, (pi - pj).norm());
      }
    }
  }
  EXPECT_NEAR(closest, 1.5, 1e-5);
  EXPECT_GT(closest, 2.0 * s.vehicle.body_radius);
  for (const AgentSpec& a : s.agents) {
    EXPECT_NEAR(a.start.head<2>().norm(), 1.5, 1e-5);
    EXPECT_NEAR(a.goal.head<2>().norm(), 5.0, 1e-5);
    EXPECT_DOUBLE_EQ(a.start.z(), 2.0);
    EXPECT_DOUBLE_EQ(a.goal.z(), 3.0);
    // Radial: start and goal on the same ray from the z axis.
    EXPECT_NEAR(a.start.x() * a.goal.y() - a.start.y() * a.goal.x(), 0.0, 1e-5);
  }
}

TEST(BuiltinScenariosTest, LoadScenarioFallsBackToAPath) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "swarmpc_scenario_parser_test.yaml";
  {
    std::ofstream out(path);
    out << kMinimal;
  }
  const Scenario s = LoadScenario(path.string(), {ParseOverride("duration=12")});
  EXPECT_EQ(s.source, path.string());
  EXPECT_DOUBLE_EQ(s.duration, 12.0);
  std::filesystem::remove(path);

  try {
    LoadScenario("no-such-scenario");
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("neither a built-in scenario nor a file"),
              std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cube-demo"), std::string::npos);
  }
  try {
    LoadScenario("/nonexistent/dir/x.yaml");
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/dir/x.yaml");
    EXPECT_EQ(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos);
  }
  // Errors in a built-in name it.
  try {
    LoadScenario("cube-demo", {ParseOverride("duration=0")});
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "--set");
  }
}

TEST(PeerMissionsTest, AllLscRandomMissionsParse) {
  const std::filesystem::path dir =
      std::filesystem::path(SWARMPC_SOURCE_DIR) / "bench" / "missions" / "lsc-random";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    ++files;
    const Scenario s = LoadScenarioFile(entry.path().string());
    // lsc-random-<agents>-<k>
    const std::string stem = entry.path().stem().string();
    const std::size_t first = stem.find('-', std::string("lsc-random-").size());
    const int expected_agents = std::stoi(stem.substr(11, first - 11));
    EXPECT_EQ(s.name, stem);
    EXPECT_EQ(static_cast<int>(s.agents.size()), expected_agents);
    EXPECT_EQ(s.vehicle.name, "crazyflie");
    EXPECT_EQ(s.controller.type, "orca-mpc");
    EXPECT_DOUBLE_EQ(s.goal_tolerance, 0.1);
    EXPECT_EQ(s.world.bounds_min, Vec3(-1.5, -1.5, 0.2));
    EXPECT_EQ(s.world.bounds_max, Vec3(1.5, 1.5, 2.2));
  }
  EXPECT_EQ(files, 30);
}

}  // namespace
}  // namespace swarmpc
