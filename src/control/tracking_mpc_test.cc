#include "swarmpc/control/tracking_mpc.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "swarmpc/control/controller.h"

namespace swarmpc {
namespace {

TrackingMpcOptions DefaultOptions() {
  TrackingMpcOptions o;
  o.horizon = 20;
  return o;
}

TEST(TrackingMpcTest, BuildsTheQpOfTheHoverModel) {
  TrackingMpc mpc(FireflyParams(), DefaultOptions());
  const OcpQp& qp = mpc.qp();
  ASSERT_EQ(qp.horizon(), 20);
  std::string error;
  EXPECT_TRUE(qp.IsValid(&error)) << error;
  EXPECT_TRUE(qp.stages[0].A.isApprox(mpc.model().A));
  EXPECT_EQ(qp.stages[20].nu(), 0);
  EXPECT_DOUBLE_EQ(qp.stages[5].u_hi[0], 2.0);
  EXPECT_DOUBLE_EQ(qp.stages[5].x_hi[kVz], 0.5);
  EXPECT_TRUE(qp.stages[5].StateBoundSoft(kVx));
}

TEST(TrackingMpcTest, FallbackLqrStabilisesTheModel) {
  TrackingMpc mpc(FireflyParams(), DefaultOptions());
  const DiscreteLinearModel& m = mpc.model();
  const MatA closed = m.A - m.B * mpc.fallback_gain();
  const double radius = closed.eigenvalues().cwiseAbs().maxCoeff();
  EXPECT_LT(radius, 1.0);
  // Braking from 1 m/s: the first command tilts against the motion (negative pitch for +x).
  State x = State::Zero();
  x[kVx] = 1.0;
  const Input u = mpc.FallbackWrench(x);
  EXPECT_TRUE(u.allFinite());
  EXPECT_LE(std::abs(u[0] - FireflyParams().hover_thrust()), 2.0 + 1e-12);
}

TEST(TrackingMpcTest, ClosedLoopOnTheLinearModelReachesTheGoalWithinLimits) {
  TrackingMpc mpc(FireflyParams(), DefaultOptions());
  const DiscreteLinearModel& m = mpc.model();
  State x = State::Zero();
  x.head<3>() = Vec3(0, 0, 1);
  const Vec3 goal(3, -2, 2);
  double max_speed_xy = 0;
  for (int k = 0; k < 150; ++k) {
    const TrackingMpcResult r = mpc.Step(x, goal);
    ASSERT_FALSE(r.fallback) << r.summary.BriefReport();
    ASSERT_EQ(r.predicted_positions.size(), 20u);
    const Input du = r.wrench - m.u_eq;
    ASSERT_LE(du.cwiseAbs().maxCoeff(), 2.0 + 1e-6);
    x = m.A * x + m.B * du;
    max_speed_xy = std::max(max_speed_xy, x.segment<2>(kVx).cwiseAbs().maxCoeff());
  }
  EXPECT_LT((x.head<3>() - goal).norm(), 0.05);
  EXPECT_LE(max_speed_xy, 1.5 + 1e-3);
}

TEST(TrackingMpcTest, RejectsBadOptions) {
  TrackingMpcOptions o = DefaultOptions();
  o.horizon = 0;
  EXPECT_THROW(TrackingMpc(FireflyParams(), o), std::invalid_argument);
  o = DefaultOptions();
  o.solver = "no-such-solver";
  EXPECT_THROW(TrackingMpc(FireflyParams(), o), std::invalid_argument);
}

}  // namespace
}  // namespace swarmpc
