#include "swarmpc/planning/path_planner.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

namespace swarmpc {
namespace {

const Vec3 kMin(0.0, 0.0, 0.0);
const Vec3 kMax(20.0, 20.0, 10.0);

// Axis-aligned box from its corners [m].
Polytope BoxFromCorners(const Vec3& lower, const Vec3& upper) {
  return Polytope::Box(0.5 * (lower + upper), upper - lower);
}

double PathLength(const std::vector<Vec3>& path) {
  double length = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

void ExpectAllSegmentsClear(const PathPlanner& planner, const std::vector<Vec3>& path,
                            double clearance) {
  for (std::size_t i = 1; i < path.size(); ++i) {
    EXPECT_TRUE(planner.SegmentClear(path[i - 1], path[i], clearance))
        << "segment " << i - 1 << " from " << path[i - 1].transpose() << " to "
        << path[i].transpose();
  }
}

// A wall x ∈ [9.9, 10.1] across the whole volume (and 1 m beyond) with a square window of edge
// `window` [m] centred at (y, z) = `window_center`, built from four boxes.
struct WallWithWindow {
  double x_lo = 9.9, x_hi = 10.1;
  double y0 = 13.0, z0 = 6.0, half = 0.75;

  std::vector<Polytope> Boxes() const {
    const double y_lo = kMin.y() - 1.0, y_hi = kMax.y() + 1.0;
    const double z_lo = kMin.z() - 1.0, z_hi = kMax.z() + 1.0;
    return {BoxFromCorners({x_lo, y_lo, z_lo}, {x_hi, y_hi, z0 - half}),
            BoxFromCorners({x_lo, y_lo, z0 + half}, {x_hi, y_hi, z_hi}),
            BoxFromCorners({x_lo, y_lo, z0 - half}, {x_hi, y0 - half, z0 + half}),
            BoxFromCorners({x_lo, y0 + half, z0 - half}, {x_hi, y_hi, z0 + half})};
  }
  // Lower bound on any clear path from s to g: it crosses the plane x = 10 inside the window
  // shrunk by the clearance, so its length is ≥ min over such q of |s − q| + |q − g| (a convex
  // function of q, minimised here on a 1 mm grid).
  double LowerBound(const Vec3& s, const Vec3& g, double clearance) const {
    const double r = half - clearance;
    double best = std::numeric_limits<double>::infinity();
    const int n = static_cast<int>(std::round(2.0 * r / 1e-3));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) {
        const Vec3 q(10.0, y0 - r + 2.0 * r * i / n, z0 - r + 2.0 * r * j / n);
        best = std::min(best, (s - q).norm() + (q - g).norm());
      }
    }
    return best;
  }
  // Number of times the path crosses the wall plane x = 10, and whether every crossing is
  // inside the window rectangle.
  int Crossings(const std::vector<Vec3>& path, bool* all_inside) const {
    int crossings = 0;
    *all_inside = true;
    for (std::size_t i = 1; i < path.size(); ++i) {
      const Vec3& a = path[i - 1];
      const Vec3& b = path[i];
      if ((a.x() - 10.0) * (b.x() - 10.0) > 0.0 || a.x() == b.x()) continue;
      const double t = (10.0 - a.x()) / (b.x() - a.x());
      const Vec3 q = a + t * (b - a);
      ++crossings;
      if (std::abs(q.y() - y0) >= half || std::abs(q.z() - z0) >= half) *all_inside = false;
    }
    return crossings;
  }
};

PathPlannerOptions Options(double clearance, double resolution = 0.25) {
  PathPlannerOptions options;
  options.clearance = clearance;
  options.resolution = resolution;
  return options;
}

TEST(PathPlannerOptionsTest, RejectsOutOfRangeFields) {
  std::string error;
  EXPECT_TRUE(PathPlannerOptions{}.IsValid(&error));
  PathPlannerOptions options;
  options.resolution = 0.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("resolution"), std::string::npos) << error;
  options = {};
  options.clearance = -0.1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("clearance"), std::string::npos) << error;
  options = {};
  options.clearance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(options.IsValid(&error));
  options = {};
  options.max_cells = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("max_cells"), std::string::npos) << error;
}

