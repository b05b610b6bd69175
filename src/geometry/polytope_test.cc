#include "swarmpc/geometry/polytope.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

namespace swarmpc {
namespace {

// Reference projection, independent of the vertex/face representation: the closest point of
// P to an outside p is the projection of p onto the affine set of some linearly independent
// subset S (|S| ≤ 3) of the rows active there, so enumerating every such subset, projecting,
// and keeping the nearest feasible candidate is exact. O(m³ · m).
double ReferenceSignedDistance(const Polytope& polytope, const Vec3& p, Vec3* closest) {
  const Eigen::MatrixX3d& A = polytope.A();
  const Eigen::VectorXd& b = polytope.b();
  const Eigen::Index m = A.rows();
  const double violation = (A * p - b).maxCoeff();
  if (violation <= 0.0) {
    if (closest != nullptr) *closest = p;
    return violation;
  }
  double best = std::numeric_limits<double>::infinity();
  // Feasibility up to round-off, relative to the size of b (candidates from nearly parallel
  // planes of flat polytopes far from the origin carry errors of ~1e-12 m).
  const double tolerance = 1e-9 * std::max(1.0, b.cwiseAbs().maxCoeff());
  const auto consider = [&](const Vec3& candidate) {
    if ((A * candidate - b).maxCoeff() > tolerance) return;
    const double d = (candidate - p).norm();
    if (d < best) {
      best = d;
      if (closest != nullptr) *closest = candidate;
    }
  };
  for (Eigen::Index i = 0; i < m; ++i) {
    const Vec3 ai = A.row(i).transpose();
    consider(p - (ai.dot(p) - b(i)) * ai);
    for (Eigen::Index j = i + 1; j < m; ++j) {
      const Vec3 aj = A.row(j).transpose();
      if (ai.cross(aj).norm() < 1e-9) continue;
      Eigen::Matrix<double, 3, 2> n;
      n << ai, aj;
      const Eigen::Vector2d rhs(ai.dot(p) - b(i), aj.dot(p) - b(j));
      consider(p - n * (n.transpose() * n).inverse() * rhs);
      for (Eigen::Index k = j + 1; k < m; ++k) {
        Mat3 n3;
        n3.row(0) = ai.transpose();
        n3.row(1) = aj.transpose();
        n3.row(2) = A.row(k);
        if (std::abs(n3.determinant()) < 1e-9) continue;
        consider(n3.inverse() * Vec3(b(i), b(j), b(k)));
      }
    }
  }
  return best;
}

// Closed form for a box of half sizes h, yaw about z, centre c.
double BoxSignedDistance(const Vec3& c, const Vec3& h, double yaw, const Vec3& p) {
  const Vec3 local = Eigen::AngleAxisd(-yaw, Vec3::UnitZ()) * (p - c);
  const Vec3 excess = local.cwiseAbs() - h;
  if ((excess.array() <= 0.0).all()) return excess.maxCoeff();
  return excess.cwiseMax(0.0).norm();
}

// Every face is a convex polygon on its plane, listed counter-clockwise seen from outside.
void ExpectFacesOrientedOutward(const Polytope& polytope) {
  for (int i = 0; i < polytope.num_halfspaces(); ++i) {
    const std::vector<int>& face = polytope.faces()[i];
    if (face.empty()) continue;
    ASSERT_GE(face.size(), 3u);
    const Vec3 normal = polytope.A().row(i).transpose();
    const std::size_t n = face.size();
    for (std::size_t k = 0; k < n; ++k) {
      const Vec3& a = polytope.vertices()[face[k]];
      const Vec3& b = polytope.vertices()[face[(k + 1) % n]];
      const Vec3& c = polytope.vertices()[face[(k + 2) % n]];
      EXPECT_NEAR(normal.dot(a), polytope.b()(i), 1e-9);
      EXPECT_GT((b - a).cross(c - b).dot(normal), 0.0) << "face " << i << " turns clockwise";
    }
  }
}

Vec3 RandomPoint(std::mt19937& rng, const Vec3& center, double radius) {
  std::uniform_real_distribution<double> uniform(-radius, radius);
  return center + Vec3(uniform(rng), uniform(rng), uniform(rng));
}

// SignedDistance and ClosestPoint against the reference on random points around P, and the
// projection certificate (p − q)·(v − q) ≤ 0 for every vertex v.
void ExpectMatchesReference(const Polytope& polytope, int samples, unsigned seed) {
  std::mt19937 rng(seed);
  int outside = 0;
  for (int n = 0; n < samples; ++n) {
    const Vec3 p = RandomPoint(rng, polytope.center(), 2.5 * polytope.bounding_radius());
    Vec3 reference_point;
    const double reference = ReferenceSignedDistance(polytope, p, &reference_point);
    const double distance = polytope.SignedDistance(p);
    ASSERT_NEAR(distance, reference, 1e-9) << "p = " << p.transpose();
    const Vec3 q = polytope.ClosestPoint(p);
    if (reference <= 0.0) {
      EXPECT_EQ(q, p);
      continue;
    }
    ++outside;
    EXPECT_NEAR((q - p).norm(), distance, 1e-9);
    EXPECT_LT((q - reference_point).norm(), 1e-6);  // unique projection
    EXPECT_TRUE(polytope.Contains(q, 1e-9));
    for (const Vec3& v : polytope.vertices()) EXPECT_LE((p - q).dot(v - q), 1e-9);
  }
  EXPECT_GT(outside, samples / 4);
}

TEST(PolytopeTest, BoxDistanceMatchesClosedFormInEveryRegion) {
  const Vec3 c(1, 2, 3), size(2, 4, 6);
  const Polytope box = Polytope::Box(c, size);
  EXPECT_EQ(box.num_halfspaces(), 6);
  EXPECT_EQ(box.vertices().size(), 8u);
  EXPECT_NEAR(box.SignedDistance(Vec3(3.5, 2, 3)), 1.5, 1e-15);           // face +x
  EXPECT_NEAR(box.SignedDistance(Vec3(1, -1.5, 3)), 1.5, 1e-15);          // face −y
  EXPECT_NEAR(box.SignedDistance(Vec3(3, 5, 3)), std::sqrt(2.0), 1e-15);  // edge +x+y
  EXPECT_NEAR(box.SignedDistance(Vec3(3, 2, 7)), std::sqrt(2.0), 1e-15);  // edge +x+z
  EXPECT_NEAR(box.SignedDistance(Vec3(3, 5, 7)), std::sqrt(3.0), 1e-15);  // corner
  EXPECT_NEAR(box.SignedDistance(Vec3(-2, -2, -3)), std::sqrt(4 + 4 + 9), 1e-14);
  EXPECT_NEAR(box.SignedDistance(Vec3(1.5, 2, 3)), -0.5, 1e-15);  // inside, nearest face +x
  EXPECT_NEAR(box.SignedDistance(c), -1.0, 1e-15);                // centre: half of the 2 m edge
  EXPECT_NEAR(box.SignedDistance(Vec3(2, 2, 3)), 0.0, 1e-15);     // on the boundary
  EXPECT_NEAR(box.SignedDistance(Vec3(1000, 2, 3)), 998.0, 1e-12);
  EXPECT_LT((box.ClosestPoint(Vec3(3, 5, 7)) - Vec3(2, 4, 6)).norm(), 1e-15);
  EXPECT_LT((box.ClosestPoint(Vec3(3, 5, 3)) - Vec3(2, 4, 3)).norm(), 1e-15);

  std::mt19937 rng(7);
  for (int n = 0; n < 2000; ++n) {
    const Vec3 p = RandomPoint(rng, c, 8.0);
    ASSERT_NEAR(box.SignedDistance(p), BoxSignedDistance(c, 0.5 * size, 0.0, p), 1e-12);
  }
}

TEST(PolytopeTest, RotatedBoxMatchesClosedForm) {
  const Vec3 c(-3, 0.5, 2), size(4, 1, 2);
  const double yaw = 0.6;
  const Polytope box = Polytope::Box(c, size, yaw);
  std::mt19937 rng(11);
  for (int n = 0; n < 2000; ++n) {
    const Vec3 p = RandomPoint(rng, c, 6.0);
    ASSERT_NEAR(box.SignedDistance(p), BoxSignedDistance(c, 0.5 * size, yaw, p), 1e-12);
  }
  // The corner (+2, +0.5, +1) in the box frame.
  const Vec3 corner = c + Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Vec3(2, 0.5, 1);
  const Vec3 beyond = c + Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Vec3(3, 1.5, 2);
  EXPECT_NEAR(box.SignedDistance(beyond), std::sqrt(3.0), 1e-14);
  EXPECT_LT((box.ClosestPoint(beyond) - corner).norm(), 1e-14);
  ExpectFacesOrientedOutward(box);
}

TEST(PolytopeTest, RandomPointsMatchReferenceProjection) {
  const Polytope prism = Polytope::Prism(8, 0.3, 0.5, Vec3(1, -1, 2), 0.2);
  ExpectMatchesReference(prism, 1500, 1);
  ExpectMatchesReference(Polytope::Box(Vec3(5, 5, 5), Vec3(4, 4, 4), 0.3), 1500, 2);
  ExpectMatchesReference(Polytope::Prism(3, 1.0, 2.0, Vec3::Zero()), 1500, 3);

  std::mt19937 rng(4);
  std::vector<Vec3> cloud;
  for (int n = 0; n < 25; ++n) cloud.push_back(RandomPoint(rng, Vec3(2, 0, 1), 1.5));
  const std::optional<Polytope> hull = Polytope::ConvexHull(cloud);
  ASSERT_TRUE(hull.has_value());
  ExpectMatchesReference(*hull, 300, 5);

  // Octahedron |x| + |y| + |z| ≤ 1: four planes through every vertex.
  Eigen::MatrixX3d A(8, 3);
  int row = 0;
  for (const double sx : {-1.0, 1.0}) {
    for (const double sy : {-1.0, 1.0}) {
      for (const double sz : {-1.0, 1.0}) A.row(row++) = Vec3(sx, sy, sz).transpose();
    }
  }
  const std::optional<Polytope> octahedron = Polytope::FromHalfspaces(A, Eigen::VectorXd::Ones(8));
  ASSERT_TRUE(octahedron.has_value());
  EXPECT_EQ(octahedron->vertices().size(), 6u);
  for (const std::vector<int>& face : octahedron->faces()) EXPECT_EQ(face.size(), 3u);
  EXPECT_NEAR(octahedron->SignedDistance(Vec3(2, 0, 0)), 1.0, 1e-15);  // apex region
  EXPECT_NEAR(octahedron->SignedDistance(Vec3::Zero()), -1.0 / std::sqrt(3.0), 1e-15);
  ExpectMatchesReference(*octahedron, 1500, 6);
  ExpectFacesOrientedOutward(*octahedron);
}

TEST(PolytopeTest, SharpWedgeNearestFeatureIsOnAFaceThatIsNotViolated) {
  // A thin wedge with its edge along y at x = 1: top and bottom planes tilted by β = 0.1 rad.
  const double beta = 0.1;
  Eigen::MatrixX3d A(5, 3);
  Eigen::VectorXd b(5);
  A << std::sin(beta), 0, std::cos(beta),  //
      std::sin(beta), 0, -std::cos(beta),  //
      -1, 0, 0,                            //
      0, 1, 0,                             //
      0, -1, 0;
  b << std::sin(beta), std::sin(beta), 1, 1, 1;
  const std::optional<Polytope> wedge = Polytope::FromHalfspaces(A, b);
  ASSERT_TRUE(wedge.has_value());
  EXPECT_EQ(wedge->vertices().size(), 6u);
  // p violates only the top plane, but its projection there overshoots the edge; the nearest
  // point is on the edge (1, 0, 0), shared with the bottom face that p does not violate.
  const Vec3 p(1.5, 0, 0.1);
  EXPECT_GT(A.row(0).dot(p) - b(0), 0.0);
  EXPECT_LT(A.row(1).dot(p) - b(1), 0.0);
  EXPECT_NEAR(wedge->SignedDistance(p), std::hypot(0.5, 0.1), 1e-15);
  EXPECT_LT((wedge->ClosestPoint(p) - Vec3(1, 0, 0)).norm(), 1e-15);
  ExpectMatchesReference(*wedge, 2000, 8);
}

TEST(PolytopeTest, WedgesOfEveryAngleMatchReference) {
  // From a needle (β = 0.001 rad, a 0.1° wedge) to nearly a slab (β = 1.5 rad).
  for (const double beta : {1e-3, 1e-2, 0.3, 1.2, 1.5}) {
    Eigen::MatrixX3d A(5, 3);
    Eigen::VectorXd b(5);
    A << std::sin(beta), 0, std::cos(beta), std::sin(beta), 0, -std::cos(beta), -1, 0, 0, 0, 1, 0,
        0, -1, 0;
    b << std::sin(beta), std::sin(beta), 1, 1, 1;
    const std::optional<Polytope> wedge = Polytope::FromHalfspaces(A, b);
    ASSERT_TRUE(wedge.has_value()) << beta;
    ExpectMatchesReference(*wedge, 400, 30);
  }
}

TEST(PolytopeTest, RandomHullsOfAllShapesMatchReference) {
  // Hulls of 4–15 points: round or flattened 100:1, near the origin or 100 m away.
  std::mt19937 rng(31);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 36; ++trial) {
    const int count = 4 + trial % 12;
    const double flattening = trial % 3 == 0 ? 0.01 : 1.0;
    const double offset = trial % 4 == 0 ? 100.0 : 1.0;
    const Vec3 center = offset * Vec3(normal(rng), normal(rng), normal(rng));
    std::vector<Vec3> points;
    for (int n = 0; n < count; ++n) {
      points.push_back(center + Vec3(normal(rng), normal(rng), flattening * normal(rng)));
    }
    std::string error;
    const std::optional<Polytope> hull = Polytope::ConvexHull(points, &error);
    ASSERT_TRUE(hull.has_value()) << "trial " << trial << ": " << error;
    for (const Vec3& p : points) EXPECT_TRUE(hull->Contains(p, hull->tolerance()));
    ExpectFacesOrientedOutward(*hull);
    ExpectMatchesReference(*hull, 60, 100 + trial);
  }
}

TEST(PolytopeTest, PrismHasTwoNVerticesAndOrientedFaces) {
  for (const int sides : {3, 6, 8, 17}) {
    const Vec3 c(0.5, -1, 3);
    const double radius = 0.3, half_height = 0.5, yaw = 0.4;
    const Polytope prism = Polytope::Prism(sides, radius, half_height, c, yaw);
    EXPECT_EQ(prism.num_halfspaces(), sides + 2);
    ASSERT_EQ(prism.vertices().size(), static_cast<std::size_t>(2 * sides));
    for (int k = 0; k < sides; ++k) EXPECT_EQ(prism.faces()[k].size(), 4u);
    EXPECT_EQ(prism.faces()[sides].size(), static_cast<std::size_t>(sides));
    EXPECT_EQ(prism.faces()[sides + 1].size(), static_cast<std::size_t>(sides));
    ExpectFacesOrientedOutward(prism);
    // First vertex at angle yaw on the circumcircle, top and bottom.
    const Vec3 first = c + Vec3(radius * std::cos(yaw), radius * std::sin(yaw), half_height);
    const auto found = std::find_if(prism.vertices().begin(), prism.vertices().end(),
                                    [&](const Vec3& v) { return (v - first).norm() < 1e-12; });
    EXPECT_NE(found, prism.vertices().end());
    for (const Vec3& v : prism.vertices()) {
      EXPECT_NEAR(std::hypot(v.x() - c.x(), v.y() - c.y()), radius, 1e-12);
      EXPECT_NEAR(std::abs(v.z() - c.z()), half_height, 1e-12);
    }
    EXPECT_NEAR(prism.bounding_radius(), std::hypot(radius, half_height), 1e-12);
    EXPECT_LT((prism.center() - c).norm(), 1e-12);
    // The apothem: the distance from the centre to each side.
    EXPECT_NEAR(prism.SignedDistance(c),
                -std::min(half_height, radius * std::cos(std::numbers::pi / sides)), 1e-12);
  }
}

TEST(PolytopeTest, HullOfCubeCornersEqualsTheBox) {
  const Vec3 c(5, 5, 5), size(4, 4, 4);
  const Polytope box = Polytope::Box(c, size);
  std::vector<Vec3> corners;
  for (const double sx : {-1.0, 1.0}) {
    for (const double sy : {-1.0, 1.0}) {
      for (const double sz : {-1.0, 1.0}) corners.push_back(c + 2.0 * Vec3(sx, sy, sz));
    }
  }
  std::string error;
  const std::optional<Polytope> hull = Polytope::ConvexHull(corners, &error);
  ASSERT_TRUE(hull.has_value()) << error;
  EXPECT_EQ(hull->num_halfspaces(), 6);
  EXPECT_EQ(hull->vertices().size(), 8u);
  // Same planes as the box, in some order.
  for (int i = 0; i < box.num_halfspaces(); ++i) {
    bool matched = false;
    for (int j = 0; j < hull->num_halfspaces() && !matched; ++j) {
      matched = (hull->A().row(j) - box.A().row(i)).norm() < 1e-12 &&
                std::abs(hull->b()(j) - box.b()(i)) < 1e-12;
    }
    EXPECT_TRUE(matched) << "box row " << i;
  }
  std::mt19937 rng(9);
  for (int n = 0; n < 500; ++n) {
    const Vec3 p = RandomPoint(rng, c, 6.0);
    ASSERT_NEAR(hull->SignedDistance(p), box.SignedDistance(p), 1e-12);
  }
  ExpectFacesOrientedOutward(*hull);
}

TEST(PolytopeTest, HullOfRandomPointsContainsThemAndIsTight) {
  std::mt19937 rng(21);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Vec3> points;
  for (int n = 0; n < 40; ++n) {
    points.emplace_back(10 + 2 * normal(rng), -3 + normal(rng), 4 + 0.5 * normal(rng));
  }
  const std::optional<Polytope> hull = Polytope::ConvexHull(points);
  ASSERT_TRUE(hull.has_value());
  for (const Vec3& p : points) EXPECT_TRUE(hull->Contains(p, 1e-9));
  // Tight: every vertex of the hull is an input point, and every plane touches ≥ 3 of them.
  for (const Vec3& v : hull->vertices()) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Vec3& p : points) nearest = std::min(nearest, (p - v).norm());
    EXPECT_LT(nearest, 1e-9);
  }
  for (int i = 0; i < hull->num_halfspaces(); ++i) {
    EXPECT_GE(hull->faces()[i].size(), 3u);
  }
  ExpectFacesOrientedOutward(*hull);
  // Euler's formula V − E + F = 2 for the hull (counting each face once).
  std::size_t edge_ends = 0;
  for (const std::vector<int>& face : hull->faces()) edge_ends += face.size();
  const long vertices = static_cast<long>(hull->vertices().size());
  const long faces = hull->num_halfspaces();
  EXPECT_EQ(vertices - static_cast<long>(edge_ends / 2) + faces, 2);
}

