// The safe-corridor MPC: its separating planes (mirrored, feasible for the shifted plans, safe
// between samples) and, on the controller's own model, the guarantee: committed plans never
// come closer than R, and every next problem has the shifted plan inside its corridors.
#include "swarmpc/control/corridor_mpc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "swarmpc/control/corridor_qp_problem.h"
#include "swarmpc/dynamics/vehicle.h"

namespace swarmpc {
namespace {

/// The accuracy [m] to which the interior point meets a corridor row.
constexpr double kTol = 1e-4;

Vec3 Scaled(const Vec3& d, double z_scale) { return Vec3(d.x(), d.y(), d.z() / z_scale); }

/// The smallest z-scaled distance between two drones moving linearly from a0 to a1 and b0 to
/// b1 over the same period (closest point of the relative segment to the origin).
double SweptDistance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1,
                     double z_scale) {
  const Vec3 r0 = Scaled(a0 - b0, z_scale), r1 = Scaled(a1 - b1, z_scale);
  const Vec3 d = r1 - r0;
  const double dd = d.squaredNorm();
  const double s = dd > 1e-15 ? std::clamp(-r0.dot(d) / dd, 0.0, 1.0) : 0.0;
  return (r0 + s * d).norm();
}

TEST(PairHalfSpaceTest, MirroredPlanesSeparateAndKeepTheShiftedPlansFeasible) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double radius = 0.5, z_scale = 2.0, bias = 0.1;
  int checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Vec3 pi(u(rng), u(rng), u(rng)), pj(u(rng), u(rng), u(rng));
    if (Scaled(pi - pj, z_scale).norm() < radius) continue;  // the previous plans were apart
    const PositionHalfSpace hi = PairHalfSpace(pi, pj, 0, 1, radius, z_scale, bias, true);
    const PositionHalfSpace hj = PairHalfSpace(pj, pi, 1, 0, radius, z_scale, bias, true);
    EXPECT_NEAR((hi.a + hj.a).norm(), 0.0, 1e-12);  // mirrored
    // The reference points are feasible: the shifted plans solve the next problems.
    EXPECT_GE(hi.a.dot(pi) - hi.b, -1e-12);
    EXPECT_GE(hj.a.dot(pj) - hj.b, -1e-12);
    // Any two points on their sides are R apart: move both to the planes' boundary, the worst.
    for (int k = 0; k < 5; ++k) {
      Vec3 qi(u(rng), u(rng), u(rng)), qj(u(rng), u(rng), u(rng));
      qi += std::max(0.0, hi.b - hi.a.dot(qi)) / hi.a.squaredNorm() * hi.a;
      qj += std::max(0.0, hj.b - hj.a.dot(qj)) / hj.a.squaredNorm() * hj.a;
      ASSERT_GE(hi.a.dot(qi), hi.b - 1e-12);
      EXPECT_GE(Scaled(qi - qj, z_scale).norm(), radius - 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 5000);
}

TEST(PairHalfSpaceTest, WithoutReciprocityTheDroneTakesTheWholeAvoidance) {
  const Vec3 pi(1.0, 0.0, 0.0), pj(0.0, 0.0, 0.0);
  const PositionHalfSpace h = PairHalfSpace(pi, pj, 0, 1, 0.5, 1.0, 0.0, false);
  EXPECT_NEAR(h.a.dot(Vec3(0.5, 0.0, 0.0)), h.b, 1e-12);  // the plane is R from pj
  const PositionHalfSpace r = PairHalfSpace(pi, pj, 0, 1, 0.5, 1.0, 0.0, true);
  EXPECT_NEAR(r.a.dot(Vec3(0.75, 0.0, 0.0)), r.b, 1e-12);  // R/2 beyond the midpoint
  // Coincident points: opposite planes by index.
  const PositionHalfSpace c0 = PairHalfSpace(pj, pj, 0, 1, 0.5, 1.0, 0.0, true);
  const PositionHalfSpace c1 = PairHalfSpace(pj, pj, 1, 0, 0.5, 1.0, 0.0, true);
  EXPECT_NEAR((c0.a + c1.a).norm(), 0.0, 1e-12);
}

TEST(InterSampleRadiusTest, SamplesThatKeepItKeepRBetweenThem) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double radius = 0.4, step = 0.2, z_scale = 1.0;
  const double grown = InterSampleRadius(radius, step);
  int checked = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Vec3 a0(u(rng), u(rng), u(rng)), b0(u(rng), u(rng), u(rng));
    Vec3 da(u(rng), u(rng), u(rng)), db(u(rng), u(rng), u(rng));
    da *= step / std::max(step, da.norm()) * std::abs(u(rng));
    db *= step / std::max(step, db.norm()) * std::abs(u(rng));
    if ((a0 - b0).norm() < grown || (a0 + da - b0 - db).norm() < grown) continue;
    EXPECT_GE(SweptDistance(a0, a0 + da, b0, b0 + db, z_scale), radius - 1e-12);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

/// A swarm flown by `CorridorMpc` on the controller's own linear model (no mismatch, no noise):
/// what the guarantee promises holds exactly.
class CorridorModelFlight : public ::testing::Test {
 protected:
  void Fly(int drones, double spread, unsigned seed, int ticks, const WorldSpec& world = {}) {
    const VehicleParams vehicle = FireflyParams();
    CorridorMpcOptions o;
    o.tracking.body_radius = vehicle.body_radius;
    o.corridor = CorridorSpecForVehicle(CorridorSpec{}, vehicle);
    CorridorMpc mpc(vehicle, world, drones, o);
    const std::vector<Polytope> shapes = world.ObstacleShapes();
    // The rows keep every sample d_min + max_step/2 from a polytope, so every point between
    // samples d_min from it.
    const double d_min = o.ObstacleDistance();
    const DiscreteLinearModel& model = mpc.problem().tracking().model();
    const double base = o.PairRadius();
    const double grown = InterSampleRadius(base, o.MaxStep());
    const double z = o.corridor.z_scale;
    const int n_h = o.tracking.horizon;

    // Starts and goals: random points at least `grown` apart (z-scaled), goals a permutation.
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-spread, spread);
    std::vector<Vec3> starts;
    while (static_cast<int>(starts.size()) < drones) {
      const Vec3 p(u(rng), u(rng), 0.5 * u(rng));
      bool apart = true;
      for (const Vec3& q : starts) apart = apart && Scaled(p - q, z).norm() > 1.2 * grown;
      for (const Polytope& poly : shapes) apart = apart && poly.SignedDistance(p) > 2.0 * d_min;
      if (apart) starts.push_back(p);
    }
    std::vector<Vec3> goals = starts;
    std::shuffle(goals.begin(), goals.end(), rng);
    std::vector<State> x(static_cast<size_t>(drones), State::Zero());
    for (int i = 0; i < drones; ++i) x[static_cast<size_t>(i)].head<3>() = starts[i];