TEST(PathPlannerTest, RejectsBadBoundsAndHugeGrids) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(PathPlanner(Vec3(0, nan, 0), kMax, {}), std::invalid_argument);
  EXPECT_THROW(PathPlanner(kMin, Vec3(20, 20, std::numeric_limits<double>::infinity()), {}),
               std::invalid_argument);
  try {
    PathPlanner(kMin, Vec3(20, -1, 10), {});
    ADD_FAILURE() << "inverted bounds accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("inverted bounds on y"), std::string::npos) << e.what();
  }
  // 80 × 80 × 40 = 256 000 cells: over a limit of 100 000, and a planet-sized volume.
  PathPlannerOptions options;
  options.max_cells = 100'000;
  EXPECT_THROW(PathPlanner(kMin, kMax, {}, options), std::invalid_argument);
  EXPECT_THROW(PathPlanner(kMin, Vec3::Constant(1e300), {}), std::invalid_argument);
  options.resolution = -1.0;
  EXPECT_THROW(PathPlanner(kMin, kMax, {}, options), std::invalid_argument);
  // Equal bounds on z: a single layer (planning in the plane z = 1).
  const PathPlanner flat(Vec3(0, 0, 1), Vec3(4, 4, 1), {});
  EXPECT_EQ(flat.grid_size(), (std::array<int, 3>{16, 16, 1}));
  EXPECT_EQ(flat.cell_size().z(), 0.0);
}

TEST(PathPlannerTest, WithoutObstaclesReturnsStartAndGoal) {
  const PathPlanner planner(kMin, kMax, {});
  EXPECT_FALSE(planner.has_obstacles());
  EXPECT_EQ(planner.grid_size(), (std::array<int, 3>{80, 80, 40}));
  EXPECT_EQ(planner.num_free_cells(), 80 * 80 * 40);
  const Vec3 start(1, 2, 3), goal(19, 18, 7);
  const std::optional<std::vector<Vec3>> path = planner.Plan(start, goal);
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(*path, (std::vector<Vec3>{start, goal}));
  // Also outside the bounds, and for start = goal.
  EXPECT_EQ(*planner.Plan(Vec3(-5, 2, 3), goal), (std::vector<Vec3>{Vec3(-5, 2, 3), goal}));
  EXPECT_EQ(*planner.Plan(start, start), (std::vector<Vec3>{start, start}));
}

// Smallest scaled distance of segment [a, b] to a keep-out's centre, by dense sampling.
double SampledKeepOutDistance(const Vec3& a, const Vec3& b, const KeepOut& k) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 1000; ++i) {
    const Vec3 d = a + (i / 1000.0) * (b - a) - k.center;
    best = std::min(best, Vec3(d.x(), d.y(), d.z() / k.z_scale).norm());
  }
  return best;
}

TEST(PathPlannerTest, KeepOutsAreGoneAroundAndCanSealTheWay) {
  // A 3 × 3 × 2 m room without obstacles; a still drone's downwash ellipsoid (R = 0.3 m,
  // z × 2) on the straight line, and a second one beside it.
  const Vec3 lo(-1.5, -1.5, 0.2), hi(1.5, 1.5, 2.2);
  const PathPlanner planner(lo, hi, {}, Options(0.0, 0.1));
  const Vec3 start(-1.2, 0.0, 1.0), goal(1.2, 0.0, 1.0);
  const std::vector<KeepOut> keep{{Vec3(0.0, 0.0, 1.0), 0.3, 2.0},
                                  {Vec3(0.0, 0.45, 1.3), 0.3, 2.0}};
  EXPECT_FALSE(planner.SegmentClear(start, goal, 0.0, keep));
  PathPlanStatistics stats;
  const std::optional<std::vector<Vec3>> path = planner.Plan(start, goal, keep, 0, &stats);
  ASSERT_TRUE(path.has_value());
  EXPECT_FALSE(stats.straight);
  EXPECT_FALSE(stats.budget_exhausted);
  EXPECT_GT(path->size(), 2u);
  EXPECT_EQ(path->front(), start);
  EXPECT_EQ(path->back(), goal);
  for (std::size_t i = 1; i < path->size(); ++i) {
    for (const KeepOut& k : keep) {
      EXPECT_GE(SampledKeepOutDistance((*path)[i - 1], (*path)[i], k), k.radius - 1e-9)
          << "segment " << i;
    }
  }
  // Around the first ellipsoid's side: no longer than start → its rim → goal by much.
  EXPECT_LT(PathLength(*path), 2.0 * std::hypot(1.2, 0.3) + 0.15);
  // Without keep-outs the same call is the straight segment.
  EXPECT_EQ(*planner.Plan(start, goal, {}, 0, nullptr), (std::vector<Vec3>{start, goal}));

  // A goal inside a keep-out, and a wall of keep-outs across the room: no path.
  EXPECT_FALSE(planner.Plan(start, goal, {{goal, 0.3, 2.0}}, 0, nullptr).has_value());
  std::vector<KeepOut> wall;
  for (double y = -1.5; y <= 1.5; y += 0.3) {
    for (double z = 0.2; z <= 2.2; z += 0.5) wall.push_back({Vec3(0.0, y, z), 0.3, 2.0});
  }
  EXPECT_FALSE(planner.Plan(start, goal, wall, 0, &stats).has_value());
  EXPECT_FALSE(stats.budget_exhausted);
  // A bounded search stops early.
  EXPECT_FALSE(planner.Plan(start, goal, keep, 5, &stats).has_value());
  EXPECT_TRUE(stats.budget_exhausted);
  EXPECT_EQ(stats.expanded_cells, 5);
}

