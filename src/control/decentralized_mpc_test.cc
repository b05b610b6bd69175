// The shared decentralised MPC: its contract with any per-drone problem (fallback, brake after a
// throw, hover thrust instead of a non-finite command). Its allocation-free control loop is
// tested in step_mallocs_test.cc.
#include "swarmpc/control/decentralized_mpc.h"

#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <new>
#include <vector>

#include "swarmpc/dynamics/vehicle.h"

namespace swarmpc {
namespace {

State Hover(const Vec3& p, const Vec3& v = Vec3::Zero()) {
  State x = State::Zero();
  x.segment<3>(kX) = p;
  x.segment<3>(kVx) = v;
  return x;
}

/// A per-drone problem of scripted outcomes: hover as its plan, a failure, a throw, or a
/// non-finite plan.
class ScriptedProblem final : public DroneProblem {
 public:
  enum class Outcome { kHover, kFail, kThrow, kNonFinite };

  explicit ScriptedProblem(const VehicleParams& vehicle) : tracking_(vehicle, options_) {
    sensing_.max_neighbors = 2;
  }
  const DroneSensing& sensing() const override { return sensing_; }
  const TrackingMpc& tracking() const override { return tracking_; }
  const TrackingMpcOptions& tracking_options() const override { return options_; }
  bool parallel() const override { return true; }
  std::unique_ptr<DroneProblemData> CreateData() const override { return std::make_unique<Data>(); }
  DroneSolution Solve(const DroneSituation& s, DroneProblemData* data) const override {
    Data& d = static_cast<Data&>(*data);
    const size_t nh = static_cast<size_t>(options_.horizon);
    d.x.assign(nh + 1, s.x0);
    d.u.assign(nh, Input::Zero());
    d.situations.push_back(s.neighbors.size());
    switch (outcome) {
      case Outcome::kFail:
        return {};
      case Outcome::kThrow:
        throw std::bad_alloc();
      case Outcome::kNonFinite:
        d.u[0] = Input::Constant(std::numeric_limits<double>::quiet_NaN());
        [[fallthrough]];
      case Outcome::kHover:
        break;
    }
    return {true, &d.x, &d.u};
  }

  Outcome outcome = Outcome::kHover;

 private:
  struct Data final : DroneProblemData {
    std::vector<Eigen::VectorXd> x, u;
    std::vector<size_t> situations;  // neighbours seen at each solve
  };
  TrackingMpcOptions options_;
  TrackingMpc tracking_;
  DroneSensing sensing_;
};

TEST(DecentralizedMpcTest, ShiftsThePlanThenBrakesAndNeverFliesANonFiniteCommand) {
  auto problem = std::make_shared<ScriptedProblem>(FireflyParams());
  DecentralizedMpc mpc(problem, WorldSpec{}, 2, 1);
  const std::vector<State> x = {Hover({0, 0, 3}), Hover({3, 0, 3})};
  const std::vector<Vec3> goals = {{0, 0, 3}, {3, 0, 3}};
  const Input u_eq = problem->tracking().model().u_eq;

  DecentralizedMpcResult r = mpc.Step(x, goals, 0.0);
  EXPECT_EQ(r.failures, 0);
  EXPECT_EQ(r.neighbors, (std::vector<int>{1, 1}));
  EXPECT_EQ(r.predicted[0].size(), static_cast<size_t>(problem->tracking_options().horizon));

  // Failures: the shifted plan for N − 1 steps (still a predicted path), then the brake.
  problem->outcome = ScriptedProblem::Outcome::kFail;
  const int n_h = problem->tracking_options().horizon;
  for (int k = 1; k < n_h; ++k) {
    r = mpc.Step(x, goals, 0.1 * k);
    EXPECT_EQ(r.failures, 2);
    EXPECT_FALSE(r.predicted[0].empty()) << k;
  }
  r = mpc.Step(x, goals, 0.1 * n_h);
  EXPECT_EQ(r.failures, 2);
  EXPECT_TRUE(r.predicted[0].empty());
  EXPECT_TRUE(r.wrenches[0].allFinite());

  // A throw (allocation failure) brakes; a non-finite plan holds hover thrust. Both counted.
  problem->outcome = ScriptedProblem::Outcome::kThrow;
  r = mpc.Step(x, goals, 2.0);
  EXPECT_EQ(r.failures, 2);
  EXPECT_TRUE(r.wrenches[1].allFinite());
  problem->outcome = ScriptedProblem::Outcome::kNonFinite;
  r = mpc.Step(x, goals, 2.1);
  EXPECT_EQ(r.failures, 2);
  EXPECT_EQ(r.wrenches[0], u_eq);

  // A non-finite measurement: nothing is solved, every drone holds hover thrust.
  std::vector<State> bad = x;
  bad[1][0] = std::numeric_limits<double>::infinity();
  r = mpc.Step(bad, goals, 2.2);
  EXPECT_EQ(r.failures, 2);
  EXPECT_EQ(r.wrenches[0], u_eq);
}

TEST(DecentralizedMpcTest, StepDroneFillsOnlyItsDroneAndBroadcastsItsPlan) {
  auto problem = std::make_shared<ScriptedProblem>(FireflyParams());
  DecentralizedMpc mpc(problem, WorldSpec{}, 2, 1);
  const std::vector<State> x = {Hover({0, 0, 3}), Hover({3, 0, 3})};
  struct NoPlans final : PlanSource {
    bool Sent(int, long, PlanView*) const override { return false; }
  } plans;
  PlanView broadcast;
  bool ok = false;
  const DecentralizedMpcResult r =
      mpc.StepDrone(1, 7, x, {{0, 0, 3}, {3, 0, 3}}, 0.7, nullptr, plans, &broadcast, &ok);
  EXPECT_EQ(r.failures, 0);
  EXPECT_EQ(r.neighbors, (std::vector<int>{0, 1}));
  ASSERT_TRUE(ok);
  EXPECT_EQ(broadcast.pos.size(), static_cast<size_t>(problem->tracking_options().horizon) + 1);
  EXPECT_EQ(broadcast.pos[0], Vec3(3, 0, 3));
  EXPECT_EQ(mpc.tick(), 8);
}

}  // namespace
}  // namespace swarmpc