    std::vector<std::vector<Vec3>> previous;
    for (int t = 0; t < ticks; ++t) {
      const DecentralizedMpcResult r = mpc.Step(x, goals, 0.1 * t);
      ASSERT_EQ(r.failures, 0) << "tick " << t;
      if (t >= 1) {
        // Every next problem had its shifted plan inside the corridors, so the exact penalty
        // left every row satisfied (to the interior point's accuracy, 0.1 mm).
        for (int i = 0; i < drones; ++i) {
          EXPECT_LE(mpc.last_violation(i), kTol) << "tick " << t << " drone " << i;
        }
      }
      // The committed plans: x_0 (the state now) then x_1..x_N.
      std::vector<std::vector<Vec3>> plans(static_cast<size_t>(drones));
      for (int i = 0; i < drones; ++i) {
        plans[i].push_back(x[static_cast<size_t>(i)].head<3>());
        for (const Vec3& p : r.predicted[static_cast<size_t>(i)]) plans[i].push_back(p);
        ASSERT_EQ(static_cast<int>(plans[i].size()), n_h + 1);
      }
      if (t >= 1) {
        for (int i = 0; i < drones; ++i) {
          for (int j = i + 1; j < drones; ++j) {
            for (int l = 1; l <= n_h; ++l) {
              const double at = Scaled(plans[i][l] - plans[j][l], z).norm();
              EXPECT_GE(at, grown - 2 * kTol) << "tick " << t << " pair " << i << "," << j;
              min_sample_ = std::min(min_sample_, at);
              if (l < n_h) {
                min_swept_ = std::min(min_swept_, SweptDistance(plans[i][l], plans[i][l + 1],
                                                                plans[j][l], plans[j][l + 1], z));
              }
            }
          }
          // The obstacles: every committed segment, sampled every 1/20 of a step.
          for (int l = 1; l < n_h; ++l) {
            for (const Polytope& poly : shapes) {
              for (int q = 0; q <= 20; ++q) {
                const Vec3 at = plans[i][l] + (q / 20.0) * (plans[i][l + 1] - plans[i][l]);
                min_obstacle_ = std::min(min_obstacle_, poly.SignedDistance(at) - d_min);
              }
            }
          }
        }
      }
      // The model moves each drone to its plan's x_1.
      for (int i = 0; i < drones; ++i) {
        const size_t is = static_cast<size_t>(i);
        x[is] = model.A * x[is] + model.B * (r.wrenches[is] - model.u_eq);
        EXPECT_LT((x[is].head<3>() - plans[i][1]).norm(), 1e-9);
        reached_ += t == ticks - 1 && (x[is].head<3>() - goals[is]).norm() < 0.3;
      }
    }
    base_ = base;
    max_step_ = o.MaxStep();
  }
  double min_sample_ = 1e300, min_swept_ = 1e300, base_ = 0.0;
  double min_obstacle_ = 1e300,
         max_step_ = 0.0;  // smallest distance of a committed segment beyond d_min [m]
  int reached_ = 0;
};