TEST(PathPlannerTest, RejectsNonFiniteStartOrGoal) {
  const WallWithWindow wall;
  const PathPlanner planner(kMin, kMax, wall.Boxes(), Options(0.3));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(planner.Plan(Vec3(nan, 1, 1), Vec3(15, 15, 5)).has_value());
  EXPECT_FALSE(planner.Plan(Vec3(1, 1, 1), Vec3(15, std::numeric_limits<double>::infinity(), 5))
                   .has_value());
}

TEST(PathPlannerTest, GoesThroughTheWindowFromEitherSide) {
  const WallWithWindow wall;
  const double clearance = 0.3;
  const PathPlanner planner(kMin, kMax, wall.Boxes(), Options(clearance));
  const Vec3 a(3.0, 5.0, 2.0), b(17.0, 15.0, 8.0);
  ASSERT_FALSE(planner.SegmentClear(a, b, clearance));  // the straight line hits the wall
  for (const auto& [start, goal] : {std::pair{a, b}, std::pair{b, a}}) {
    PathPlanStatistics stats;
    const std::optional<std::vector<Vec3>> path = planner.Plan(start, goal, &stats);
    ASSERT_TRUE(path.has_value());
    EXPECT_EQ(path->front(), start);
    EXPECT_EQ(path->back(), goal);
    EXPECT_TRUE(stats.start_connected);
    EXPECT_TRUE(stats.goal_connected);
    ExpectAllSegmentsClear(planner, *path, clearance);
    bool inside = false;
    EXPECT_EQ(wall.Crossings(*path, &inside), 1);
    EXPECT_TRUE(inside);
    const double bound = wall.LowerBound(start, goal, clearance);
    const double length = PathLength(*path);
    EXPECT_GE(length, bound - 1e-6);
    EXPECT_LE(length, 1.03 * bound) << "lower bound " << bound;
    std::cout << "window: " << path->size() << " waypoints, length " << length << " m (lower bound "
              << bound << " m), " << stats.expanded_cells << " cells expanded, A* "
              << 1e3 * stats.search_seconds << " ms, plan " << 1e3 * stats.total_seconds << " ms\n";
  }
}

// A U of three full-height boxes open toward −x: side walls y ∈ [6.85, 7.15] and
// [12.85, 13.15] for x ∈ [8, 12.3], back wall x ∈ [12, 12.3].
std::vector<Polytope> Pocket() {
  return {BoxFromCorners({8.0, 6.85, -1.0}, {12.3, 7.15, 11.0}),
          BoxFromCorners({8.0, 12.85, -1.0}, {12.3, 13.15, 11.0}),
          BoxFromCorners({12.0, 6.85, -1.0}, {12.3, 13.15, 11.0})};
}

