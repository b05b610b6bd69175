#include "swarmpc/geometry/polytope_dual.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace swarmpc {
namespace {

TEST(PolytopeDualTest, AttainsTheDistanceWithAFeasibleDualOnFacesEdgesAndVertices) {
  const Polytope box = Polytope::Box(Vec3(1, 2, 3), Vec3(2, 4, 6), 0.3);
  const Polytope prism = Polytope::Prism(8, 0.5, 1.0, Vec3::Zero());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5, 5);
  int outside = 0;
  for (const Polytope* shape : {&box, &prism}) {
    for (int trial = 0; trial < 300; ++trial) {
      const Vec3 p(u(rng), u(rng), u(rng));
      const PolytopeDual d = ComputePolytopeDual(*shape, p);
      const double sd = shape->SignedDistance(p);
      EXPECT_NEAR(d.distance, sd, 1e-9);
      ASSERT_EQ(d.lambda.size(), shape->num_halfspaces());
      EXPECT_GE(d.lambda.minCoeff(), 0.0);
      const Vec3 gt = shape->A().transpose() * d.lambda;
      EXPECT_NEAR(gt.norm(), 1.0, 1e-9);
      EXPECT_NEAR(d.normal.norm(), 1.0, 1e-12);
      // The separating plane contains the polytope: normal·v ≤ offset for every vertex.
      for (const Vec3& v : shape->vertices()) EXPECT_LE(d.normal.dot(v), d.offset + 1e-9);
      if (sd > 0) {
        ++outside;
        // Strong duality of (3.3): (G p − h)ᵀλ* = dist(p, P), and Gᵀλ* is the normal.
        EXPECT_NEAR((shape->A() * p - shape->b()).dot(d.lambda), sd, 1e-7);
        EXPECT_LT((gt - d.normal).norm(), 1e-7);
        EXPECT_NEAR(d.normal.dot(p) - d.offset, sd, 1e-9);
      }
    }
  }
  EXPECT_GT(outside, 400);
  // A point beyond a vertex of the box: λ has three positive entries.
  const Polytope unit = Polytope::Box(Vec3::Zero(), Vec3(2, 2, 2));
  const PolytopeDual corner = ComputePolytopeDual(unit, Vec3(2, 3, 4));
  EXPECT_NEAR(corner.distance, std::sqrt(1 + 4 + 9), 1e-12);
  EXPECT_EQ((corner.lambda.array() > 1e-9).count(), 3);
}

}  // namespace
}  // namespace swarmpc