TEST(PolytopeTest, RedundantAndDuplicateRowsDoNotChangeTheSet) {
  const Polytope box = Polytope::Box(Vec3::Zero(), Vec3(2, 2, 2));
  Eigen::MatrixX3d A(9, 3);
  Eigen::VectorXd b(9);
  A.topRows(6) = box.A();
  b.head(6) = box.b();
  A.row(6) << 2, 0, 0;  // duplicate of x ≤ 1 (not normalised)
  b(6) = 2;
  A.row(7) << 1, 0, 0;  // redundant x ≤ 10
  b(7) = 10;
  A.row(8) << 1, 1, 0;  // touches only the edge x = y = 1
  b(8) = 2;
  const std::optional<Polytope> padded = Polytope::FromHalfspaces(A, b);
  ASSERT_TRUE(padded.has_value());
  EXPECT_EQ(padded->num_halfspaces(), 9);
  EXPECT_NEAR(padded->A().row(6).norm(), 1.0, 1e-15);
  EXPECT_NEAR(padded->b()(8), std::sqrt(2.0), 1e-15);
  EXPECT_EQ(padded->vertices().size(), 8u);
  EXPECT_EQ(padded->faces()[6].size(), 4u);
  EXPECT_TRUE(padded->faces()[7].empty());
  EXPECT_TRUE(padded->faces()[8].empty());
  std::mt19937 rng(13);
  for (int n = 0; n < 1000; ++n) {
    const Vec3 p = RandomPoint(rng, Vec3::Zero(), 4.0);
    ASSERT_NEAR(padded->SignedDistance(p), box.SignedDistance(p), 1e-12);
  }
}