TEST(PathPlannerTest, LeavesAConcavePocketThroughItsOpening) {
  const double clearance = 0.5;
  const PathPlanner planner(kMin, kMax, Pocket(), Options(clearance));
  const Vec3 start(10.0, 10.0, 5.0), goal(15.0, 10.0, 5.0);
  const std::optional<std::vector<Vec3>> path = planner.Plan(start, goal);
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(path->front(), start);
  EXPECT_EQ(path->back(), goal);
  ExpectAllSegmentsClear(planner, *path, clearance);
  double min_x = start.x(), max_y_offset = 0.0;
  for (const Vec3& p : *path) {
    min_x = std::min(min_x, p.x());
    max_y_offset = std::max(max_y_offset, std::abs(p.y() - 10.0));
    EXPECT_NEAR(p.z(), 5.0, 0.25);  // full-height walls: no reason to climb
  }
  // Out through the opening: past the side walls' ends (x = 8) less the clearance, and around
  // them (|y − 10| > 3.15 + clearance, up to the tolerance of SegmentClear).
  EXPECT_LT(min_x, 8.0 - clearance + 1e-6);
  EXPECT_GT(max_y_offset, 3.15 + clearance - 1e-6);
  // The shortest path in the plane z = 5 around the walls grown by the clearance, from a
  // visibility graph over 72 points on a circle of radius 1.0005 × clearance about each wall
  // corner: 13.821 m, around either side wall (the problem is symmetric about y = 10).
  const double optimum = 13.821;
  const double length = PathLength(*path);
  EXPECT_GE(length, optimum - 0.01);
  EXPECT_LE(length, 1.03 * optimum);
  std::cout << "pocket: " << path->size() << " waypoints, length " << length << " m (optimum "
            << optimum << " m)\n";
}

TEST(PathPlannerTest, EnclosedStartHasNoPath) {
  // A hollow cube, walls 0.5 m thick, cavity [8, 12] × [8, 12] × [3, 7].
  std::vector<Polytope> ring;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double side : {-1.0, 1.0}) {
      Vec3 center(10.0, 10.0, 5.0), size = Vec3::Constant(5.0);
      center(axis) += side * 2.25;
      size(axis) = 0.5;
      ring.push_back(Polytope::Box(center, size));
    }
  }
  const PathPlanner planner(kMin, kMax, ring, Options(0.5));
  PathPlanStatistics stats;
  const Vec3 inside(10.0, 10.0, 5.0), outside(2.0, 2.0, 2.0);
  EXPECT_FALSE(planner.Plan(inside, outside, &stats).has_value());
  EXPECT_TRUE(stats.start_connected);
  // Only the cavity was searched: at most its 16³ cells.
  EXPECT_GT(stats.expanded_cells, 0);
  EXPECT_LE(stats.expanded_cells, 16 * 16 * 16);
  std::cout << "enclosed start: " << stats.expanded_cells << " cells expanded in "
            << 1e3 * stats.total_seconds << " ms\n";
  // The other way round searches all the outside (about 250 000 cells) and still fails.
  EXPECT_FALSE(planner.Plan(outside, inside, &stats).has_value());
  EXPECT_GT(stats.expanded_cells, 200'000);
  std::cout << "enclosed goal: " << stats.expanded_cells << " cells expanded in "
            << 1e3 * stats.total_seconds << " ms\n";
}

TEST(PathPlannerTest, WallWithoutHoleHasNoPath) {
  const PathPlanner planner(kMin, kMax, {BoxFromCorners({9.9, -1, -1}, {10.1, 21, 11})},
                            Options(0.5));
  PathPlanStatistics stats;
  EXPECT_FALSE(planner.Plan(Vec3(5, 10, 5), Vec3(15, 10, 5), &stats).has_value());
  // Only the start's side, cell centres x = 0.125 + 0.25 i < 9.9 − 0.5: 38 of the 80 layers.
  EXPECT_LE(stats.expanded_cells, 38 * 80 * 40);
  std::cout << "wall without hole: " << stats.expanded_cells << " cells expanded in "
            << 1e3 * stats.total_seconds << " ms\n";
}

TEST(PathPlannerTest, StartOutsideTheBoundsOrInsideAnObstacle) {
  const WallWithWindow wall;
  const double clearance = 0.3;
  const PathPlanner planner(kMin, kMax, wall.Boxes(), Options(clearance));
  const Vec3 goal(17.0, 15.0, 8.0);
  PathPlanStatistics stats;
  // Outside the bounds: the search is clamped into the grid; the first segment is clear.
  const Vec3 outside(-3.0, 5.0, 12.0);
  std::optional<std::vector<Vec3>> path = planner.Plan(outside, goal, &stats);
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(path->front(), outside);
  EXPECT_TRUE(stats.start_connected);
  ExpectAllSegmentsClear(planner, *path, clearance);
  for (std::size_t i = 1; i + 1 < path->size(); ++i) {
    EXPECT_TRUE(((*path)[i].array() >= kMin.array()).all() &&
                ((*path)[i].array() <= kMax.array()).all())
        << (*path)[i].transpose();
  }
  // Inside the wall, 5 cm from its −x face: the search starts at the nearest free cell on the
  // same side, and only the first segment is not clear.
  const Vec3 in_wall(9.95, 5.0, 2.0);
  EXPECT_FALSE(planner.IsCellFree(in_wall));
  path = planner.Plan(in_wall, goal, &stats);
  ASSERT_TRUE(path.has_value());
  EXPECT_FALSE(stats.start_connected);
  EXPECT_TRUE(stats.goal_connected);
  ASSERT_GE(path->size(), 3u);
  EXPECT_EQ(path->front(), in_wall);
  EXPECT_LT((*path)[1].x(), 9.9 - clearance);
  ExpectAllSegmentsClear(planner, std::vector<Vec3>(path->begin() + 1, path->end()), clearance);
  bool inside = false;
  wall.Crossings(std::vector<Vec3>(path->begin() + 1, path->end()), &inside);
  EXPECT_TRUE(inside);
}

