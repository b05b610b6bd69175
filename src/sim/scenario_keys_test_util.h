// Helpers of the sim/ tests that parse controller keys: the keep-out keys shared by the
// centralised and the obca-risk controllers.
#pragma once

#include <gtest/gtest.h>

namespace swarmpc::testing {

/// Expects the keep-out settings written as `obstacle_margin: 0.1, agent_margin: 0.3,
/// downwash: {sides: 6, radius: 0.4, half_height: <half_height>}, collision_penalty: {l2: 100,
/// l1: 10}` in `settings` (a CentralizedSpec or any controller options with those fields).
template <typename Settings>
void ExpectKeepOutKeys(const Settings& settings, double half_height) {
  EXPECT_DOUBLE_EQ(settings.obstacle_margin, 0.1);
  EXPECT_DOUBLE_EQ(settings.agent_margin, 0.3);
  EXPECT_EQ(settings.prism.sides, 6);
  EXPECT_DOUBLE_EQ(settings.prism.radius, 0.4);
  EXPECT_DOUBLE_EQ(settings.prism.half_height, half_height);
  EXPECT_DOUBLE_EQ(settings.collision_l2, 100.0);
  EXPECT_DOUBLE_EQ(settings.collision_l1, 10.0);
}

}  // namespace swarmpc::testing
