#include "swarmpc/scenario/controller_factory.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace swarmpc {
namespace {

TEST(ControllerFactoryTest, UnknownOrUnavailableTypesAreUserErrors) {
  Scenario s;
  s.vehicle = FireflyParams();
  s.agents = {{"a", Vec3(0, 0, 1), Vec3(1, 0, 1), 0.0}};
  s.controller.type = "tracking";
  EXPECT_EQ(MakeController(s)->name(), "tracking");
  s.controller.type = "warp-drive";
  EXPECT_THROW(MakeController(s), std::invalid_argument);
}

}  // namespace
}  // namespace swarmpc