TEST_F(CorridorModelFlight, CommittedPlansNeverComeCloserThanTheirRadius) {
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    Fly(8, 2.5, seed, 80);
    EXPECT_GE(min_swept_, base_ - 2 * kTol);  // between samples as well
  }
  EXPECT_GT(reached_, 0);
}

TEST_F(CorridorModelFlight, CommittedPlansStayInTheirCellsAmongPillars) {
  // Three pillars across the swarm's volume: hard rows at the shifted plans' points, so the
  // whole committed trajectory stays d_min clear and every next problem is feasible.
  WorldSpec world;
  for (const Vec3& c : {Vec3(0.0, 0.0, 0.0), Vec3(1.8, -1.2, 0.0), Vec3(-1.5, 1.5, 0.0)}) {
    ObstacleSpec o;
    o.kind = ObstacleSpec::Kind::kBox;
    o.shape = Polytope::Box(c, Vec3(0.6, 0.6, 6.0));
    world.obstacles.push_back(o);
  }
  for (unsigned seed : {4u, 5u}) {
    SCOPED_TRACE(seed);
    Fly(6, 3.0, seed, 80, world);
    EXPECT_GE(min_swept_, base_ - 2 * kTol);
    EXPECT_GE(min_obstacle_, -2 * kTol);
    // The plans press on a pillar's rows (samples at d_min + max_step/2): the test bites.
    EXPECT_LT(min_obstacle_, 0.5 * max_step_);
  }
  EXPECT_GT(reached_, 0);
}

TEST(CorridorMpcOptionsTest, TheDetourGridStaysBoundedInABigWorld) {
  // A 40 m cube (a 256-drone sphere swap) at the default 0.25 m would be 4.1 million cells,
  // more than a PathPlanner takes: the detour grid coarsens instead of refusing the world.
  const VehicleParams vehicle = FireflyParams();
  CorridorMpcOptions o;
  o.tracking.body_radius = vehicle.body_radius;
  o.corridor = CorridorSpecForVehicle(CorridorSpec{}, vehicle);
  WorldSpec world;
  world.bounds_min = Vec3(-20, -20, 0);
  world.bounds_max = Vec3(20, 20, 40);
  const std::shared_ptr<const PathPlanner> grid = o.MakeDetourPlanner(world, nullptr);
  const auto& n = grid->grid_size();
  EXPECT_LE(static_cast<double>(n[0]) * n[1] * n[2], 1.01e6);
  EXPECT_NO_THROW(CorridorMpc(vehicle, world, 4, o));
  // A small world keeps the fine cells: min(planner_resolution, R / 3).
  world.bounds_min = Vec3(-1.5, -1.5, 0.2);
  world.bounds_max = Vec3(1.5, 1.5, 2.2);
  EXPECT_LE(o.MakeDetourPlanner(world, nullptr)->cell_size().maxCoeff(),
            std::min(o.corridor.planner_resolution, o.PairRadius() / 3.0) + 1e-12);
}

}  // namespace
}  // namespace swarmpc
