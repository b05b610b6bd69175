#include "swarmpc/geometry/neighbor_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace swarmpc {
namespace {

/// Squared distance summed x, y, z in that order, as the index does, so that exact ties in the
/// reference are exact ties in the index too.
double SquaredDistance(const Vec3& a, const Vec3& b) {
  const double dx = a.x() - b.x(), dy = a.y() - b.y(), dz = a.z() - b.z();
  return dx * dx + dy * dy + dz * dz;
}

/// The contract of NeighborIndex::Nearest by brute force, O(N log N) per query: every point
/// within `radius` (inclusive) except `exclude`, sorted by (distance, index), the first k.
std::vector<int> BruteForceNearest(const std::vector<Vec3>& points, const Vec3& query, int k,
                                   double radius, int exclude) {
  std::vector<std::pair<double, int>> hits;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    const double d2 = SquaredDistance(points[i], query);
    if (i != exclude && d2 <= radius * radius) hits.emplace_back(d2, i);
  }
  std::sort(hits.begin(), hits.end());
  std::vector<int> out;
  for (int n = 0; n < std::min(k, static_cast<int>(hits.size())); ++n)
    out.push_back(hits[n].second);
  return out;
}

std::vector<Vec3> RandomPoints(int n, double half_width, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-half_width, half_width);
  std::vector<Vec3> points(n);
  for (Vec3& p : points) p = Vec3(u(*rng), u(*rng), u(*rng));
  return points;
}

/// Every point of `points` (with exclude = itself and = −1) and some random queries, for each
/// k and radius, against the reference; returns how many queries were compared.
int CompareWithReference(const std::vector<Vec3>& points, const std::vector<int>& ks,
                         const std::vector<double>& radii, std::mt19937* rng) {
  NeighborIndex index;
  index.Build(points);
  EXPECT_EQ(index.size(), static_cast<int>(points.size()));
  const int n = static_cast<int>(points.size());
  // Queries: the indexed points themselves (at most 150 of them) and off-set points.
  std::vector<std::pair<Vec3, int>> queries;  // (query, the index it coincides with or −1)
  const int stride = std::max(1, n / 150);
  for (int i = 0; i < n; i += stride) queries.emplace_back(points[i], i);
  for (const Vec3& q : RandomPoints(20, 6.0, rng)) queries.emplace_back(q, -1);
  std::uniform_int_distribution<int> any_index(0, std::max(0, n - 1));
  int compared = 0;
  std::vector<int> got;
  for (const auto& [query, self] : queries) {
    // The drone's own index (the controller's use), none, and an unrelated index.
    for (const int exclude : {self, -1, any_index(*rng)}) {
      for (const int k : ks) {
        for (const double radius : radii) {
          index.Nearest(query, k, radius, exclude, &got);
          const std::vector<int> want = BruteForceNearest(points, query, k, radius, exclude);
          EXPECT_EQ(got, want) << "n " << n << " k " << k << " radius " << radius << " exclude "
                               << exclude << " query " << query.transpose();
          ++compared;
        }
      }
    }
  }
  return compared;
}

/// Queries of `points` at each of `queries` (excluding none, index 0 and index 17 in turn) for
/// every k and radius against the reference; the mismatches, the first five reported.
int TieMismatches(const std::vector<Vec3>& points, const std::vector<Vec3>& queries,
                  const std::vector<int>& ks, const std::vector<double>& radii) {
  NeighborIndex index;
  index.Build(points);
  int mismatches = 0;
  std::vector<int> got;
  for (const Vec3& q : queries) {
    for (const int k : ks) {
      for (const double radius : radii) {
        for (const int exclude : {-1, 0, 17}) {
          index.Nearest(q, k, radius, exclude, &got);
          const std::vector<int> want = BruteForceNearest(points, q, k, radius, exclude);
          if (got != want && ++mismatches <= 5) {
            ADD_FAILURE() << "query " << q.transpose() << " k " << k << " radius " << radius
                          << " exclude " << exclude << ": got " << ::testing::PrintToString(got)
                          << ", want " << ::testing::PrintToString(want);
          }
        }
      }
    }
  }
  return mismatches;
}

