#include "swarmpc/common/check.h"

#include <gtest/gtest.h>

#include <string>

namespace swarmpc {
namespace {

TEST(CheckTest, PassingCheckDoesNothing) {
  int evaluated = 0;
  SWARMPC_CHECK(++evaluated == 1, "evaluated once");
  EXPECT_EQ(evaluated, 1);
}

TEST(CheckTest, FailingCheckThrowsInternalErrorNamingConditionFileAndMessage) {
  const int horizon = 3;
  try {
    SWARMPC_CHECK(horizon == 4, "horizon " + std::to_string(horizon));
    ADD_FAILURE() << "no exception";
  } catch (const InternalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("check_test.cc:"), std::string::npos) << what;
    EXPECT_NE(what.find("check failed: horizon == 4"), std::string::npos) << what;
    EXPECT_NE(what.find("(horizon 3)"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace swarmpc