TEST(PolytopeTest, InvalidHalfspacesAreRejectedWithReasons) {
  const Polytope unit = Polytope::Box(Vec3::Zero(), Vec3(2, 2, 2));
  std::string error;

  // Empty: x ≤ −2 added to the unit box.
  Eigen::MatrixX3d A(7, 3);
  Eigen::VectorXd b(7);
  A.topRows(6) = unit.A();
  b.head(6) = unit.b();
  A.row(6) << 1, 0, 0;
  b(6) = -2;
  EXPECT_FALSE(Polytope::FromHalfspaces(A, b, &error));
  EXPECT_NE(error.find("empty"), std::string::npos) << error;

  // No interior: the box squashed to the plane z = 0.
  b.head(6) = unit.b();
  b(4) = 0.0;
  b(5) = 0.0;
  EXPECT_FALSE(Polytope::FromHalfspaces(A.topRows(6), b.head(6), &error));
  EXPECT_NE(error.find("no interior"), std::string::npos) << error;

  // Unbounded: the box without its top (a pointed recession cone: the ray +z).
  EXPECT_FALSE(Polytope::FromHalfspaces(
      (Eigen::MatrixX3d(5, 3) << unit.A().topRows(4), unit.A().row(5)).finished(),
      (Eigen::VectorXd(5) << unit.b().head(4), unit.b()(5)).finished(), &error));
  EXPECT_NE(error.find("unbounded"), std::string::npos) << error;
  EXPECT_NE(error.find("(0, 0, 1)"), std::string::npos) << error;

  // Unbounded: a tetrahedral cone x, y, z ≥ 0, x + y + z ≥ 1 (extreme rays along the axes).
  Eigen::MatrixX3d cone(4, 3);
  cone << -1, 0, 0, 0, -1, 0, 0, 0, -1, -1, -1, -1;
  EXPECT_FALSE(Polytope::FromHalfspaces(cone, Eigen::Vector4d(0, 0, 0, -1), &error));
  EXPECT_NE(error.find("unbounded"), std::string::npos) << error;

  // Unbounded: an infinite square tube along y (rank 2, the cone contains a line).
  Eigen::MatrixX3d tube(4, 3);
  tube << 1, 0, 0, -1, 0, 0, 0, 0, 1, 0, 0, -1;
  EXPECT_FALSE(Polytope::FromHalfspaces(tube, Eigen::Vector4d::Ones(), &error));
  EXPECT_NE(error.find("unbounded"), std::string::npos) << error;

  // Too few rows, a zero row, non-finite entries, mismatched sizes.
  EXPECT_FALSE(Polytope::FromHalfspaces(unit.A().topRows(3), unit.b().head(3), &error));
  EXPECT_NE(error.find("at least 4"), std::string::npos) << error;
  Eigen::MatrixX3d zero_row = unit.A();
  zero_row.row(2).setZero();
  EXPECT_FALSE(Polytope::FromHalfspaces(zero_row, unit.b(), &error));
  EXPECT_NE(error.find("row 2 of A is zero"), std::string::npos) << error;
  Eigen::VectorXd nan_b = unit.b();
  nan_b(3) = std::nan("");
  EXPECT_FALSE(Polytope::FromHalfspaces(unit.A(), nan_b, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  EXPECT_FALSE(Polytope::FromHalfspaces(unit.A(), unit.b().head(5), &error));
  EXPECT_NE(error.find("rows but b has"), std::string::npos) << error;
}

TEST(PolytopeTest, DegenerateHullsAreRejected) {
  std::string error;
  EXPECT_FALSE(Polytope::ConvexHull({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)}, &error));
  EXPECT_NE(error.find("at least 4"), std::string::npos) << error;
  EXPECT_FALSE(Polytope::ConvexHull(
      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0), Vec3(0.3, 0.2, 0)}, &error));
  EXPECT_NE(error.find("coplanar"), std::string::npos) << error;
  EXPECT_FALSE(
      Polytope::ConvexHull({Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(2, 2, 2), Vec3(3, 3, 3)}, &error));
  EXPECT_NE(error.find("collinear"), std::string::npos) << error;
  EXPECT_FALSE(Polytope::ConvexHull(std::vector<Vec3>(5, Vec3(1, 2, 3)), &error));
  EXPECT_NE(error.find("coincide"), std::string::npos) << error;
  EXPECT_FALSE(Polytope::ConvexHull(
      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, std::nan(""))}, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  // A tetrahedron is the smallest valid hull.
  const std::optional<Polytope> tetrahedron =
      Polytope::ConvexHull({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, &error);
  ASSERT_TRUE(tetrahedron.has_value()) << error;
  EXPECT_EQ(tetrahedron->num_halfspaces(), 4);
  EXPECT_NEAR(tetrahedron->SignedDistance(Vec3(1, 1, 1)), 2.0 / std::sqrt(3.0), 1e-15);
}