// Box [−1, 1]³; segments whose closest approach is known in closed form.
class SegmentClearTest : public ::testing::Test {
 protected:
  const PathPlanner planner_{Vec3::Constant(-10.0),
                             Vec3::Constant(10.0),
                             {Polytope::Box(Vec3::Zero(), Vec3::Constant(2.0))},
                             Options(0.0, 0.5)};

  void ExpectThreshold(const Vec3& a, const Vec3& b, double distance) {
    EXPECT_TRUE(planner_.SegmentClear(a, b, distance - 1e-4));
    EXPECT_FALSE(planner_.SegmentClear(a, b, distance + 1e-4));
    EXPECT_TRUE(planner_.SegmentClear(b, a, distance - 1e-4));
    EXPECT_FALSE(planner_.SegmentClear(b, a, distance + 1e-4));
  }
};

TEST_F(SegmentClearTest, PassingAnEdge) {
  // The line (1, 1, 0.3) + D n + t u with n = (1, 1, 0)/√2 ⟂ u = (1, −1, 0)/√2 is at distance
  // √(D² + t²) from the edge x = y = 1 while it is in the edge's Voronoi region, so its closest
  // approach is D at t = 0; t ∈ [−3, 7] so that the minimum is off-centre.
  const Vec3 n = Vec3(1, 1, 0).normalized(), u = Vec3(1, -1, 0).normalized();
  const double distance = 0.5;
  const Vec3 p = Vec3(1, 1, 0.3) + distance * n;
  ExpectThreshold(p - 3.0 * u, p + 7.0 * u, distance);
}

TEST_F(SegmentClearTest, PassingAVertex) {
  // Perpendicular to (1, 1, 1) through (1, 1, 1) + D (1, 1, 1)/√3: closest approach D.
  const Vec3 n = Vec3(1, 1, 1).normalized(), u = Vec3(1, -1, 0).normalized();
  const double distance = 0.37;
  const Vec3 p = Vec3::Ones() + distance * n;
  ExpectThreshold(p - 0.2 * u, p + 9.0 * u, distance);
}

TEST_F(SegmentClearTest, ParallelToAFaceAndPoints) {
  ExpectThreshold(Vec3(1.7, -5.0, 0.2), Vec3(1.7, 5.0, 0.2), 0.7);
  // The closest approach at an end point: from (0, 0, 2.5) upward, 1.5 from the top face.
  ExpectThreshold(Vec3(0.0, 0.0, 2.5), Vec3(0.3, -0.2, 6.0), 1.5);
  // A single point at distance 2.
  ExpectThreshold(Vec3(3, 0, 0), Vec3(3, 0, 0), 2.0);
  // Through the box: blocked even with zero clearance; ends just outside it.
  EXPECT_FALSE(planner_.SegmentClear(Vec3(-1.01, 0.5, 0.5), Vec3(1.01, 0.5, 0.5), 0.0));
  // Far away (skipped by the bounding sphere), and non-finite input.
  EXPECT_TRUE(planner_.SegmentClear(Vec3(5, 5, 5), Vec3(5, -5, 5), 3.0));
  EXPECT_FALSE(planner_.SegmentClear(Vec3(5, 5, std::numeric_limits<double>::quiet_NaN()),
                                     Vec3(5, -5, 5), 0.0));
}