TEST(NeighborIndexTest, MatchesBruteForceOnRandomPointSets) {
  std::mt19937 rng(20261216);
  const std::vector<int> ks = {1, 3, 10, 64, 5000};
  // 1e9: unlimited; the others cut at a few neighbours in a 10 m cube of 2000 points.
  const std::vector<double> radii = {0.5, 1.5, 4.0, 1e9};
  for (const int n : {1, 7, 100, 2000}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const std::vector<Vec3> points = RandomPoints(n, 5.0, &rng);
    EXPECT_GT(CompareWithReference(points, ks, radii, &rng), 0);
  }
}

TEST(NeighborIndexTest, ReturnsAtMostKWithinTheRadiusNearestFirst) {
  // Points on the x axis at 0, 1, ..., 9: the answers are known by hand.
  std::vector<Vec3> points;
  for (int i = 0; i < 10; ++i) points.emplace_back(i, 0, 0);
  NeighborIndex index;
  index.Build(points);
  std::vector<int> out = {42, 43};  // overwritten
  index.Nearest(Vec3(3.2, 0, 0), 3, 100.0, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{3, 4, 2}));
  index.Nearest(Vec3(3.2, 0, 0), 3, 100.0, 3, &out);
  EXPECT_EQ(out, (std::vector<int>{4, 2, 5}));
  // Radius 1: 2 is 1.2 away.
  index.Nearest(Vec3(3.2, 0, 0), 5, 1.0, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{3, 4}));
  // The radius is inclusive: 0 and 2 are exactly 1 from 1.
  index.Nearest(Vec3(1, 0, 0), 5, 1.0, 1, &out);
  EXPECT_EQ(out, (std::vector<int>{0, 2}));
  // k larger than the set: all of them.
  index.Nearest(Vec3(-5, 0, 0), 100, 1e9, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
}

TEST(NeighborIndexTest, TiesAreBrokenBySmallerIndex) {
  // An integer lattice, 7 x 7 x 7 with spacing 1, indexed in a scrambled order: distances
  // from a lattice point or a cell centre are exact, so many are equal (6 at 1, 12 at √2, 8
  // at √3, ...; 8 at √0.75 from a cell centre), and the promised order is
  // (distance, index). Every tie cut by k must keep the smallest indices.
  std::vector<Vec3> points;
  for (int x = -3; x <= 3; ++x) {
    for (int y = -3; y <= 3; ++y) {
      for (int z = -3; z <= 3; ++z) points.emplace_back(x, y, z);
    }
  }
  std::mt19937 rng(7);
  std::shuffle(points.begin(), points.end(), rng);
  std::vector<Vec3> queries;
  for (const Vec3& p : points) queries.push_back(p);
  for (int i = 0; i < 60; ++i) {
    queries.push_back(points[static_cast<std::size_t>(i)] + Vec3(0.5, 0.5, 0.5));
    queries.push_back(points[static_cast<std::size_t>(i)] + Vec3(0.5, 0.0, 0.0));
  }
  EXPECT_EQ(
      TieMismatches(points, queries, {1, 2, 3, 4, 5, 7, 10, 13, 19, 27}, {1.0, 1.5, 2.0, 1e9}), 0);
}

TEST(NeighborIndexTest, TiesAreExactWhereDistancesRound) {
  // Ties the tree must not lose to rounding in its pruning: a lattice of spacing 0.1 (not a
  // binary fraction) queried at its points and near them, and a line of points each ten times
  // coincident, queried off the line.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  std::vector<Vec3> lattice;
  for (int x = 0; x < 3; ++x) {
    for (int y = 0; y < 3; ++y) {
      for (int z = 0; z < 3; ++z) lattice.emplace_back(0.1 * x, 0.1 * y, 0.1 * z);
    }
  }
  std::shuffle(lattice.begin(), lattice.end(), rng);
  std::vector<Vec3> line;
  for (int i = 0; i < 200; ++i) line.emplace_back(i % 20, 0, 0);
  for (const std::vector<Vec3>* points : {&lattice, &line}) {
    std::vector<Vec3> queries;
    for (const Vec3& p : *points) {
      queries.push_back(p);
      queries.push_back(p + Vec3(jitter(rng), jitter(rng), jitter(rng)));
      queries.push_back(p + Vec3(0.125, 0.125, 0.125));
      queries.push_back(p + Vec3(0.5, 0.5, 0.5));
    }
    EXPECT_EQ(TieMismatches(*points, queries, {1, 2, 5, 10, 30}, {0.5, 1.5, 1e9}), 0);
  }
}