TEST(PolytopeTest, FactoriesRejectBadSizes) {
  EXPECT_THROW(Polytope::Box(Vec3::Zero(), Vec3(1, 0, 1)), std::invalid_argument);
  EXPECT_THROW(Polytope::Box(Vec3::Zero(), Vec3(1, -1, 1)), std::invalid_argument);
  EXPECT_THROW(Polytope::Prism(2, 1.0, 1.0, Vec3::Zero()), std::invalid_argument);
  EXPECT_THROW(Polytope::Prism(6, 0.0, 1.0, Vec3::Zero()), std::invalid_argument);
  EXPECT_THROW(Polytope::Prism(6, 1.0, -1.0, Vec3::Zero()), std::invalid_argument);
}

TEST(PolytopeTest, TranslatedMovesEverything) {
  const Polytope prism = Polytope::Prism(6, 0.5, 1.0, Vec3(1, 2, 3), 0.1);
  const Vec3 offset(-4, 0.5, 7);
  const Polytope moved = prism.Translated(offset);
  ASSERT_EQ(moved.vertices().size(), prism.vertices().size());
  for (std::size_t n = 0; n < prism.vertices().size(); ++n) {
    EXPECT_LT((moved.vertices()[n] - prism.vertices()[n] - offset).norm(), 1e-15);
  }
  EXPECT_LT((moved.center() - prism.center() - offset).norm(), 1e-15);
  EXPECT_EQ(moved.bounding_radius(), prism.bounding_radius());
  EXPECT_EQ(moved.faces(), prism.faces());
  EXPECT_LT((moved.b() - prism.b() - prism.A() * offset).norm(), 1e-14);
  std::mt19937 rng(17);
  for (int n = 0; n < 500; ++n) {
    const Vec3 p = RandomPoint(rng, prism.center(), 3.0);
    ASSERT_NEAR(moved.SignedDistance(p + offset), prism.SignedDistance(p), 1e-12);
  }
  ExpectMatchesReference(moved, 500, 18);
}

TEST(PolytopeTest, ContainsHonoursTheMargin) {
  const Polytope box = Polytope::Box(Vec3::Zero(), Vec3(2, 2, 2));
  EXPECT_TRUE(box.Contains(Vec3(0.5, -0.5, 0.9)));
  EXPECT_TRUE(box.Contains(Vec3(1, 1, 1)));
  EXPECT_FALSE(box.Contains(Vec3(1.05, 0, 0)));
  EXPECT_TRUE(box.Contains(Vec3(1.05, 0, 0), 0.1));
  EXPECT_FALSE(box.Contains(Vec3(0.95, 0, 0), -0.1));
}

}  // namespace
}  // namespace swarmpc