TEST(PathPlannerTest, FurthestVisibleAroundACorner) {
  // A full-height column x, y ∈ [8, 12]; the path goes around its corner (8, 8).
  const double clearance = 0.5;
  const PathPlanner planner(kMin, kMax, {BoxFromCorners({8, 8, -1}, {12, 12, 11})},
                            Options(clearance));
  const std::vector<Vec3> path{{6.0, 10.0, 5.0}, {7.4, 7.4, 5.0}, {12.0, 6.0, 5.0}};
  ExpectAllSegmentsClear(planner, path, clearance);
  ASSERT_FALSE(planner.SegmentClear(path[0], path[2], clearance));
  EXPECT_EQ(planner.FurthestVisible(path, path[0], 0, clearance), 1);
  // Past the corner the end is in sight.
  EXPECT_EQ(planner.FurthestVisible(path, Vec3(7.6, 7.2, 5.0), 0, clearance), 2);
  // With a larger clearance the corner waypoint (0.85 m from the column) is not visible either.
  EXPECT_EQ(planner.FurthestVisible(path, Vec3(6.0, 9.0, 5.0), 0, 1.0), 0);
  // Nothing visible from inside the column: `from` is returned (clamped into the path).
  EXPECT_EQ(planner.FurthestVisible(path, Vec3(10, 10, 5), 1, clearance), 1);
  EXPECT_EQ(planner.FurthestVisible(path, Vec3(10, 10, 5), 7, clearance), 2);
  EXPECT_EQ(planner.FurthestVisible(path, Vec3(10, 10, 5), -3, clearance), 0);
  EXPECT_EQ(planner.FurthestVisible({}, path[0], 0, clearance), -1);
}

TEST(PathPlannerTest, DeterministicAndThreadSafe) {
  const WallWithWindow wall;
  std::vector<Polytope> obstacles = wall.Boxes();
  for (const Polytope& box : Pocket()) obstacles.push_back(box.Translated(Vec3(-5.0, 0.0, 0.0)));
  const PathPlanner planner(kMin, kMax, obstacles, Options(0.3));
  const Vec3 start(5.0, 10.0, 5.0), goal(17.0, 15.0, 8.0);
  const std::optional<std::vector<Vec3>> first = planner.Plan(start, goal);
  const std::optional<std::vector<Vec3>> second = planner.Plan(start, goal);
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first, second);
  ExpectAllSegmentsClear(planner, *first, 0.3);
  std::optional<std::vector<Vec3>> results[2];
  std::thread threads[2];
  for (int i = 0; i < 2; ++i) {
    threads[i] = std::thread([&, i] {
      for (int repeat = 0; repeat < 3; ++repeat) results[i] = planner.Plan(start, goal);
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(results[0], first);
  EXPECT_EQ(results[1], first);
}

TEST(PathPlannerTest, ReportsTimesFor20By20By10Metres) {
  // The window wall and 16 full- or partial-height pillars: 20 obstacles, 256 000 cells.
  const WallWithWindow wall;
  std::vector<Polytope> obstacles = wall.Boxes();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      const double x = i < 2 ? 3.0 + 3.0 * i : 13.0 + 3.0 * (i - 2);
      const double y = 3.0 + 4.5 * j;
      const double height = (i + j) % 2 == 0 ? 10.0 : 6.0;
      obstacles.push_back(
          Polytope::Box(Vec3(x, y, 0.5 * height), Vec3(1.2, 1.2, height), 0.3 * (i + j)));
    }
  }
  const double clearance = 0.3;
  const PathPlanner planner(kMin, kMax, obstacles, Options(clearance));
  EXPECT_EQ(planner.obstacles().size(), 20u);
  PathPlanStatistics stats;
  const std::optional<std::vector<Vec3>> path =
      planner.Plan(Vec3(1.0, 1.0, 1.0), Vec3(19.0, 19.0, 9.0), &stats);
  ASSERT_TRUE(path.has_value());
  ExpectAllSegmentsClear(planner, *path, clearance);
  std::cout << "20 x 20 x 10 m, 0.25 m, 20 obstacles: grid build " << 1e3 * planner.build_seconds()
            << " ms (" << planner.num_free_cells() << " of 256000 cells free); A* "
            << 1e3 * stats.search_seconds << " ms, " << stats.expanded_cells
            << " cells expanded; whole plan " << 1e3 * stats.total_seconds << " ms, "
            << path->size() << " waypoints\n";
  ::testing::Test::RecordProperty("grid_build_ms", std::to_string(1e3 * planner.build_seconds()));
  ::testing::Test::RecordProperty("astar_ms", std::to_string(1e3 * stats.search_seconds));
}

}  // namespace
}  // namespace swarmpc