TEST(NeighborIndexTest, CoincidentPointsAreOrderedByIndex) {
  const std::vector<Vec3> points(9, Vec3(1, 2, 3));
  NeighborIndex index;
  index.Build(points);
  std::vector<int> out;
  index.Nearest(Vec3(1, 2, 3), 4, 0.0, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{0, 1, 2, 3}));
  index.Nearest(Vec3(1, 2, 3), 4, 0.0, 1, &out);
  EXPECT_EQ(out, (std::vector<int>{0, 2, 3, 4}));
  index.Nearest(Vec3(1, 2, 4), 3, 1.0, 0, &out);
  EXPECT_EQ(out, (std::vector<int>{1, 2, 3}));
}

TEST(NeighborIndexTest, EmptyIndexZeroKAndZeroRadius) {
  std::vector<int> out = {1, 2, 3};
  NeighborIndex unbuilt;
  EXPECT_EQ(unbuilt.size(), 0);
  unbuilt.Nearest(Vec3::Zero(), 5, 10.0, -1, &out);
  EXPECT_TRUE(out.empty());

  NeighborIndex empty;
  empty.Build({});
  EXPECT_EQ(empty.size(), 0);
  out = {1};
  empty.Nearest(Vec3::Zero(), 5, 10.0, -1, &out);
  EXPECT_TRUE(out.empty());

  std::vector<Vec3> points;
  for (int i = 0; i < 5; ++i) points.emplace_back(i, 0, 0);
  NeighborIndex index;
  index.Build(points);
  out = {1};
  index.Nearest(Vec3(2, 0, 0), 0, 10.0, -1, &out);
  EXPECT_TRUE(out.empty());
  index.Nearest(Vec3(2, 0, 0), -1, 10.0, -1, &out);
  EXPECT_TRUE(out.empty());
  // Radius 0: only a point exactly at the query.
  index.Nearest(Vec3(2, 0, 0), 5, 0.0, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{2}));
  index.Nearest(Vec3(2, 0, 0), 5, 0.0, 2, &out);
  EXPECT_TRUE(out.empty());
  index.Nearest(Vec3(2.5, 0, 0), 5, 0.0, -1, &out);
  EXPECT_TRUE(out.empty());
  // The only point excluded.
  NeighborIndex one;
  one.Build({Vec3(1, 1, 1)});
  one.Nearest(Vec3(1, 1, 1), 3, 10.0, 0, &out);
  EXPECT_TRUE(out.empty());
  one.Nearest(Vec3(1, 1, 1), 3, 10.0, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{0}));
}

TEST(NeighborIndexTest, RebuildReplacesThePointsAndKeepsACopy) {
  std::vector<Vec3> points = {Vec3(0, 0, 0), Vec3(5, 0, 0)};
  NeighborIndex index;
  index.Build(points);
  points[0] = Vec3(100, 0, 0);  // the index holds its own copy
  std::vector<int> out;
  index.Nearest(Vec3(0.1, 0, 0), 1, 1e9, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{0}));
  index.Build({Vec3(9, 9, 9), Vec3(0.2, 0, 0), Vec3(0.1, 0, 0)});
  EXPECT_EQ(index.size(), 3);
  index.Nearest(Vec3(0, 0, 0), 2, 1e9, -1, &out);
  EXPECT_EQ(out, (std::vector<int>{2, 1}));
}

}  // namespace
}  // namespace swarmpc
